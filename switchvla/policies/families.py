"""Model families: which configuration and network a policy config names.

A policy group (`configs/policy/*.yaml`) names its `family`; its model config carries it into
the checkpoint's `config.json` (`model_config.family`). The trainer, the checkpoint reader, the
run-time loader and the model card build the network through this table, so a family is one
entry here plus its `policies/<family>/{configuration,modeling}_<family>.py`:

- `switchvla`: SwitchVLA and its Table 5 variants (vla_base, vla_base_contact). A model config
  without the field is this family's: every checkpoint written before families existed.
- `mt_act`: ACT with language conditioning (RoboAgent), the paper's MT-ACT baseline.
- `diffusion`: Diffusion Policy (Chi et al.), language-conditioned.

Every family's model takes `ModelInputs` and `Targets` (`modeling_switchvla`), returns its
losses with `forward` (`total`, and `action` for the held-out figures) and a `Prediction` with
`sample`, so the batches, the held-out evaluation and the run-time policy serve them all.
Modules are imported when a family is used: the table costs nothing to import.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from torch import nn

DEFAULT_FAMILY = "switchvla"


@dataclass(frozen=True)
class Family:
    name: str
    configuration: str  # the module with the config class and `make_config(preset, **fields)`
    config_class: str
    modeling: str
    model_class: str

    def config_type(self) -> type:
        return getattr(importlib.import_module(self.configuration), self.config_class)

    def model_type(self) -> type[nn.Module]:
        return getattr(importlib.import_module(self.modeling), self.model_class)


def _family(name: str, config_class: str, model_class: str) -> Family:
    base = f"switchvla.policies.{name}"
    return Family(
        name, f"{base}.configuration_{name}", config_class, f"{base}.modeling_{name}", model_class
    )


FAMILIES = {
    f.name: f
    for f in (
        _family("switchvla", "SwitchVLAConfig", "SwitchVLAModel"),
        _family("mt_act", "MTACTConfig", "MTACTModel"),
        _family("diffusion", "DiffusionConfig", "DiffusionModel"),
    )
}


def family(name: str | None) -> Family:
    """The family of that name (None: the default), or a ValueError listing the valid ones."""
    name = DEFAULT_FAMILY if name is None else str(name)
    if name not in FAMILIES:
        raise ValueError(f"unknown model family {name!r}; valid: {list(FAMILIES)}")
    return FAMILIES[name]


def family_of(raw: dict[str, Any]) -> Family:
    """The family a model config dict names (none named: SwitchVLA)."""
    return family(raw.get("family"))


def config_from_dict(raw: dict[str, Any]) -> Any:
    """A checkpoint's model config dict -> its family's config object (checked)."""
    return family_of(raw).config_type().from_dict(raw)


def make_config(family_name: str | None, preset: str, **overrides: Any) -> Any:
    """A family's named preset with field overrides."""
    module = importlib.import_module(family(family_name).configuration)
    return module.make_config(preset, **overrides)


def build_model(config: Any, *, load_pretrained: bool = True) -> nn.Module:
    """The network of a model config, of the family the config is."""
    return family(config.family).model_type()(config, load_pretrained=load_pretrained)
