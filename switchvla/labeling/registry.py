"""Labelers by name, built from `configs/labeling/<name>.yaml` plus command-line overrides."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from robots.description import GraspGeometry
from switchvla.labeling.base import DEFAULT_ARMS, Labeler
from switchvla.labeling.config import build, load_yaml
from switchvla.labeling.gripper import GripperLabeler
from switchvla.labeling.noisy_oracle import NoisyOracleLabeler
from switchvla.labeling.sim import SimLabeler
from switchvla.labeling.vlm import VLMConfig, VLMLabeler

LABELERS = ("sim", "gripper", "vlm", "noisy_oracle")


def make_labeler(
    name: str,
    *,
    arms: tuple[str, ...] = DEFAULT_ARMS,
    config_path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    gripper: GraspGeometry | None = None,
) -> Labeler:
    """Labeler `name` from its config file, then `overrides` (None values skipped).

    `gripper`: the robot's grasp geometry; its "shut on nothing" and "open" openings are the
    gripper thresholds wherever the labeler's file does not set them."""
    if name not in LABELERS:
        raise ValueError(f"unknown labeler {name!r}; valid: {list(LABELERS)}")
    raw = load_yaml(name, config_path)
    raw.update({k: v for k, v in (overrides or {}).items() if v is not None})
    section = {"gripper": "heuristic", "vlm": "gripper"}.get(name)
    if gripper is not None and section is not None:
        thresholds = dict(raw.get(section) or {})
        thresholds.setdefault("closed_width", gripper.empty_closed)
        thresholds.setdefault("open_width", gripper.open_threshold)
        raw[section] = thresholds
    where = f"labeler {name}"
    if name == "sim":
        return build(SimLabeler, raw, where)
    if name == "gripper":
        return dataclasses.replace(build(GripperLabeler, raw, where), arms=tuple(arms))
    if name == "noisy_oracle":
        return build(NoisyOracleLabeler, raw, where)
    return VLMLabeler(config=build(VLMConfig, raw, where), arms=tuple(arms))
