"""Labeler settings from `configs/labeling/<name>.yaml` into typed dataclasses."""

from __future__ import annotations

import dataclasses
import os
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

#: Same override as switchvla.config: `SWITCHVLA_CONFIGS` points at another configs folder.
CONFIG_DIR = Path(
    os.environ.get("SWITCHVLA_CONFIGS", Path(__file__).resolve().parents[2] / "configs")
)
T = TypeVar("T")


def load_yaml(name: str, path: str | Path | None = None) -> dict[str, Any]:
    """The raw settings of labeler `name` (or of the file `path`); {} if there is no file."""
    file = Path(path) if path is not None else CONFIG_DIR / "labeling" / f"{name}.yaml"
    if not file.is_file():
        if path is not None:
            raise ValueError(f"labeling config {file} does not exist")
        return {}
    raw = yaml.safe_load(file.read_text()) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"labeling config {file} must be a mapping")
    return raw


def build(cls: type[T], raw: dict[str, Any], where: str) -> T:
    """`cls(**raw)` with nested dataclasses, failing on unknown keys with the valid ones named."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"{where}: unknown settings {unknown}; valid: {sorted(names)}")
    values = {}
    for key, value in raw.items():
        kind = hints.get(key)
        if dataclasses.is_dataclass(kind) and isinstance(kind, type):
            value = build(kind, value or {}, f"{where}.{key}")
        elif kind is not None and typing.get_origin(kind) is tuple and isinstance(value, list):
            value = tuple(value)
        values[key] = value
    return cls(**values)
