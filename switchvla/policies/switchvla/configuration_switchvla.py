"""SwitchVLA model configuration: named presets and the checks that keep a config buildable.

A config is plain data (it travels inside checkpoints as a dict), so every field is a JSON type.
Three presets:

- `florence2_base`: the published sizes (paper appendix A.2): DaViT-base (depths 1-1-9-1,
  dims 128-1024), BART-base (d_model 768, 6 + 6 layers), 224x224 images (50 tokens each),
  K = 100, instructions as Florence-2's own BART token embeddings. `pretrained_path` names a
  local Florence-2-base folder (`from_pretrained`); without it the weights are random.
- `cpu`: a small random-initialised DaViT + BART that trains on a 2-core CPU; instructions are
  frozen MiniLM token features (pretrained, so paraphrases land near the trained instructions).
- `tiny`: the smallest model that exercises every code path, for tests.

Variants of Table 5 are flags: `use_previous_instruction`, `use_contact`, `use_behavior`.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, replace
from typing import Any, ClassVar

from switchvla.policies.common.config_fields import config_from_dict, refuse_unknown

OBSERVATIONS = ("rgb", "state")
LANGUAGES = ("minilm", "bart")
CAMERAS = ("left_wrist", "right_wrist", "top")
#: Florence-2's image normalisation (ImageNet statistics).
IMAGE_MEAN = (0.485, 0.456, 0.406)
IMAGE_STD = (0.229, 0.224, 0.225)
#: MiniLM-L6 token feature size.
MINILM_DIM = 384


@dataclass
class SwitchVLAConfig:
    """Everything needed to build the network (not how it is trained or run)."""

    #: The model family (`switchvla.policies.families`); a config dict without it is this one.
    family: ClassVar[str] = "switchvla"
    preset: str = "cpu"
    observation: str = "rgb"  # rgb: camera images; state: privileged object poses
    cameras: list[str] = field(default_factory=lambda: list(CAMERAS))
    image_size: int = 64
    #: Spatial-softmax keypoint maps per camera (`keypoints.KeypointEncoder`), added as one
    #: token per camera beside the DaViT tokens and, all cameras' together, to the expert's
    #: proprio token; 0: none (the Florence-2 image pathway only).
    keypoint_channels: int = 0
    #: `transformers.Florence2VisionConfig` keyword arguments (projection_dim = d_model).
    vision: dict[str, Any] = field(default_factory=dict)
    #: `transformers.BartConfig` keyword arguments (the Florence-2 language model).
    text: dict[str, Any] = field(default_factory=dict)
    language: str = "minilm"
    max_instruction_tokens: int = 20
    compressed_condition_tokens: int = 5
    chunk_size: int = 50
    action_dim: int = 16
    state_dim: int = 16
    #: Arm joints of a chunk as offsets from the joints it was planned at, except the
    #: `absolute_action_dims` (the grippers); `action_frame.py` says why.
    relative_actions: bool = False
    absolute_action_dims: list[int] = field(default_factory=list)
    #: The scene objects, in dataset order: the state observation's tokens, and the targets of
    #: the object-position loss.
    object_names: list[str] = field(default_factory=list)
    use_previous_instruction: bool = True
    use_contact: bool = True
    use_behavior: bool = True
    action_loss_weight: float = 1.0
    contact_loss_weight: float = 1e-2
    behavior_loss_weight: float = 1e-4
    #: Auxiliary (training only, 0: off): a head predicts every object's table xy at the
    #: current frame, so that the images have to be read for where the objects are, not only
    #: the joints for where the arm is heading. It reads the keypoints and the joints where
    #: the model has keypoints (it supervises them directly), else the condition tokens.
    object_position_loss_weight: float = 0.0
    num_inference_steps: int = 10
    #: t ~ Beta(alpha, 1) * (1 - t_min) + t_min, as openpi samples the flow-matching time.
    time_beta_alpha: float = 1.5
    time_min: float = 1e-3
    head_hidden: int = 0  # hidden width of the 2-layer heads (0: d_model)
    pretrained_path: str | None = None  # a local Florence-2 folder for `from_pretrained`
    tokenizer_path: str | None = None  # BART tokenizer folder (default: pretrained_path)

    # --- derived sizes ----------------------------------------------------------------------
    @property
    def d_model(self) -> int:
        return int(self.text["d_model"])

    @property
    def condition_length(self) -> int:
        """Condition tokens: [l_pre 20, l_cur 20, c_pre 1] = 41 for the full model."""
        n_instructions = 2 if self.use_previous_instruction else 1
        return n_instructions * self.max_instruction_tokens + int(self.use_contact)

    @property
    def image_tokens_per_camera(self) -> int:
        """DaViT grid cells of the last stage plus Florence-2's one pooled (temporal) token."""
        size = self.image_size
        for stride in self.vision["patch_stride"]:
            size = -(-size // stride)  # ceil: the convolutions pad
        return size * size + 1

    @property
    def keypoints(self) -> bool:
        return self.observation == "rgb" and self.keypoint_channels > 0

    @property
    def keypoint_features(self) -> int:
        """All cameras' keypoint coordinates together (0 without keypoints)."""
        return len(self.cameras) * 2 * self.keypoint_channels if self.keypoints else 0

    @property
    def observation_tokens(self) -> int:
        if self.observation == "rgb":
            return len(self.cameras) * (self.image_tokens_per_camera + int(self.keypoints))
        return len(self.object_names)

    @property
    def encoder_length(self) -> int:
        return self.observation_tokens + self.condition_length

    @property
    def decoder_length(self) -> int:
        return self.compressed_condition_tokens + 1 + self.chunk_size

    # --- (de)serialisation ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"family": self.family, **copy.deepcopy(asdict(self))}

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> SwitchVLAConfig:
        return config_from_dict(SwitchVLAConfig, SwitchVLAConfig.family, raw)

    def with_overrides(self, **overrides: Any) -> SwitchVLAConfig:
        """A copy with fields replaced; `vision`/`text` dicts are merged key by key."""
        refuse_unknown(SwitchVLAConfig, overrides, "unknown model config fields")
        merged = dict(overrides)
        for key in ("vision", "text"):
            if key in merged:
                merged[key] = {**getattr(self, key), **dict(merged[key])}
        config = replace(copy.deepcopy(self), **merged)
        config.vision["projection_dim"] = config.d_model
        config.validate()
        return config

    def validate(self) -> None:
        def bad(name: str, why: str) -> ValueError:
            return ValueError(f"model config field {name!r}: {why}")

        if self.observation not in OBSERVATIONS:
            raise bad("observation", f"{self.observation!r}; valid: {list(OBSERVATIONS)}")
        if self.language not in LANGUAGES:
            raise bad("language", f"{self.language!r}; valid: {list(LANGUAGES)}")
        if self.observation == "rgb":
            unknown = [c for c in self.cameras if c not in CAMERAS]
            if not self.cameras or unknown:
                raise bad("cameras", f"{self.cameras}; valid: a non-empty subset of {CAMERAS}")
            if self.image_size < 16:
                raise bad("image_size", f"{self.image_size}; must be at least 16")
            for key in ("depths", "embed_dim", "num_heads", "num_groups", "patch_stride"):
                if key not in self.vision:
                    raise bad("vision", f"lacks {key!r}")
            if int(self.vision.get("projection_dim", self.d_model)) != self.d_model:
                raise bad("vision.projection_dim", "must equal text.d_model")
        elif not self.object_names:
            raise bad("object_names", "the state observation needs the objects' names")
        if self.keypoint_channels < 0:
            raise bad("keypoint_channels", f"{self.keypoint_channels}; must be 0 (off) or more")
        if self.object_position_loss_weight < 0:
            raise bad("object_position_loss_weight", f"{self.object_position_loss_weight} < 0")
        if self.object_position_loss_weight > 0 and not self.object_names:
            raise bad("object_names", "the object-position loss needs the objects' names")
        for key in ("d_model", "encoder_layers", "decoder_layers", "max_position_embeddings"):
            if key not in self.text:
                raise bad("text", f"lacks {key!r}")
        positive = {
            "max_instruction_tokens": self.max_instruction_tokens,
            "compressed_condition_tokens": self.compressed_condition_tokens,
            "chunk_size": self.chunk_size,
            "action_dim": self.action_dim,
            "state_dim": self.state_dim,
            "num_inference_steps": self.num_inference_steps,
        }
        for name, value in positive.items():
            if int(value) < 1:
                raise bad(name, f"{value}; must be at least 1")
        longest = max(self.encoder_length, self.decoder_length)
        if longest > int(self.text["max_position_embeddings"]):
            raise bad(
                "text.max_position_embeddings",
                f"{self.text['max_position_embeddings']} < {longest} tokens of this config",
            )
        if self.relative_actions:
            if self.state_dim != self.action_dim:
                raise bad("relative_actions", "needs state_dim == action_dim (joint offsets)")
            outside = [d for d in self.absolute_action_dims if not 0 <= d < self.action_dim]
            if outside:
                raise bad("absolute_action_dims", f"{outside} outside [0, {self.action_dim})")
        if self.use_behavior and not self.use_contact:
            # Rollback vs advance is decided by contact: a behavior head without it is ill-posed.
            raise bad("use_behavior", "needs use_contact (behavior depends on the contact)")
        if not 0.0 <= self.time_min < 1.0 or self.time_beta_alpha <= 0.0:
            raise bad("time_beta_alpha/time_min", "need alpha > 0 and 0 <= time_min < 1")


def _text(d_model: int, layers: int, heads: int, ffn: int, vocab: int, positions: int) -> dict:
    return {
        "d_model": d_model,
        "encoder_layers": layers,
        "decoder_layers": layers,
        "encoder_attention_heads": heads,
        "decoder_attention_heads": heads,
        "encoder_ffn_dim": ffn,
        "decoder_ffn_dim": ffn,
        "vocab_size": vocab,
        "max_position_embeddings": positions,
        "dropout": 0.0,
        "attention_dropout": 0.0,
        "activation_dropout": 0.0,
        "scale_embedding": False,
    }


def _vision(stages: int, dims: list[int], heads: list[int], window: int, d_model: int) -> dict:
    return {
        "depths": [1] * stages,
        "patch_size": [7, 3, 3, 3][:stages],
        "patch_stride": [4, 2, 2, 2][:stages],
        "patch_padding": [3, 1, 1, 1][:stages],
        "patch_prenorm": [False, True, True, True][:stages],
        "embed_dim": dims,
        "num_heads": heads,
        "num_groups": heads,
        "window_size": window,
        "drop_path_rate": 0.0,
        "projection_dim": d_model,
        "max_position_embeddings": 64,
    }


def florence2_base() -> SwitchVLAConfig:
    """Florence-2-base sizes (microsoft/Florence-2-base config.json), K = 100."""
    vision = {
        "depths": [1, 1, 9, 1],
        "patch_size": [7, 3, 3, 3],
        "patch_stride": [4, 2, 2, 2],
        "patch_padding": [3, 1, 1, 1],
        "patch_prenorm": [False, True, True, True],
        "embed_dim": [128, 256, 512, 1024],
        "num_heads": [4, 8, 16, 32],
        "num_groups": [4, 8, 16, 32],
        "window_size": 12,
        "drop_path_rate": 0.1,
        "projection_dim": 768,
        "max_position_embeddings": 50,
    }
    text = _text(768, 6, 12, 3072, 51289, 1024)
    return SwitchVLAConfig(
        preset="florence2_base",
        image_size=224,
        vision=vision,
        text=text,
        language="bart",
        chunk_size=100,
    )


def cpu() -> SwitchVLAConfig:
    """Small enough to train on 2 CPU cores and to predict a chunk in ~50 ms on one of them.

    Measured on the 2-core AMD EPYC (AVX2) dev machine, idle, 1 thread: one core peaks at
    ~40 GFLOP/s, so the cost is FLOPs. A chunk is the DaViT tower (3 cameras, ~13 ms), the
    encoder (~4 ms) and 10 expert passes over the K action tokens with the prefix and the
    cross-attention cached (~3.5 ms each). Feed-forward layers are 2 x d_model wide (the
    4 x of BART cost 5 ms more per chunk). 64x64 images through 3 DaViT stages give
    4x4 + 1 = 17 tokens per camera (92 encoder tokens in all).
    """
    d_model = 128
    return SwitchVLAConfig(
        preset="cpu",
        image_size=64,
        vision=_vision(3, [32, 64, 128], [1, 2, 4], 8, d_model),
        text=_text(d_model, 2, 4, 2 * d_model, 8, 256),
        language="minilm",
        chunk_size=50,
    )


def tiny() -> SwitchVLAConfig:
    """Every code path at the smallest size, for tests."""
    d_model = 32
    return SwitchVLAConfig(
        preset="tiny",
        image_size=32,
        vision=_vision(2, [16, 32], [1, 2], 4, d_model),
        text=_text(d_model, 1, 2, 64, 8, 128),
        language="minilm",
        chunk_size=8,
    )


PRESETS = {"tiny": tiny, "cpu": cpu, "florence2_base": florence2_base}


def make_config(preset: str, **overrides: Any) -> SwitchVLAConfig:
    """A named preset with field overrides (e.g. `chunk_size=100`, `text={"d_model": 256}`)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown model preset {preset!r}; valid: {list(PRESETS)}")
    config = PRESETS[preset]()
    config.validate()
    return config.with_overrides(**overrides) if overrides else config
