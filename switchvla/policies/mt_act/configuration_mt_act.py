"""MT-ACT model configuration: named presets sized against SwitchVLA's.

- `cpu`: d_model 128 with feed-forward layers 2 x d_model wide, as SwitchVLA's `cpu` preset, and
  layers chosen so the parameter count and the training step time are close to it (workstation1,
  4 objects: 0.92M parameters vs SwitchVLA's 0.94M; a batch-32 step as long, within the noise
  of a shared 2-core CPU): the baselines get the same budget, and a bigger or smaller network
  would not make a fair row. One decoder layer, as ACT (its other six are unused).
- `tiny`: the smallest model that exercises every code path, for tests.

ACT's own choices kept: a 32-d latent, KL weight (beta) 10, dropout 0.1, z = 0 at inference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from switchvla.policies.common.baseline_config import BaselineConfig, positive, preset_config


@dataclass
class MTACTConfig(BaselineConfig):
    family: ClassVar[str] = "mt_act"

    d_model: int = 128
    heads: int = 4
    ffn_dim: int = 256
    #: Layers of the CVAE's posterior encoder over [CLS, state, action chunk] (training only).
    posterior_layers: int = 2
    encoder_layers: int = 2
    decoder_layers: int = 1
    latent_dim: int = 32
    dropout: float = 0.1
    kl_weight: float = 10.0
    #: Feature-wise modulation of the state and object tokens by the pooled instruction
    #: (RoboAgent's FiLM), on top of the instruction tokens the encoder attends to.
    film: bool = True

    def validate(self) -> None:
        super().validate()
        positive(self, "d_model", "heads", "ffn_dim", "posterior_layers", "encoder_layers")
        positive(self, "decoder_layers", "latent_dim")
        if self.d_model % self.heads:
            raise self.bad("heads", f"{self.heads} does not divide d_model {self.d_model}")
        if not 0.0 <= self.dropout < 1.0:
            raise self.bad("dropout", f"{self.dropout}; must be in [0, 1)")
        if self.kl_weight < 0:
            raise self.bad("kl_weight", f"{self.kl_weight} < 0")


def cpu() -> MTACTConfig:
    """~0.92M parameters, as SwitchVLA's `cpu` (its BART: 2 + 2 layers at d_model 128)."""
    return MTACTConfig(preset="cpu")


def tiny() -> MTACTConfig:
    return MTACTConfig(
        preset="tiny",
        d_model=32,
        heads=2,
        ffn_dim=64,
        posterior_layers=1,
        encoder_layers=1,
        decoder_layers=1,
        latent_dim=8,
        chunk_size=8,
    )


PRESETS = {"tiny": tiny, "cpu": cpu}


def make_config(preset: str, **overrides: Any) -> MTACTConfig:
    """A named preset with field overrides (e.g. `kl_weight=1.0`)."""
    return preset_config(PRESETS, preset, overrides)
