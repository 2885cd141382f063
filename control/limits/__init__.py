"""One module per limit; each returns bounds or rows on the 16-value step of the target.

Every limit implements `control.limits.limit` (`BoundsLimit` or `RowsLimit`); the filter
stacks those its config names, built through `control.limits.registry`. Names load lazily,
so the config can check limit names without pulling in Pinocchio (`CollisionLimit` does).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "AccelerationLimit": "control.limits.acceleration_limit",
    "Bounds": "control.limits.constraint",
    "BoundsLimit": "control.limits.limit",
    "CollisionLimit": "control.limits.collision_limit",
    "ConfigurationLimit": "control.limits.configuration_limit",
    "Constraint": "control.limits.constraint",
    "DEFAULT_LIMITS": "control.limits.registry",
    "GripperLimit": "control.limits.gripper_limit",
    "LIMIT_FACTORIES": "control.limits.registry",
    "Limit": "control.limits.limit",
    "LimitContext": "control.limits.registry",
    "RowsLimit": "control.limits.limit",
    "VelocityLimit": "control.limits.velocity_limit",
    "build_limits": "control.limits.registry",
    "limit_names": "control.limits.registry",
    "register_limit": "control.limits.registry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'control.limits' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return __all__
