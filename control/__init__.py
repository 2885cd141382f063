"""Controller: IK (placo), minimum-jerk paths, home poses and the QP safety filter.

`control` is also the import name of the unrelated python-control package; every public name
is importable from its own module (`from control.safety_filter import SafetyFilter`), so a
later rename of this package is one move. Names load lazily: importing `control` alone pulls
in neither Pinocchio nor placo.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SafetyFilter": "control.safety_filter",
    "FilterReport": "control.safety_filter",
    "ChunkReport": "control.safety_filter",
    "SafetyFilterConfig": "control.safety_filter_config",
    "Proximity": "control.proximity",
    "PairDistances": "control.proximity",
    "Bounds": "control.limits.constraint",
    "Constraint": "control.limits.constraint",
    "ConfigurationLimit": "control.limits.configuration_limit",
    "VelocityLimit": "control.limits.velocity_limit",
    "AccelerationLimit": "control.limits.acceleration_limit",
    "GripperLimit": "control.limits.gripper_limit",
    "CollisionLimit": "control.limits.collision_limit",
    "Limit": "control.limits.limit",
    "BoundsLimit": "control.limits.limit",
    "RowsLimit": "control.limits.limit",
    "register_limit": "control.limits.registry",
    "JointPath": "control.trajectory",
    "PathLimits": "control.trajectory",
    "minimum_jerk": "control.trajectory",
    "minimum_jerk_duration": "control.trajectory",
    "minimum_jerk_path": "control.trajectory",
    "HomePoses": "control.home_poses",
    "UnknownTaskError": "control.home_poses",
    "ArmIK": "control.ik",
    "IKConfig": "control.ik",
    "IKResult": "control.ik",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'control' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return __all__
