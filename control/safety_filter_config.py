"""Typed configuration of the safety filter (`configs/controller/*.yaml` holds its keys).

Every field is checked on construction, and a bad value names the field and its valid values,
so a typo in a hydra override fails before the first step rather than at run time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from control.limits.registry import DEFAULT_LIMITS, limit_names
from robots.description import RobotConfig

#: Per-solver options that make answers accurate enough for a safety filter. OSQP's defaults
#: stop at a 4.5e-3 error in our tests; these give 1e-6 (polishing recovers the active set).
DEFAULT_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-6, "eps_rel": 1e-6, "polishing": True, "max_iter": 20000},
    "proxqp": {"eps_abs": 1e-9},
    "daqp": {},
}


def available_solvers() -> list[str]:
    import qpsolvers

    return sorted(qpsolvers.available_solvers)


def _plain(value: Any) -> Any:
    """Hydra/OmegaConf containers to plain dicts and lists (they are Mappings and Sequences)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, str):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class SafetyFilterConfig:
    """What the filter enforces and how it solves for the closest safe target."""

    #: QP solver name, one of `qpsolvers.available_solvers`. daqp is the default by measurement
    #: (see `python -m switchvla.bench control`): about 10x faster than proxqp, 25x than osqp.
    solver: str = "daqp"
    #: Control rate: one filter step is one 1/control_hz s change of the commanded target.
    control_hz: float = 15.0
    #: Distance (rad) kept from each arm joint's URDF position limit.
    position_margin: float = 0.02
    #: Fraction of the URDF velocity limit the target may move at.
    velocity_factor: float = 1.0
    #: Arm joint acceleration limits (rad/s^2), one per arm joint, applied to every arm.
    #: None: the robot config's `arm_acceleration_limit` (URDFs carry no acceleration limits).
    acceleration_limit: tuple[float, ...] | None = None
    #: Fraction of `acceleration_limit` the target may accelerate at.
    acceleration_factor: float = 1.0
    #: Gripper acceleration (m/s^2) used only for minimum-jerk paths (the filter clips the
    #: gripper to its range and leaves its rate to the force-limited finger actuator).
    gripper_acceleration_limit: float = 2.0
    #: The limits the filter stacks on each step, by registered name (`control.limits.registry`;
    #: a new limit is one module registered there plus its name here). Collision rows are not
    #: listed: `collision` switches them.
    limits: tuple[str, ...] = DEFAULT_LIMITS
    #: Enforce distances between the collision pairs of the robot model.
    collision: bool = True
    #: Smallest allowed capsule distance (m) per pair kind.
    min_distance: Mapping[str, float] = field(
        default_factory=lambda: {"self": 0.01, "cross": 0.03, "environment": 0.005}
    )
    #: Pairs closer than this (m) get a collision row.
    detection_distance: float = 0.10
    #: Fraction of the gap to `min_distance` a pair may close in one step (0 < gain <= 1).
    collision_gain: float = 0.5
    #: Fast pairs get rows early: from min_distance + s (1 + 1/gain), s = this times the
    #: certified bound of the last step's approach (0 turns the look-ahead off).
    speed_lookahead: float = 1.0
    #: Re-solves allowed when the exact distances at the solution undercut the linear model.
    max_refinements: int = 2
    #: How far (m) an exact distance after a step may fall below its minimum (the linear
    #: model's second-order error; the capsules are already padded) before a re-solve.
    distance_tolerance: float = 0.001
    #: The filter steps from its own last safe target; when the `current_command` it is given
    #: (e.g. measured joints) is farther than this (rad, arm joints) from it, it restarts there.
    resync_tolerance: float = 0.25
    #: How far (rad; m for the fingers) a `current_command` may lie past the URDF range and
    #: still be a state the robot can be in: MuJoCo's joint limits are soft and encoders are
    #: noisy (`switchvla.bench safety` measures up to 0.008 rad and 0.006 m under hostile
    #: targets). Farther out it is a fault: the filter holds (see `control.safety_filter`).
    range_slack: float = 0.02
    #: Cost weights of the arm joints and of the grippers in the closest-target QP.
    arm_weight: float = 1.0
    gripper_weight: float = 1.0
    #: Extra solver options, by solver name, merged over DEFAULT_SOLVER_OPTIONS.
    solver_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.limits, Sequence) and not isinstance(self.limits, str):
            object.__setattr__(self, "limits", tuple(self.limits))  # a yaml list compares equal
        self._validate()

    @property
    def dt(self) -> float:
        return 1.0 / self.control_hz

    @staticmethod
    def from_dict(raw: Mapping[str, Any] | None) -> SafetyFilterConfig:
        """Build from a plain or hydra dict; unknown keys are an error listing the known ones."""
        raw = _plain(raw or {})
        known = {f.name for f in fields(SafetyFilterConfig)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(
                f"controller config: unknown field(s) {unknown}; valid: {sorted(known)}"
            )
        values = dict(raw)
        if values.get("acceleration_limit") is not None:
            values["acceleration_limit"] = tuple(float(v) for v in values["acceleration_limit"])
        return SafetyFilterConfig(**values)

    def options_for(self, solver: str) -> dict[str, Any]:
        options = dict(DEFAULT_SOLVER_OPTIONS.get(solver, {}))
        options.update(self.solver_options.get(solver, {}))
        return options

    # --- derived limits in command order ---------------------------------------------------------
    def command_velocity(self, robot: RobotConfig) -> np.ndarray:
        """Velocity limits (units/s) of the 16 command values after `velocity_factor`."""
        return self.velocity_factor * robot.command_velocity_limit

    def command_acceleration(self, robot: RobotConfig) -> np.ndarray:
        """Acceleration limits (units/s^2) of the 16 command values after `acceleration_factor`."""
        limit = self.acceleration_limit or robot.arm_acceleration_limit
        if len(limit) != robot.arm_dof:
            raise ValueError(
                f"controller.acceleration_limit has {len(limit)} values, "
                f"expected {robot.arm_dof} (one per arm joint of {robot.name})"
            )
        arm = list(limit) * robot.n_arms
        grip = [self.gripper_acceleration_limit] * robot.n_arms
        return self.acceleration_factor * np.array(arm + grip, dtype=float)

    # --- validation ------------------------------------------------------------------------------
    def _validate(self) -> None:
        solvers = available_solvers()
        if self.solver not in solvers:
            raise ValueError(f"controller.solver {self.solver!r} unavailable; valid: {solvers}")
        for name in self.solver_options:
            if name not in solvers:
                raise ValueError(
                    f"controller.solver_options has unknown solver {name!r}; valid: {solvers}"
                )
        positive = {
            "control_hz": self.control_hz,
            "detection_distance": self.detection_distance,
            "gripper_acceleration_limit": self.gripper_acceleration_limit,
            "resync_tolerance": self.resync_tolerance,
            "distance_tolerance": self.distance_tolerance,
            "arm_weight": self.arm_weight,
            "gripper_weight": self.gripper_weight,
        }
        for name, value in positive.items():
            _check_number(name, value, "> 0", lambda v: v > 0)
        for name in ("velocity_factor", "acceleration_factor", "collision_gain"):
            _check_number(name, getattr(self, name), "in (0, 1]", lambda v: 0 < v <= 1)
        _check_number("position_margin", self.position_margin, ">= 0", lambda v: v >= 0)
        _check_number("range_slack", self.range_slack, ">= 0", lambda v: v >= 0)
        _check_number("speed_lookahead", self.speed_lookahead, ">= 0", lambda v: v >= 0)
        if not isinstance(self.max_refinements, int) or self.max_refinements < 0:
            raise ValueError(
                f"controller.max_refinements must be an integer >= 0, got {self.max_refinements!r}"
            )
        self._validate_limits()
        if not isinstance(self.collision, bool):
            raise ValueError(f"controller.collision must be true or false, got {self.collision!r}")
        for i, value in enumerate(self.acceleration_limit or ()):
            _check_number(f"acceleration_limit[{i}]", value, "> 0", lambda v: v > 0)
        kinds = ("self", "cross", "environment")
        if set(self.min_distance) != set(kinds):
            raise ValueError(
                f"controller.min_distance must give exactly the pair kinds {list(kinds)}, "
                f"got {sorted(self.min_distance)}"
            )
        for kind, value in self.min_distance.items():
            _check_number(f"min_distance.{kind}", value, ">= 0", lambda v: v >= 0)
            if value >= self.detection_distance:
                raise ValueError(
                    f"controller.min_distance.{kind} = {value} must be below "
                    f"controller.detection_distance = {self.detection_distance}"
                )

    def _validate_limits(self) -> None:
        valid = limit_names()
        limits = self.limits
        if not isinstance(limits, tuple) or not all(isinstance(n, str) for n in limits):
            raise ValueError(
                f"controller.limits must be a list of limit names, got {limits!r}; valid: {valid}"
            )
        unknown = [name for name in limits if name not in valid]
        if unknown:
            hint = (
                " (collision rows are switched by controller.collision)"
                if "collision" in unknown
                else ""
            )
            raise ValueError(
                f"controller.limits has unknown limit(s) {unknown}{hint}; valid: {valid}"
            )
        repeated = sorted({name for name in limits if limits.count(name) > 1})
        if repeated:
            raise ValueError(f"controller.limits lists {repeated} more than once; valid: {valid}")


def _check_number(name: str, value: Any, rule: str, ok) -> None:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not number or not math.isfinite(value) or not ok(value):
        raise ValueError(f"controller.{name} must be a finite number {rule}, got {value!r}")
