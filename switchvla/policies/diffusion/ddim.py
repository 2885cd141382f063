"""DDPM training and DDIM sampling for action chunks (the diffusers schedulers, written down).

    alpha_bar(s) = cos^2(((s / T) + 0.008) / 1.008 * pi / 2)          squared cosine (Nichol)
    beta_t       = min(1 - alpha_bar((t + 1) / T) / alpha_bar(t / T), 0.999)
    x_t          = sqrt(abar_t) x_0 + sqrt(1 - abar_t) eps                     training (DDPM)
    DDIM (eta 0) x_0' = clip((x_t - sqrt(1 - abar_t) eps') / sqrt(abar_t)),
                 x_prev = sqrt(abar_prev) x_0' + sqrt(1 - abar_prev) eps''

Sampling timesteps are diffusers' default "leading" spacing (90, 80, ..., 0 for 10 of 100), as
Chi et al.'s DDIM runs use. Not "trailing" (99, 89, ..., 9): the squared-cosine schedule ends at
abar_99 ~ 2e-7, where the noise says nothing about the chunk, so an epsilon network's clean-chunk
estimate there is its error times ~2000 (clipped: a random +-clip chunk, fed into every later
step); at t = 90 (abar 0.017) the estimate is the network's guess of the chunk. The last step
goes to abar = 1 (the clean chunk). Nothing here draws random numbers itself.
"""

from __future__ import annotations

import math

import torch


def squared_cosine_alpha_bars(steps: int, max_beta: float = 0.999) -> torch.Tensor:
    """(steps,) cumulative products abar_t of the squared-cosine schedule (float64)."""

    def alpha_bar(s: float) -> float:
        return math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2

    betas = [
        min(1.0 - alpha_bar((t + 1) / steps) / alpha_bar(t / steps), max_beta) for t in range(steps)
    ]
    return torch.cumprod(1.0 - torch.tensor(betas, dtype=torch.float64), dim=0)


def add_noise(
    x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor, alpha_bars: torch.Tensor
) -> torch.Tensor:
    """x_t for (B, ...) clean samples at (B,) integer steps."""
    abar = alpha_bars.to(x0.device)[t].to(x0.dtype).view(-1, *([1] * (x0.dim() - 1)))
    return abar.sqrt() * x0 + (1.0 - abar).sqrt() * noise


def sampling_steps(train_steps: int, num_steps: int) -> list[int]:
    """The DDIM timesteps, noisiest first: multiples of train_steps // num_steps from 0
    (leading spacing, see the module docstring)."""
    if not 1 <= num_steps <= train_steps:
        raise ValueError(f"num_steps must be in [1, {train_steps}], got {num_steps}")
    ratio = train_steps // num_steps
    return [i * ratio for i in reversed(range(num_steps))]


def ddim_step(
    x: torch.Tensor,
    eps: torch.Tensor,
    t: int,
    t_prev: int,
    alpha_bars: torch.Tensor,
    clip: float = 0.0,
) -> torch.Tensor:
    """One deterministic DDIM step from step t to t_prev (-1: the clean sample)."""
    abar = float(alpha_bars[t])
    abar_prev = float(alpha_bars[t_prev]) if t_prev >= 0 else 1.0
    x0 = (x - math.sqrt(1.0 - abar) * eps) / math.sqrt(abar)
    if clip > 0:
        x0 = x0.clamp(-clip, clip)
        eps = (x - math.sqrt(abar) * x0) / math.sqrt(1.0 - abar)  # consistent with the clip
    return math.sqrt(abar_prev) * x0 + math.sqrt(1.0 - abar_prev) * eps
