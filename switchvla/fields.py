"""Config mappings checked against the dataclass they configure, one error wording for all."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any


def reject_unknown_fields(raw: Mapping[str, Any], cls: type, where: str) -> None:
    """A misspelt key must not be silently ignored: name it, and the valid ones."""
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ValueError(f"{where}: unknown fields {unknown}; valid: {sorted(known)}")


def typed_fields(
    raw: Mapping[str, Any], cls: type, where: str, skip: tuple[str, ...] = ()
) -> dict[str, Any]:
    """`raw`'s entries for the fields of `cls` (unknown keys refused), each cast to the type of
    the field's default (`1` -> `1.0` for a float setting); the `skip` fields left to the
    caller."""
    reject_unknown_fields(raw, cls, where)
    return {
        f.name: type(f.default)(raw[f.name])
        for f in fields(cls)
        if f.name in raw and f.name not in skip
    }
