"""Diffusion Policy model configuration: named presets sized against SwitchVLA's.

- `cpu`: Chi et al.'s 1-D temporal U-Net (kernel 5, GroupNorm 8, FiLM scale and bias) with two
  levels of 56 and 112 channels instead of their 256-512-1024, so the parameter count is close
  to SwitchVLA's `cpu` preset (workstation1, 4 objects: 0.98M vs 0.94M). Two wide levels, not
  three narrow ones: the U-Net's first-level skip is unused (as in Chi et al.'s and LeRobot's
  code), so everything passes the first halving, and 32 channels there (16 action entries in)
  were a bottleneck: measured, a 32-64-96 U-Net fitted the identity (the t = 99 target) to an
  MSE of 0.21 in 600 steps, 56-112 to 0.009. A training step is one U-Net pass, about half of
  SwitchVLA's; the budget is the same samples (steps x batch), so it gets no more data. A chunk
  is 10 passes (~60 ms on one core, SwitchVLA's ~40).
- `tiny`: the smallest model that exercises every code path, for tests.

Diffusion as Chi et al.: 100 DDPM training steps, the squared-cosine noise schedule; sampling by
DDIM with `num_inference_steps` (default 10, the run-time policy's `inference.num_steps`
overrides it, as it does SwitchVLA's Euler steps). The network predicts the clean chunk
(`prediction_type: sample`, an option of Chi et al.'s code), sampled from t = 99 ("trailing").
Measured on workstation1 at the shipped budget (docs/experiments/22-baselines.md), Chi et al.'s
default epsilon prediction sampled from t = 90 left a held-out sampled-chunk MSE of 0.42 while
its one-step estimates from noised targets were good: started from the true x_90 the same chain
reached 0.10, from pure noise 0.48. The network leans on the 0.14 x_0 that training inputs at
t = 90 hold and sampling's pure noise lacks; an epsilon network cannot start at t = 99 instead
(abar 2e-7: its estimate is its error times ~2000).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from switchvla.policies.common.baseline_config import BaselineConfig, positive, preset_config
from switchvla.policies.diffusion.ddim import PREDICTION_TYPES, SPACINGS


@dataclass
class DiffusionConfig(BaselineConfig):
    family: ClassVar[str] = "diffusion"

    #: Channels of the U-Net's levels; the chunk is halved in time between levels (padded at
    #: its end to a multiple of 2 ** (levels - 1), the padding cropped from the output).
    down_dims: list[int] = field(default_factory=lambda: [56, 112])
    kernel_size: int = 5
    groups: int = 8
    step_embed_dim: int = 64
    #: The pooled MiniLM instruction (384-d) projected to this size for the FiLM condition.
    instruction_dim: int = 64
    train_steps: int = 100
    #: The predicted clean chunk is clipped to +- this (normalised units) at each DDIM step:
    #: Chi et al. clip to their [-1, 1] action range; the project's actions are mean/std
    #: normalised, and without a clip the first step (alpha_bar 0.017) amplifies errors ~8 times.
    clip_sample: float = 5.0
    #: What the U-Net predicts: `sample` (the clean chunk) or `epsilon` (the noise). The
    #: presets predict the clean chunk; the field's default is what a config written before it
    #: existed meant (the first runs predicted epsilon).
    prediction_type: str = "epsilon"
    #: DDIM timesteps: `trailing` (from t = train_steps - 1) or `leading` (to t = 0).
    timestep_spacing: str = "leading"

    def validate(self) -> None:
        super().validate()
        positive(self, "kernel_size", "groups", "step_embed_dim", "instruction_dim")
        positive(self, "train_steps")
        if not self.down_dims or any(int(d) < 1 for d in self.down_dims):
            raise self.bad("down_dims", f"{self.down_dims}; a non-empty list of channels")
        if any(int(d) % self.groups for d in self.down_dims):
            raise self.bad("groups", f"{self.groups} does not divide every down_dims entry")
        if self.kernel_size % 2 == 0:
            raise self.bad("kernel_size", f"{self.kernel_size}; must be odd (same padding)")
        if self.step_embed_dim % 2:
            raise self.bad("step_embed_dim", f"{self.step_embed_dim}; must be even")
        if self.num_inference_steps > self.train_steps:
            raise self.bad("num_inference_steps", f"more than train_steps {self.train_steps}")
        if self.clip_sample < 0:
            raise self.bad("clip_sample", f"{self.clip_sample}; 0 (off) or more")
        if self.prediction_type not in PREDICTION_TYPES:
            raise self.bad(
                "prediction_type", f"{self.prediction_type!r}; one of {PREDICTION_TYPES}"
            )
        if self.timestep_spacing not in SPACINGS:
            raise self.bad("timestep_spacing", f"{self.timestep_spacing!r}; one of {SPACINGS}")


def cpu() -> DiffusionConfig:
    return DiffusionConfig(preset="cpu", prediction_type="sample", timestep_spacing="trailing")


def tiny() -> DiffusionConfig:
    return DiffusionConfig(
        preset="tiny",
        prediction_type="sample",
        timestep_spacing="trailing",
        down_dims=[16, 32],
        groups=4,
        step_embed_dim=16,
        instruction_dim=16,
        chunk_size=8,
        num_inference_steps=4,
    )


PRESETS = {"tiny": tiny, "cpu": cpu}


def make_config(preset: str, **overrides: Any) -> DiffusionConfig:
    """A named preset with field overrides (e.g. `down_dims=[128, 256]`)."""
    return preset_config(PRESETS, preset, overrides)
