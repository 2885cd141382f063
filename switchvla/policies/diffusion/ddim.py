"""DDPM training and DDIM sampling for action chunks (the diffusers schedulers, written down).

    alpha_bar(s) = cos^2(((s / T) + 0.008) / 1.008 * pi / 2)          squared cosine (Nichol)
    beta_t       = min(1 - alpha_bar((t + 1) / T) / alpha_bar(t / T), 0.999)
    x_t          = sqrt(abar_t) x_0 + sqrt(1 - abar_t) eps                     training (DDPM)
    DDIM (eta 0) x_0' = the network's clean-chunk estimate, clipped,
                 x_prev = sqrt(abar_prev) x_0' + sqrt(1 - abar_prev) eps'

The network predicts either the noise (`epsilon`, x_0' = (x_t - sqrt(1 - abar_t) eps') /
sqrt(abar_t)) or the clean chunk itself (`sample`). Which one decides where sampling may start:

- `epsilon` with "leading" spacing (90, 80, ..., 0 for 10 of 100), Chi et al.'s DDIM runs. Not
  from t = 99: the squared-cosine schedule ends at abar_99 ~ 2e-7, where the noise says nothing
  about the chunk, so an epsilon network's clean-chunk estimate there is its error times ~2000.
  The price: sampling starts from pure noise at t = 90, where training inputs held 0.14 x_0.
- `sample` with "trailing" spacing (99, 89, ..., 9): the network's estimate at t = 99 is its
  guess of the chunk from the condition alone, so the chain starts where training did.

The last step goes to abar = 1 (the clean chunk). Nothing here draws random numbers itself.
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


SPACINGS = ("leading", "trailing")
PREDICTION_TYPES = ("epsilon", "sample")


def sampling_steps(train_steps: int, num_steps: int, spacing: str = "leading") -> list[int]:
    """The DDIM timesteps, noisiest first, train_steps // num_steps apart: "leading" ends at 0,
    "trailing" starts at train_steps - 1 (see the module docstring)."""
    if not 1 <= num_steps <= train_steps:
        raise ValueError(f"num_steps must be in [1, {train_steps}], got {num_steps}")
    ratio = train_steps // num_steps
    if spacing == "leading":
        return [i * ratio for i in reversed(range(num_steps))]
    if spacing == "trailing":
        return [train_steps - 1 - i * ratio for i in range(num_steps)]
    raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")


def clean_estimate(
    x: torch.Tensor,
    output: torch.Tensor,
    t: int,
    alpha_bars: torch.Tensor,
    prediction_type: str,
    clip: float = 0.0,
) -> torch.Tensor:
    """x_0' from the network's output at step t, clipped to +- clip (0: no clip)."""
    if prediction_type == "sample":
        x0 = output
    elif prediction_type == "epsilon":
        abar = float(alpha_bars[t])
        x0 = (x - math.sqrt(1.0 - abar) * output) / math.sqrt(abar)
    else:
        raise ValueError(
            f"prediction_type must be one of {PREDICTION_TYPES}, got {prediction_type!r}"
        )
    return x0.clamp(-clip, clip) if clip > 0 else x0


def ddim_step(
    x: torch.Tensor, x0: torch.Tensor, t: int, t_prev: int, alpha_bars: torch.Tensor
) -> torch.Tensor:
    """One deterministic DDIM step from step t to t_prev (-1: the clean sample), given the
    clean-chunk estimate x0 (`clean_estimate`); its noise is the one consistent with it."""
    abar = float(alpha_bars[t])
    abar_prev = float(alpha_bars[t_prev]) if t_prev >= 0 else 1.0
    eps = (x - math.sqrt(abar) * x0) / math.sqrt(1.0 - abar)
    return math.sqrt(abar_prev) * x0 + math.sqrt(1.0 - abar_prev) * eps
