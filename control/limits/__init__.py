"""One module per limit; each returns bounds or rows on the 16-value step of the target."""

from control.limits.acceleration_limit import AccelerationLimit
from control.limits.collision_limit import CollisionLimit
from control.limits.configuration_limit import ConfigurationLimit
from control.limits.constraint import Bounds, Constraint
from control.limits.gripper_limit import GripperLimit
from control.limits.velocity_limit import VelocityLimit

__all__ = [
    "AccelerationLimit",
    "Bounds",
    "CollisionLimit",
    "ConfigurationLimit",
    "Constraint",
    "GripperLimit",
    "VelocityLimit",
]
