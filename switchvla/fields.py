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
