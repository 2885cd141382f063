"""Flow matching for action chunks, as openpi's pi0 does it (written down once, used everywhere).

Conventions (pi0): time runs from t = 1 (pure noise) to t = 0 (data).

    x_t = t * noise + (1 - t) * actions          the straight path between the two
    u   = d x_t / d t = noise - actions          the velocity the network learns (MSE)
    x_{t + dt} = x_t + dt * v(x_t, t),  dt = -1/n     Euler from t = 1 to 0 in n steps

Training times are t ~ Beta(1.5, 1) * 0.999 + 0.001, which puts more samples near t = 1 (the
noisy end, where the direction is hardest to tell). Beta(a, 1) has CDF t^a, so it is sampled
exactly as U^(1/a) from a uniform U: this keeps sampling on a seeded torch.Generator.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch


def sample_time(
    batch_size: int,
    *,
    alpha: float = 1.5,
    t_min: float = 1e-3,
    generator: torch.Generator | None = None,
    device: torch.device | str = "cpu",
) -> torch.Tensor:
    """(batch,) flow times t ~ Beta(alpha, 1) * (1 - t_min) + t_min."""
    uniform = torch.rand(batch_size, generator=generator, device=device)
    return uniform.pow(1.0 / alpha) * (1.0 - t_min) + t_min


def interpolate(
    actions: torch.Tensor, noise: torch.Tensor, time: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """The noisy chunk x_t and its target velocity u for (B, K, D) actions and (B,) times."""
    t = time.view(-1, *([1] * (actions.dim() - 1))).to(actions.dtype)
    return t * noise + (1.0 - t) * actions, noise - actions


def euler_sample(
    velocity: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    noise: torch.Tensor,
    num_steps: int,
) -> torch.Tensor:
    """Integrate dx/dt = velocity(x, t) from t = 1 (x = noise) to t = 0 with `num_steps` steps."""
    if num_steps < 1:
        raise ValueError(f"num_steps must be at least 1, got {num_steps}")
    dt = -1.0 / num_steps
    x = noise
    for step in range(num_steps):
        t = torch.full((noise.shape[0],), 1.0 + step * dt, device=noise.device, dtype=noise.dtype)
        x = x + dt * velocity(x, t)
    return x


def sinusoidal_embedding(
    time: torch.Tensor, dim: int, min_period: float = 4e-3, max_period: float = 4.0
) -> torch.Tensor:
    """(B, dim) sine-cosine features of scalar times in [0, 1] (pi0's `posemb_sincos`).

    Periods are spaced geometrically between min_period and max_period, so both the coarse
    position along the flow and its fine changes near t = 0 are visible to the network.
    """
    if dim % 2:
        raise ValueError(f"embedding dim must be even, got {dim}")
    fraction = torch.linspace(0.0, 1.0, dim // 2, device=time.device, dtype=torch.float32)
    period = min_period * (max_period / min_period) ** fraction
    angle = time.float()[:, None] * (2.0 * math.pi / period)[None, :]
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=-1)
