"""Model configs to and from plain dicts, one rule for every family: a config read from a
checkpoint's `config.json` or a user's overrides names only fields the config has, and a wrong
field is an error that lists the valid ones (a typo is never silently dropped)."""

from __future__ import annotations

import copy
from dataclasses import fields
from typing import Any, TypeVar

T = TypeVar("T")


def refuse_unknown(config_type: type, names: Any, what: str) -> None:
    """A ValueError naming the fields among `names` that `config_type` lacks, and the valid ones."""
    known = {f.name for f in fields(config_type)}
    unknown = sorted(set(names) - known)
    if unknown:
        raise ValueError(f"{what} {unknown}; valid: {sorted(known)}")


def config_from_dict(config_type: type[T], family: str, raw: dict[str, Any]) -> T:
    """A validated `config_type` from a dict that may carry its `family` (checked, dropped)."""
    raw = dict(raw)
    found = raw.pop("family", family)
    if found != family:
        raise ValueError(f"model config of family {found!r}, expected {family!r}")
    refuse_unknown(config_type, raw, "model config has unknown fields")
    config = config_type(**copy.deepcopy(raw))
    config.validate()  # type: ignore[attr-defined]
    return config
