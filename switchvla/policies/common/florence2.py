"""The Florence-2 parts SwitchVLA is built from: DaViT vision tower, its image projector, and the
BART encoder-decoder of the language model (transformers' native `Florence2*` classes).

`pretrained_path` set: the parts come from `Florence2ForConditionalGeneration.from_pretrained`
on that local folder (nothing is downloaded), and the config's sizes must match the folder's.
Unset (or when rebuilding a checkpoint whose weights are loaded next): random initialisation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from torch import nn

from switchvla.policies.switchvla.configuration_switchvla import SwitchVLAConfig

ATTENTION = "sdpa"  # the decoder needs custom (prefix) masks, which sdpa takes as-is


@dataclass
class Florence2Parts:
    vision_tower: nn.Module | None  # DaViT backbone (None for the state observation)
    projector: nn.Module | None  # Florence2MultiModalProjector: grid -> tokens of d_model
    language_model: nn.Module  # BartModel: .shared, .encoder, .decoder


def florence2_config(config: SwitchVLAConfig):
    from transformers import BartConfig, Florence2Config, Florence2VisionConfig

    text = BartConfig(**config.text)
    vision = Florence2VisionConfig(**config.vision) if config.vision else Florence2VisionConfig()
    full = Florence2Config(vision_config=vision, text_config=text)
    full._attn_implementation = ATTENTION
    full.text_config._attn_implementation = ATTENTION
    return full


def build_parts(config: SwitchVLAConfig, *, load_pretrained: bool = True) -> Florence2Parts:
    """Random or pretrained Florence-2 parts sized by `config`."""
    if load_pretrained and config.pretrained_path:
        return _pretrained_parts(config)
    if config.observation == "state":
        from transformers import BartConfig, BartModel

        text = BartConfig(**config.text)
        text._attn_implementation = ATTENTION
        return Florence2Parts(None, None, BartModel(text))
    from transformers import Florence2Model

    model = Florence2Model(florence2_config(config))
    return Florence2Parts(model.vision_tower, model.multi_modal_projector, model.language_model)


def _pretrained_parts(config: SwitchVLAConfig) -> Florence2Parts:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from transformers import Florence2ForConditionalGeneration

    path = config.pretrained_path
    if not os.path.isdir(str(path)):
        raise FileNotFoundError(f"pretrained_path {path!r} is not a local Florence-2 folder")
    model = Florence2ForConditionalGeneration.from_pretrained(path, attn_implementation=ATTENTION)
    loaded = model.config
    checks = {"text.d_model": (loaded.text_config.d_model, config.d_model)}
    if config.observation == "rgb":
        checks["vision.embed_dim"] = (
            list(loaded.vision_config.embed_dim),
            list(config.vision["embed_dim"]),
        )
        checks["vision.depths"] = (
            list(loaded.vision_config.depths),
            list(config.vision["depths"]),
        )
    for key in ("encoder_layers", "decoder_layers", "vocab_size"):
        checks[f"text.{key}"] = (getattr(loaded.text_config, key), config.text[key])
    wrong = {k: v for k, v in checks.items() if v[0] != v[1]}
    if wrong:
        detail = ", ".join(f"{k}: folder {a} vs config {b}" for k, (a, b) in wrong.items())
        raise ValueError(f"pretrained Florence-2 at {path} does not match the config ({detail})")
    inner = model.model
    if config.observation == "state":
        return Florence2Parts(None, None, inner.language_model)
    return Florence2Parts(inner.vision_tower, inner.multi_modal_projector, inner.language_model)
