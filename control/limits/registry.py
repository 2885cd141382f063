"""Config names of the safety filter's limits, and the factories that build them.

`SafetyFilterConfig.limits` lists names registered here; the filter builds each through its
factory and stacks what they return (`control.limits.limit`). A new limit is one module
(a `BoundsLimit` or `RowsLimit`) registered under a name, plus that name in the config:

    @register_limit("wrist_speed")
    def _wrist_speed(context: LimitContext) -> WristSpeedLimit:
        return WristSpeedLimit(context.robot, context.config.dt)

A factory gets a `LimitContext`: the robot description, the filter config, the arm and gripper
indices of the command, and the other limits (`context.limit(name)` builds or reuses one;
`context.lists(name)` says whether the config stacks it). Collision rows are not listed here:
the filter builds `CollisionLimit` itself, switched by `SafetyFilterConfig.collision`.

This module imports only numpy and the bound limits (no Pinocchio), so that the config can
check its names at load.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from control.limits.acceleration_limit import AccelerationLimit
from control.limits.configuration_limit import ConfigurationLimit
from control.limits.gripper_limit import GripperLimit
from control.limits.limit import Limit
from control.limits.velocity_limit import VelocityLimit
from robots.description import RobotConfig

#: `control.safety_filter_config.SafetyFilterConfig`, which imports this module to check its
#: `limits`: named here without importing it back.
FilterConfig = Any

__all__ = [
    "DEFAULT_LIMITS",
    "LIMIT_FACTORIES",
    "LimitContext",
    "LimitFactory",
    "build_limits",
    "limit_names",
    "register_limit",
]

#: The limits the filter stacks unless its config says otherwise (in this order).
DEFAULT_LIMITS = ("position", "velocity", "acceleration", "gripper")


class LimitContext:
    """What a factory builds its limit from: robot, config, index sets and the other limits."""

    def __init__(
        self, robot: RobotConfig, config: FilterConfig, listed: tuple[str, ...]
    ) -> None:
        self.robot = robot
        self.config = config
        self.listed = listed
        n = robot.command_dim
        #: Command indices of the arm joints (all arms) and of the grippers.
        self.arms = np.concatenate([np.arange(n)[robot.arm_slice(i)] for i in range(robot.n_arms)])
        self.grippers = np.array(robot.gripper_indices)
        #: URDF ranges of the command values.
        self.lower, self.upper = robot.command_lower.copy(), robot.command_upper.copy()
        self._built: dict[str, Limit] = {}
        self._building: list[str] = []

    def lists(self, name: str) -> bool:
        """Whether the config stacks the limit `name` (a dependency may be built regardless)."""
        return name in self.listed

    def limit(self, name: str) -> Limit:
        """The limit registered as `name`, built once per filter (listed or not)."""
        if name in self._built:
            return self._built[name]
        if name not in LIMIT_FACTORIES:
            raise KeyError(f"no limit registered as {name!r}; registered: {limit_names()}")
        if name in self._building:
            cycle = " -> ".join([*self._building, name])
            raise ValueError(f"limit factories depend on each other in a cycle: {cycle}")
        self._building.append(name)
        try:
            limit = LIMIT_FACTORIES[name](self)
        finally:
            self._building.pop()
        if not isinstance(limit, Limit) or limit.name != name:
            raise TypeError(
                f"the factory of limit {name!r} returned {limit!r}, not a Limit named {name!r}"
            )
        self._built[name] = limit
        return limit


#: Builds one limit from a `LimitContext`.
LimitFactory = Callable[[LimitContext], Limit]

#: Config name -> factory. Register through `register_limit`.
LIMIT_FACTORIES: dict[str, LimitFactory] = {}


def register_limit(
    name: str, factory: LimitFactory | None = None, *, replace: bool = False
) -> Callable[[LimitFactory], LimitFactory] | LimitFactory:
    """Register `factory` under `name` (usable as a decorator: `@register_limit("name")`).

    A name already registered needs `replace=True`. Register before building the config that
    lists the name: `SafetyFilterConfig` checks its `limits` against this registry.
    """

    def add(factory: LimitFactory) -> LimitFactory:
        if not isinstance(name, str) or not name or ":" in name:
            raise ValueError(f"a limit name is a non-empty string without ':', got {name!r}")
        if name == "collision":
            raise ValueError("'collision' is the filter's own row limit (controller.collision)")
        if name in LIMIT_FACTORIES and not replace:
            raise ValueError(f"a limit is already registered as {name!r} (pass replace=True)")
        LIMIT_FACTORIES[name] = factory
        return factory

    return add if factory is None else add(factory)


def limit_names() -> list[str]:
    """The registered names, sorted (the valid entries of `SafetyFilterConfig.limits`)."""
    return sorted(LIMIT_FACTORIES)


def build_limits(robot: RobotConfig, config: FilterConfig) -> dict[str, Limit]:
    """The limits `config.limits` names, built in that order (name -> limit)."""
    context = LimitContext(robot, config, tuple(config.limits))
    return {name: context.limit(name) for name in config.limits}


# --- the built-in limits -------------------------------------------------------------------------
@register_limit("position")
def _position(context: LimitContext) -> ConfigurationLimit:
    """`position_margin` inside the arm joints' URDF range, braking in time within the
    acceleration limit (when stacked); above the room it takes to stop from the velocity
    limit's step the plain room serves (a fast path, exact: see `ConfigurationLimit`)."""
    arms = context.arms
    acceleration = context.limit("acceleration") if context.lists("acceleration") else None
    velocity = context.limit("velocity") if context.lists("velocity") else None
    return ConfigurationLimit(
        context.lower,
        context.upper,
        arms,
        context.config.position_margin,
        deceleration=None if acceleration is None else acceleration.max_change,
        max_step=None if velocity is None else velocity.max_step[arms],
    )


@register_limit("velocity")
def _velocity(context: LimitContext) -> VelocityLimit:
    """The URDF velocity limits of the arm joints times `velocity_factor`, per period."""
    robot, config = context.robot, context.config
    return VelocityLimit(
        robot.command_velocity_limit, config.dt, context.arms, config.velocity_factor
    )


@register_limit("acceleration")
def _acceleration(context: LimitContext) -> AccelerationLimit:
    """`acceleration_limit` (or the robot's) times `acceleration_factor`, on the arm joints."""
    acceleration = context.config.command_acceleration(context.robot)  # validates its length
    return AccelerationLimit(acceleration, context.config.dt, context.arms)


@register_limit("gripper")
def _gripper(context: LimitContext) -> GripperLimit:
    """The grippers' URDF range (their rate is left to the finger actuator)."""
    return GripperLimit(context.lower, context.upper, context.grippers)
