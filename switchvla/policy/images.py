"""Camera images to the model's size, the same way at training and at inference.

Frames stay uint8 until they reach the network (4x less memory than float, and the training
cache of a whole dataset fits in RAM); `resize_frames` is the single resizing function, so the
training cache and a live observation see identical pixels for identical input.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F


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
