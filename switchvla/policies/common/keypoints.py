"""Spatial-softmax keypoints: where in an image each learned feature map peaks, as (x, y).

The policy has to put a gripper within about a centimetre of an object it sees as a few
pixels. A CNN whose feature maps become expected image coordinates (Levine et al. 2016, the
image pathway of most visuomotor policies) reads placement from 64x64 frames to a few
millimetres (`experiments.localization`); the `cpu` preset's DaViT tower, whose 4x4 grid
keeps position only in its channels, did not learn to. `KeypointEncoder` is that CNN; the
model adds its keypoints as one token per camera to the encoder and, all cameras' together, to
the expert's proprio token (`SwitchVLAConfig.keypoint_channels`).
"""

from __future__ import annotations

import torch
from torch import nn


class SpatialSoftmax(nn.Module):
    """(B, C, H, W) feature maps -> (B, 2C): each channel's softmax-weighted mean x, then y,
    in [-1, 1] image coordinates."""

    def forward(self, maps: torch.Tensor) -> torch.Tensor:
        b, c, h, w = maps.shape
        weights = maps.flatten(2).softmax(-1).view(b, c, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=maps.device, dtype=maps.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=maps.device, dtype=maps.dtype)
        return torch.cat([(weights.sum(2) * xs).sum(-1), (weights.sum(3) * ys).sum(-1)], dim=1)


class KeypointEncoder(nn.Module):
    """Normalised (B, 3, H, W) pixels -> (B, 2 * channels) keypoints: three convolutions at
    half resolution (32 feature maps), then `channels` keypoint maps."""

    def __init__(self, channels: int, width: int = 32) -> None:
        super().__init__()
        if channels < 1:
            raise ValueError(f"keypoint channels must be at least 1, got {channels}")
        self.channels = channels
        self.net = nn.Sequential(
            nn.Conv2d(3, width, 5, stride=2, padding=2),
            nn.GroupNorm(4, width),
            nn.SiLU(),
            nn.Conv2d(width, width, 3, padding=1),
            nn.GroupNorm(4, width),
            nn.SiLU(),
            nn.Conv2d(width, channels, 3, padding=1),
            SpatialSoftmax(),
        )

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.net(pixels)
