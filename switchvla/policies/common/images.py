"""Camera images to the model's size, the same way at training and at inference.

Frames stay uint8 until they reach the network (4x less memory than float, and the training
cache of a whole dataset fits in RAM); `resize_frames` is the single resizing function, so the
training cache and a live observation see identical pixels for identical input.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from switchvla.policies.switchvla.configuration_switchvla import IMAGE_MEAN, IMAGE_STD


def resize_frames(frames: np.ndarray, size: int) -> np.ndarray:
    """(T, H, W, 3) or (H, W, 3) uint8 -> the same with H = W = `size` (bilinear, antialiased)."""
    frames = np.asarray(frames)
    if frames.dtype != np.uint8 or frames.shape[-1] != 3 or frames.ndim not in (3, 4):
        raise ValueError(f"frames must be (..., H, W, 3) uint8, got {frames.shape} {frames.dtype}")
    single = frames.ndim == 3
    batch = frames[None] if single else frames
    if batch.shape[1:3] == (size, size):
        out = batch.copy()
    else:
        tensor = torch.from_numpy(np.ascontiguousarray(batch)).permute(0, 3, 1, 2).float()
        resized = F.interpolate(
            tensor, size=(size, size), mode="bilinear", antialias=True, align_corners=False
        )
        out = resized.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()
    return out[0] if single else out


def frame_cache_bytes(frames: int, cameras: int, size: int) -> int:
    """Memory of a uint8 cache of `frames` x `cameras` images of size x size."""
    return frames * cameras * size * size * 3


class PixelNormalizer(nn.Module):
    """(B, cameras, H, W, 3) uint8 -> (B * cameras, 3, H, W) float, scaled to [0, 1] and
    standardised with the ImageNet statistics the Florence-2 tower was trained with: the one
    place the policy and the localization job turn frames into network input."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("mean", torch.tensor(IMAGE_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGE_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        batch, cameras, height, width, _ = images.shape
        pixels = images.reshape(batch * cameras, height, width, 3).permute(0, 3, 1, 2)
        return (pixels.float() / 255.0 - self.mean) / self.std
