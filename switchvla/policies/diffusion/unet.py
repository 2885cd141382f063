"""Chi et al.'s 1-D temporal conditional U-Net (diffusion_policy `ConditionalUnet1D`).

Over time (the chunk's K steps) with the action entries as channels: per level two residual
blocks (Conv1d - GroupNorm - Mish, twice) whose first block's output is FiLM-modulated (scale
and bias) by the condition [diffusion-step embedding | global condition], then a stride-2 conv;
a middle of two blocks; the mirror image upwards with skip connections. The chunk is padded at
its end (the last action repeated) to a multiple of 2 ** (levels - 1) so every halving is exact
(K = 50 is not a multiple of 4), and the padding is cropped from the output.
"""

from __future__ import annotations

import itertools
import math

import torch
import torch.nn.functional as F
from torch import nn


def step_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    """(B, dim) sinusoidal features of integer diffusion steps (diffusion_policy's)."""
    half = dim // 2
    scale = math.log(10000) / max(half - 1, 1)
    freqs = torch.exp(torch.arange(half, device=t.device, dtype=torch.float32) * -scale)
    angle = t.float()[:, None] * freqs[None]
    return torch.cat([angle.sin(), angle.cos()], dim=-1)


class ConvBlock(nn.Sequential):
    def __init__(self, channels_in: int, channels_out: int, kernel: int, groups: int) -> None:
        super().__init__(
            nn.Conv1d(channels_in, channels_out, kernel, padding=kernel // 2),
            nn.GroupNorm(groups, channels_out),
            nn.Mish(),
        )


class ResidualBlock(nn.Module):
    """Two conv blocks, the first's output FiLM-modulated by the condition."""

    def __init__(
        self, channels_in: int, channels_out: int, cond_dim: int, kernel: int, groups: int
    ) -> None:
        super().__init__()
        self.first = ConvBlock(channels_in, channels_out, kernel, groups)
        self.second = ConvBlock(channels_out, channels_out, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * channels_out))
        self.skip = (
            nn.Conv1d(channels_in, channels_out, 1)
            if channels_in != channels_out
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        out = self.second(scale * self.first(x) + bias)
        return out + self.skip(x)


class ConditionalUnet1D(nn.Module):
    def __init__(
        self,
        action_dim: int,
        global_cond_dim: int,
        down_dims: list[int],
        step_embed_dim: int,
        kernel: int,
        groups: int,
    ) -> None:
        super().__init__()
        self.step_embed_dim = step_embed_dim
        self.step_encoder = nn.Sequential(
            nn.Linear(step_embed_dim, 4 * step_embed_dim),
            nn.Mish(),
            nn.Linear(4 * step_embed_dim, step_embed_dim),
        )
        cond = step_embed_dim + global_cond_dim
        dims = [action_dim, *down_dims]
        pairs = list(itertools.pairwise(dims))
        self.multiple = 2 ** (len(down_dims) - 1)
        self.down = nn.ModuleList()
        for index, (c_in, c_out) in enumerate(pairs):
            last = index == len(pairs) - 1
            self.down.append(
                nn.ModuleList(
                    [
                        ResidualBlock(c_in, c_out, cond, kernel, groups),
                        ResidualBlock(c_out, c_out, cond, kernel, groups),
                        nn.Identity() if last else nn.Conv1d(c_out, c_out, 3, 2, 1),
                    ]
                )
            )
        middle = down_dims[-1]
        self.middle = nn.ModuleList(
            [ResidualBlock(middle, middle, cond, kernel, groups) for _ in range(2)]
        )
        self.up = nn.ModuleList()
        for c_in, c_out in reversed(pairs[1:]):
            self.up.append(
                nn.ModuleList(
                    [
                        ResidualBlock(2 * c_out, c_in, cond, kernel, groups),
                        ResidualBlock(c_in, c_in, cond, kernel, groups),
                        nn.ConvTranspose1d(c_in, c_in, 4, 2, 1),
                    ]
                )
            )
        start = down_dims[0]
        self.final = nn.Sequential(
            ConvBlock(start, start, kernel, groups), nn.Conv1d(start, action_dim, 1)
        )

    def forward(
        self, sample: torch.Tensor, t: torch.Tensor, global_cond: torch.Tensor
    ) -> torch.Tensor:
        """(B, K, action_dim) noisy chunk, (B,) steps, (B, global_cond_dim) -> (B, K, A)."""
        length = sample.shape[1]
        pad = -length % self.multiple
        x = sample.transpose(1, 2)
        if pad:
            x = F.pad(x, (0, pad), mode="replicate")
        steps = self.step_encoder(step_embedding(t, self.step_embed_dim).to(x.dtype))
        cond = torch.cat([steps, global_cond.to(steps.dtype)], dim=-1)
        skips = []
        for first, second, downsample in self.down:
            x = second(first(x, cond), cond)
            skips.append(x)
            x = downsample(x)
        for block in self.middle:
            x = block(x, cond)
        # As Chi et al.'s: each level upwards takes the skip of the level below it (the first
        # up block the deepest level's), so the first level's skip goes unused.
        for first, second, upsample in self.up:
            x = second(first(torch.cat([x, skips.pop()], dim=1), cond), cond)
            x = upsample(x)
        return self.final(x)[..., :length].transpose(1, 2)
