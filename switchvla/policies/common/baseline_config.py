"""The fields every baseline family's config shares: the inputs the project's pipeline feeds it.

The processor, the training batches, the checkpoint check and the run-time policy read these
fields of any model config (SwitchVLA's has them too), so a baseline that has them trains and
runs through the same code as the shipped policies: the same state observation (joints + object
poses, recorded or read off the cameras by the pose estimator), the same frozen MiniLM
instruction features, the same chunk size, normalisation and action frame. What a baseline does
not have (a previous instruction, contact in or out, a behavior head, images) is fixed off as a
class attribute, so the run-time policy runs it as it runs vla_base and no config can turn it on.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any, ClassVar, Self, TypeVar

from switchvla.policies.common.config_fields import config_from_dict, refuse_unknown


@dataclass
class BaselineConfig:
    """Subclasses name their `family` and add their network's sizes."""

    family: ClassVar[str] = ""
    # What the shared pipeline reads and a baseline lacks (vla_base's inputs and heads).
    use_previous_instruction: ClassVar[bool] = False
    use_contact: ClassVar[bool] = False
    use_behavior: ClassVar[bool] = False
    keypoints: ClassVar[bool] = False
    keypoint_channels: ClassVar[int] = 0
    keypoint_features: ClassVar[int] = 0
    object_position_loss_weight: ClassVar[float] = 0.0
    cameras: ClassVar[tuple[str, ...]] = ()
    image_size: ClassVar[int] = 0
    pretrained_path: ClassVar[str | None] = None
    tokenizer_path: ClassVar[str | None] = None

    preset: str = "cpu"
    #: Only the state observation: the perception the shipped policies have (the pose
    #: estimator's object poses at run time); the baselines have no image encoder.
    observation: str = "state"
    object_names: list[str] = field(default_factory=list)
    chunk_size: int = 50
    action_dim: int = 16
    state_dim: int = 16
    language: str = "minilm"
    max_instruction_tokens: int = 20
    relative_actions: bool = False
    absolute_action_dims: list[int] = field(default_factory=list)
    #: Sampling steps where the family has them (DDIM steps of a diffusion policy).
    num_inference_steps: int = 10

    # --- (de)serialisation ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"family": self.family, **copy.deepcopy(asdict(self))}

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> Self:
        return config_from_dict(cls, cls.family, raw)

    def with_overrides(self, **overrides: Any) -> Self:
        refuse_unknown(type(self), overrides, "unknown model config fields")
        config = replace(copy.deepcopy(self), **overrides)
        config.validate()
        return config

    # --- checks -----------------------------------------------------------------------------
    def bad(self, name: str, why: str) -> ValueError:
        return ValueError(f"{self.family} model config field {name!r}: {why}")

    def validate(self) -> None:
        if self.observation != "state":
            raise self.bad(
                "observation",
                f"{self.observation!r}; the {self.family} baseline reads the state observation "
                "only (policy.observation=state; a pose estimator gives it the cameras)",
            )
        if not self.object_names:
            raise self.bad("object_names", "the state observation needs the objects' names")
        if self.language != "minilm":
            raise self.bad("language", f"{self.language!r}; the baselines read MiniLM features")
        for name in ("max_instruction_tokens", "chunk_size", "action_dim", "state_dim"):
            if int(getattr(self, name)) < 1:
                raise self.bad(name, f"{getattr(self, name)}; must be at least 1")
        if int(self.num_inference_steps) < 1:
            raise self.bad("num_inference_steps", f"{self.num_inference_steps} < 1")
        if self.relative_actions:
            if self.state_dim != self.action_dim:
                raise self.bad("relative_actions", "needs state_dim == action_dim")
            outside = [d for d in self.absolute_action_dims if not 0 <= d < self.action_dim]
            if outside:
                raise self.bad("absolute_action_dims", f"{outside} outside [0, {self.action_dim})")


def positive(config: BaselineConfig, *names: str) -> None:
    """Each named size of `config` is at least 1, or a ValueError names it."""
    for name in names:
        if int(getattr(config, name)) < 1:
            raise config.bad(name, f"{getattr(config, name)}; must be at least 1")


C = TypeVar("C", bound=BaselineConfig)


def preset_config(presets: Mapping[str, Callable[[], C]], preset: str, overrides: dict) -> C:
    """A family's named preset with field overrides; a ValueError names the valid presets."""
    if preset not in presets:
        family = next(iter(presets.values()))().family
        raise ValueError(f"unknown {family} model preset {preset!r}; valid: {list(presets)}")
    config = presets[preset]()
    return config.with_overrides(**overrides) if overrides else config
