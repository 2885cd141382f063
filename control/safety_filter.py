"""The safety filter: the closest safe next target to whatever the policy proposes.

Each control step it solves

    minimise   1/2 (dq - dq_p)^T W (dq - dq_p)        dq_p = proposal - current
    subject to the bounds of the listed limits            (`SafetyFilterConfig.limits`)
               collision rows  -J_d dq <= k (d - d_min)   (`CollisionLimit`)

By default the limits are position, velocity, acceleration and gripper bounds; each is one
module of `control.limits` implementing `control.limits.limit`, built through the registry
`control.limits.registry`, so a new limit is one module and one config entry.

and returns current + dq. Bounds alone are solved exactly by clipping (W is diagonal), so the QP
solver only runs when a collision row binds. Rows are made only for pairs that need them: within
the detection distance, which grows with the speed of the last step (fast pairs are slowed down
early), and close enough for the clipped proposal to make their row bind (a certified bound:
other rows hold there whatever their Jacobian). A solution that moves elsewhere is caught by the
exact check after the step (2. below).

Two "current" configurations: the step dq is counted from the filter's own last safe target
(velocity and acceleration limits are limits on the commanded motion), while the collision rows
are linearised where the robot is (the `current_command` it is given, e.g. measured joints).
Given the target itself, both coincide. A servo tracking a moving target lags it by about
its velocity times a per-joint time constant, so where the robot is after the next period lies
between two ends: caught up, at the new target (it stops), or still lagging by the same offset,
at where it is plus dq (it keeps its speed). Each row holds at both ends, hence along the whole
segment between them: a lag whose catching up would carry a pair apart is no credit for the
target to approach it (measured in `bench safety`: the robot sliding along the table at full
speed ran up to 1 cm below targets kept at d_min).

Guarantees, in order of priority:
1. Nothing non-finite, wrongly shaped or outside the URDF joint range is ever returned.
2. Collision distances: after solving, any pair the step could have brought below its d_min
   (by a certified bound on how far the step moves each body, `Proximity.approach_bound`) is
   checked exactly at both ends the rows model, the new target and the robot moved by the step
   (where it is plus dq); if one undercuts d_min by more than `distance_tolerance`
   (the linear model's second-order error), its row is added or tightened and the QP solved
   again (`max_refinements` times), then the step is shortened, down to zero. A pair already
   closer than d_min may not get any closer (by more than that tolerance).
3. Velocity limits, then acceleration limits: if the QP is infeasible (a row cannot be met
   within the acceleration limit, e.g. a fast approach), the filter brakes as hard as the
   acceleration limit allows; if braking alone would break a collision row, the acceleration
   limit is relaxed for that step (reported in `relaxed`) rather than the distance.

A proposal that is non-finite, wrongly shaped, or not a real number (bool, complex, object and
string arrays are refused, not cast) never passes: the filter holds, braking from the last
step's velocity within the acceleration limit, and says why.

The `current_command` is trusted only when it is a state the robot can be in; otherwise the step
is a fault (`FilterReport.fault`): the filter holds exactly as for a bad proposal, braking
within the limits from its own last safe target, so a wrong state (a sensor fault, a caller
bug) can never move the target farther than one step's velocity limit. A state is possible
when it is a finite real 16-vector, within the URDF range by `range_slack` (soft joint limits,
encoder noise), and each arm joint is within `resync_tolerance` + m_robot + m_target of the last
safe target: the filter accepted the robot at most `resync_tolerance` behind the target before,
and since then the robot moved at most m_robot (its URDF velocity limit over one period) and the
target at most m_target (the listed velocity limit's step; unbounded if none is listed). A robot
commanded by this filter alone therefore never trips it; after anything else moves the robot (a
reset, a hand guiding it), call `reset`. Only a possible state farther than `resync_tolerance`
from the last target re-anchors the filter there (at rest); fingers are checked for range only
(a gripper holding an object stays open whatever its target).
"""

from __future__ import annotations

import gc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from control.limits.collision_limit import CollisionLimit
from control.limits.constraint import Bounds, Constraint
from control.limits.limit import BoundsLimit, RowsLimit
from control.limits.registry import DEFAULT_LIMITS, build_limits
from control.proximity import PairDistances, Proximity
from control.qp import solve_closest
from control.safety_filter_config import SafetyFilterConfig
from robots.pinocchio_model import RobotKinematics

__all__ = ["ChunkReport", "FilterReport", "SafetyFilter", "SafetyFilterConfig"]

#: Slack (command units) accepted on bounds and rows when checking a solution or a chunk.
TOLERANCE = 1e-6


@dataclass(frozen=True)
class FilterReport:
    """What one filter step did.

    `correction` is |safe_target - proposal| (L2, command units; nan for an invalid proposal).
    `min_distance` is the smallest pair distance (m) where the robot is (where the rows were
    linearised), `min_distance_pair` its pair: exact for every pair that could get a row, a
    certified lower bound (above the row distance) for the others. `solver` is "clip" when
    clipping to the bounds was already optimal, a QP solver's name when one ran, or "hold" when
    the filter braked without a solve. `relaxed` names limits given up for this step (only
    "acceleration", to keep a distance); `reason` says why whenever the step was not nominal.
    `fault` is True when `current_command` was not a state the robot can be in (see the module
    docstring): the step held at the last safe target, and `reason` names the joint.
    """

    held: bool
    reason: str | None
    solver: str
    collision_rows: int
    refinements: int
    relaxed: tuple[str, ...]
    fault: bool = False
    # Worked out on first access only (most callers never look): see the properties below.
    # `_active_names` gets the report itself: a closure over it would make every report a
    # reference cycle, garbage only the cyclic collector frees (see `SafetyFilter.filter`).
    _active_names: Callable[[FilterReport], tuple[str, ...]] = field(
        default=lambda report: (), repr=False, compare=False
    )
    _measures: Callable[[], tuple[float, float, float, str | None]] = field(
        default=lambda: (float("nan"), float("nan"), float("inf"), None),
        repr=False,
        compare=False,
    )

    @cached_property
    def active(self) -> tuple[str, ...]:
        """Names of the bounds and rows binding at the safe target ("velocity:left/..." etc.)."""
        return self._active_names(self)

    @cached_property
    def _measured(self) -> tuple[float, float, float, str | None]:
        return self._measures()

    @property
    def correction(self) -> float:
        return self._measured[0]

    @property
    def moved(self) -> float:
        """How far the filter moved the proposal: `correction` under the name callers use."""
        return self._measured[0]

    @property
    def max_correction(self) -> float:
        return self._measured[1]

    @property
    def min_distance(self) -> float:
        return self._measured[2]

    @property
    def min_distance_pair(self) -> str | None:
        return self._measured[3]

    @property
    def modified(self) -> bool:
        return self.held or not self.correction <= TOLERANCE

    def __repr__(self) -> str:
        return (
            f"FilterReport(held={self.held}, fault={self.fault}, reason={self.reason!r}, "
            f"solver={self.solver!r}, collision_rows={self.collision_rows}, "
            f"refinements={self.refinements}, "
            f"relaxed={self.relaxed}, correction={self.correction:.4g}, "
            f"max_correction={self.max_correction:.4g}, min_distance={self.min_distance:.4g}, "
            f"min_distance_pair={self.min_distance_pair!r}, active={self.active})"
        )


@dataclass(frozen=True)
class ChunkReport:
    """Result of checking a chunk of future targets without executing it.

    `first_unsafe_step` indexes the chunk (0 = its first target); None when all are safe.
    `min_distance` is the smallest exactly computed pair distance over the checked steps.
    """

    safe: bool
    first_unsafe_step: int | None
    reason: str | None
    min_distance: float
    steps_checked: int


class SafetyFilter:
    """Projects proposed 16-value targets onto the safe set, one control step at a time.

    Each step starts from the filter's own last safe target (see `_checked_current`), so
    `current_command` may be the commanded target or the measured joints; the filter also
    tracks the target before it, to know the last step's velocity.
    """

    #: The default limits (`SafetyFilterConfig.limits`); an instance stacks `limit_names`.
    LIMITS = DEFAULT_LIMITS

    def __init__(self, kinematics: RobotKinematics, config: SafetyFilterConfig | None = None):
        self.config = config = config or SafetyFilterConfig()
        self.kinematics = kinematics
        robot = self.robot = kinematics.config
        n = self.n = robot.command_dim
        arms = np.concatenate([np.arange(n)[robot.arm_slice(i)] for i in range(robot.n_arms)])
        grippers = np.array(robot.gripper_indices)
        self.lower, self.upper = robot.command_lower.copy(), robot.command_upper.copy()
        #: The listed limits by name, in the config's order.
        self.limits = build_limits(robot, config)
        # The limits with a part beyond their bounds: the last step is kept within the velocity
        # limit, holding brakes within the acceleration limit. None when not listed.
        self.configuration_limit = self.limits.get("position")
        self.velocity_limit = self.limits.get("velocity")
        self.acceleration_limit = self.limits.get("acceleration")
        self.gripper_limit = self.limits.get("gripper")
        self._max_step = getattr(self.velocity_limit, "max_step", np.full(n, np.inf))
        # A possible current_command (module docstring): in range, and arm joints within reach.
        self._state_lower = self.lower - config.range_slack
        self._state_upper = self.upper + config.range_slack
        robot_step = robot.command_velocity_limit * config.dt
        self._reach = config.resync_tolerance + robot_step + self._max_step
        self._braking = getattr(self.acceleration_limit, "braking_step", np.zeros_like)
        # Bounds are stacked yielding limits first (the position range), then in list order.
        bound_limits = [lim for lim in self.limits.values() if isinstance(lim, BoundsLimit)]
        bound_limits.sort(key=lambda lim: not lim.yields)
        self._bound_limits = tuple(bound_limits)
        self._step_bounds = tuple(lim.step_bounds for lim in bound_limits)
        self._row_limits = tuple(lim for lim in self.limits.values() if isinstance(lim, RowsLimit))
        #: Names of the stacked bounds in stack order (the prefixes of the names in reports).
        self.limit_names = tuple(lim.name for lim in bound_limits)
        self._layout = _Layout.of(bound_limits)
        self._relaxable = tuple(lim.name for lim in bound_limits if lim.relaxable)
        relaxable = " and ".join(self._relaxable) or "no"
        self._relaxed_text = f"{relaxable} limit{'s' if len(self._relaxable) > 1 else ''} relaxed"
        self.proximity = Proximity(kinematics)
        self.collision_limit = CollisionLimit(
            self.proximity,
            config.min_distance,
            config.detection_distance,
            config.collision_gain,
            config.speed_lookahead,
        )
        self.weights = np.full(n, config.arm_weight)
        self.weights[grippers] = config.gripper_weight
        self._hessian = np.diag(self.weights)
        self.solver_options = config.options_for(config.solver)
        self._arms, self._grippers = arms, grippers
        # Arms come first in the command order: a slice is cheaper than fancy indexing.
        self._arm_part = slice(0, arms.size) if np.array_equal(arms, np.arange(arms.size)) else arms
        self._names = np.array(
            [[f"{kind}:{name}" for name in robot.command_names] for kind in self.limit_names],
            dtype=object,
        ).reshape(len(self.limit_names), n)
        self._min_distance = self.collision_limit.min_distance
        self._last_base: np.ndarray | None = None
        self._last_target: np.ndarray | None = None

    # --- state ---------------------------------------------------------------------------------
    def reset(self, command: np.ndarray) -> None:
        """Start from rest at `command` (it must be finite and of the right shape)."""
        problem = _vector_problem(command, self.n)
        if problem is not None:
            raise ValueError(f"SafetyFilter.reset: command {problem}")
        command = np.minimum(np.maximum(np.asarray(command, float), self.lower), self.upper)
        self._last_base = command.copy()
        self._last_target = command.copy()

    @property
    def last_target(self) -> np.ndarray | None:
        return None if self._last_target is None else self._last_target.copy()

    def _checked_current(
        self, current: object, reasons: list[str]
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Where this step starts (`base`: the last safe target), where the robot is, and
        whether `current` was a fault (a state the robot cannot be in: see the module docstring).

        The filter steps from its own last target, so measured joints (which lag the target and,
        for a gripper holding an object, stay open) can be passed as `current_command`; they are
        where the robot is, so the collision rows are linearised there (see `filter`). When the
        arm joints of `current` are more than `resync_tolerance` from the last target (a first
        call without reset, or a robot held back) but still within reach, the filter restarts
        from `current`, at rest. On a fault both are the last safe target.
        """
        problem = _vector_problem(current, self.n)
        last = self._last_target
        gap = None
        if problem is None:
            current = np.array(current, dtype=float)
            problem = self._outside_range(current)
            if problem is None and last is not None:
                gap = np.abs(current[self._arm_part] - last[self._arm_part])
                problem = self._out_of_reach(gap)
        if problem is not None:
            if last is None:
                raise ValueError(f"current_command {problem} and no safe target yet: call reset()")
            reasons.append(f"fault: current_command {problem}; holding at the last safe target")
            return last, last, True
        if gap is None:
            self._last_base = current
            return current, current, False
        largest = float(gap.max())
        if largest <= self.config.resync_tolerance:
            return last, current, False
        reasons.append(
            f"current_command is {largest:.3f} rad from the last safe target: restarting from it"
        )
        self._last_base = current
        return current, current, False

    def _outside_range(self, current: np.ndarray) -> str | None:
        """Why `current` lies past the URDF range by more than `range_slack`, or None."""
        outside = (current < self._state_lower) | (current > self._state_upper)
        if not outside.any():
            return None
        j = int(np.flatnonzero(outside)[0])
        return (
            f"puts {self.robot.command_names[j]} at {current[j]:.4g}, outside its range "
            f"[{self.lower[j]:.4g}, {self.upper[j]:.4g}]"
        )

    def _out_of_reach(self, gap: np.ndarray) -> str | None:
        """Why arm joints `gap` from the last target are more than the robot could lag, or None."""
        reach = self._reach[self._arm_part]
        beyond = gap > reach
        if not beyond.any():
            return None
        j = int(np.argmax(np.where(beyond, gap - reach, -np.inf)))
        name = np.asarray(self.robot.command_names)[self._arm_part][j]
        return (
            f"puts {name} {gap[j]:.3f} rad from the last safe target, farther than the robot "
            f"can be from it ({reach[j]:.3f} rad)"
        )

    def _previous_step(self, base: np.ndarray) -> np.ndarray:
        """The last executed step (base - previous base), within the velocity bound."""
        if self._last_base is None:
            return np.zeros(self.n)
        limit = self._max_step
        step = np.minimum(np.maximum(base - self._last_base, -limit), limit)
        step[self._grippers] = 0.0
        return step

    # --- the step ------------------------------------------------------------------------------
    def filter(
        self, current_command: np.ndarray, proposal: np.ndarray
    ) -> tuple[np.ndarray, FilterReport]:
        """The safe next target closest to `proposal`, and a report of what was changed.

        Python's cyclic garbage collector is paused for the step: a full collection runs inside
        whichever call allocates past its threshold and costs time in proportion to the whole
        heap (74 ms measured with 370k live objects, as in a loop holding a policy), which made
        the filter's worst case. A collection that falls due runs at the caller's next
        allocation instead; the step itself leaves no cyclic garbage.
        """
        if not gc.isenabled():
            return self._step(current_command, proposal)
        gc.disable()
        try:
            return self._step(current_command, proposal)
        finally:
            gc.enable()

    def _step(
        self, current_command: np.ndarray, proposal: np.ndarray
    ) -> tuple[np.ndarray, FilterReport]:
        reasons: list[str] = []
        base, actual, fault = self._checked_current(current_command, reasons)
        offset = base - actual  # the robot's lag behind its target (zero if given the target)
        previous = self._previous_step(base)
        braking = self._braking(previous)
        problem = _vector_problem(proposal, self.n)
        if problem is not None:
            reasons.append(f"proposal {problem}; holding (braking)")
        held = problem is not None or fault
        step_p = braking if held else np.asarray(proposal, dtype=float) - base

        lower, upper = self._limit_stack(base, previous)
        bounds = _combine(lower, upper, relax_acceleration=False, layout=self._layout)
        if self.config.collision:
            # Rows for pairs within the speed-dependent detection distance of the last step
            # that the clipped proposal could bring close enough to bind; the exact check after
            # solving covers the rest (the solution may move elsewhere).
            # The move from where the robot is to either end of the rows (the target, or the
            # robot keeping its lag) is within |planned| + |offset| joint by joint.
            planned = np.minimum(np.maximum(step_p, bounds.lower), bounds.upper)
            moves = np.abs(planned) + np.abs(offset)
            row_limit = self.collision_limit.row_limit(previous, moves)
            rows, distances = self.collision_limit.constraint(actual, within=row_limit)
            rows = _shifted(rows, offset)
        else:
            rows, distances = Constraint.empty(self.n), None
        collision_rows = rows.rows
        extra = self._listed_rows(base, previous) if self._row_limits else None
        if extra is not None:
            rows = rows.stack(extra)
        step, solver, relaxed = self._solve(step_p, braking, bounds, lower, upper, rows, reasons)
        held = held or solver == "hold"
        refinements = 0
        if distances is not None:
            step, refinements, relaxed = self._verify(
                base,
                actual,
                row_limit,
                step,
                distances,
                bounds,
                lower,
                upper,
                relaxed,
                reasons,
                extra,
            )

        target = np.minimum(np.maximum(base + step, self.lower), self.upper)
        if not np.isfinite(target).all():  # unreachable by construction; never pass it on
            target, held = base.copy(), True
            reasons.append("non-finite target; holding")
        self._last_base, self._last_target = base, target.copy()
        report = self._report(
            target,
            None if problem else proposal,
            step,
            lower,
            upper,
            rows,
            collision_rows,
            distances,
            solver,
            held,
            refinements,
            relaxed,
            reasons,
            fault,
        )
        return target, report

    def _limit_stack(self, base: np.ndarray, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, n) lower and upper bounds of the k stacked limits, in `limit_names` order."""
        k = len(self._step_bounds)
        lower, upper = np.empty((k, self.n)), np.empty((k, self.n))
        for i, step_bounds in enumerate(self._step_bounds):
            step_bounds(base, previous, (lower[i], upper[i]))
        return lower, upper

    def _listed_rows(self, base: np.ndarray, previous: np.ndarray) -> Constraint:
        """The rows of the listed row limits (collision rows aside), on the step from `base`."""
        rows = self._row_limits[0].step_rows(base, previous)
        for limit in self._row_limits[1:]:
            rows = rows.stack(limit.step_rows(base, previous))
        return rows

    def _qp(self, target: np.ndarray, bounds: Bounds, rows: Constraint):
        return solve_closest(
            target,
            self.weights,
            bounds,
            rows,
            self.config.solver,
            self.solver_options,
            TOLERANCE,
            self._hessian,
        )

    def _solve(
        self,
        step_p: np.ndarray,
        braking: np.ndarray,
        bounds: Bounds,
        lower: np.ndarray,
        upper: np.ndarray,
        rows: Constraint,
        reasons: list[str],
    ) -> tuple[np.ndarray, str, tuple[str, ...]]:
        """Closest step within bounds and rows; on failure brake, relaxing acceleration last."""
        clipped = np.minimum(np.maximum(step_p, bounds.lower), bounds.upper)
        if rows.rows == 0 or (rows.G @ clipped - rows.h).max() <= TOLERANCE:
            return clipped, "clip", ()
        rows = _reachable_rows(rows, bounds)
        result = self._qp(step_p, bounds, rows)
        if result.ok:
            return result.x, self.config.solver, ()
        reasons.append(f"QP failed ({result.status}); braking")
        brake = np.minimum(np.maximum(braking, bounds.lower), bounds.upper)
        if (rows.G @ brake - rows.h).max() <= TOLERANCE:
            return brake, "hold", ()
        relaxed_bounds = _combine(lower, upper, relax_acceleration=True, layout=self._layout)
        result = self._qp(braking, relaxed_bounds, rows)
        if result.ok:
            reasons.append(f"braking would break a collision row: {self._relaxed_text}")
            return result.x, "hold", self._relaxable
        reasons.append(f"relaxed QP failed ({result.status}); stopping at the current target")
        return np.zeros(self.n), "hold", self._relaxable

    def _verify(
        self,
        base: np.ndarray,
        actual: np.ndarray,
        row_limit: np.ndarray,
        step: np.ndarray,
        distances: PairDistances,
        bounds: Bounds,
        lower: np.ndarray,
        upper: np.ndarray,
        relaxed: tuple[str, ...],
        reasons: list[str],
        extra: Constraint | None = None,
    ) -> tuple[np.ndarray, int, tuple[str, ...]]:
        """Exact distance check of the step where the motion bound cannot certify it.

        Distances `distances` were taken at `actual` (where the robot is); the robot moves from
        there to the target base + step. `extra` are the rows of the listed row limits, kept
        in every re-solve.
        """
        slack = self.config.distance_tolerance
        layout = self._layout
        offset = base - actual
        floor = np.minimum(self._min_distance, distances.distance) - slack
        n_pairs = self.proximity.n_pairs
        forced = tighten = None
        for refinement in range(self.config.max_refinements + 1):
            bad = self._undercut(base, actual, step, distances.distance, floor)
            if bad is None:
                return step, refinement, relaxed
            if refinement == self.config.max_refinements:
                break
            if forced is None:
                forced, tighten = np.zeros(n_pairs, dtype=bool), np.zeros(n_pairs)
            pairs, shortfall = bad
            forced[pairs] = True
            tighten[pairs] += shortfall + slack  # aim back at the minimum, not at the floor
            rows, _ = self.collision_limit.constraint(actual, forced, tighten, row_limit)
            rows = _shifted(rows, offset)
            if extra is not None:
                rows = rows.stack(extra)
            result = self._qp(step, bounds, rows) if not relaxed else None
            if result is None or not result.ok:
                relaxed_bounds = _combine(lower, upper, relax_acceleration=True, layout=layout)
                result = self._qp(step, relaxed_bounds, rows)
                if not relaxed and self._relaxable:
                    reasons.append(f"exact distances needed more room: {self._relaxed_text}")
                relaxed = self._relaxable
            if not result.ok:
                break
            step = result.x
        relaxed = self._relaxable
        for fraction in (0.5, 0.25):
            if self._undercut(base, actual, fraction * step, distances.distance, floor) is None:
                reasons.append(
                    f"exact distances undercut the linear model: step scaled by {fraction}"
                )
                return fraction * step, self.config.max_refinements, relaxed
        reasons.append("exact distances undercut the linear model: stopping at the current target")
        return np.zeros(self.n), self.config.max_refinements, relaxed

    def _undercut(
        self,
        base: np.ndarray,
        actual: np.ndarray,
        step: np.ndarray,
        before: np.ndarray,
        floor: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Pairs whose exact distance falls below `floor` at either end the rows model (the
        target base + step, or the robot keeping its lag: actual + step), with their largest
        shortfall, or None if none can.

        `before` are the distances at `actual` (exact, or certified lower bounds); the motion
        bound of the move from there to each end decides which pairs need an exact look, and
        only those get one (a coal call each).
        """
        shortfall = np.zeros(self.proximity.n_pairs)
        ends = (base + step, actual + step) if (base != actual).any() else (base + step,)
        for command in ends:
            at_risk = before - self.proximity.approach_matrix @ np.abs(command - actual) < floor
            if not at_risk.any():
                continue
            risky = np.flatnonzero(at_risk)
            after = self.proximity.exact_distances(command, risky)
            np.maximum.at(shortfall, risky, floor[risky] - after)
        below = shortfall > 0.0
        if not below.any():
            return None
        bad = np.flatnonzero(below)
        return bad, shortfall[bad]

    def _report(
        self,
        target,
        proposal,
        step,
        lower,
        upper,
        rows,
        collision_rows,
        distances,
        solver,
        held,
        refinements,
        relaxed,
        reasons,
        fault=False,
    ) -> FilterReport:
        names, pair_names = self._names, self.proximity.names
        distance = None if distances is None else distances.distance

        def measures() -> tuple[float, float, float, str | None]:
            if proposal is not None:
                diff = target - np.asarray(proposal, dtype=float)
                correction, max_correction = float(np.sqrt(diff @ diff)), float(np.abs(diff).max())
            else:
                correction = max_correction = float("nan")
            if distance is not None and distance.size:
                pair = int(np.argmin(distance))
                return correction, max_correction, float(distance[pair]), pair_names[pair]
            return correction, max_correction, float("inf"), None

        def active(report: FilterReport) -> tuple[str, ...]:
            if not (held or report.correction > TOLERANCE):
                return ()
            tol = 1e-9
            binding = (step <= lower + tol) & np.isfinite(lower)
            binding |= (step >= upper - tol) & np.isfinite(upper)
            found = list(names[binding])
            if rows.rows:
                found.extend(np.array(rows.names, dtype=object)[rows.G @ step - rows.h > -tol])
            return tuple(found)

        return FilterReport(
            held=held,
            reason="; ".join(reasons) if reasons else None,
            solver=solver,
            collision_rows=collision_rows,
            refinements=refinements,
            relaxed=relaxed,
            fault=fault,
            _active_names=active,
            _measures=measures,
        )

    # --- look-ahead ----------------------------------------------------------------------------
    def check_chunk(self, current_command: np.ndarray, chunk: np.ndarray) -> ChunkReport:
        """Check a chunk of future targets (T, 16) against every limit, without executing it.

        Step t is unsafe if it is non-finite, outside the (margin) position range, moves
        faster than the velocity limit or changes speed faster than the acceleration limit from
        step t-1 (the step before the chunk is the filter's last one), breaks another listed
        limit (`BoundsLimit.chunk_violations`, `RowsLimit.step_rows`), or brings any pair below
        its d_min. The chunk starts where `filter` would: from the last safe target when
        `current_command` is within `resync_tolerance` of it. Distances are only computed
        exactly where the motion bound since the last exact evaluation cannot certify them.
        """
        problem = _vector_problem(current_command, self.n)
        if problem is not None:
            raise ValueError(f"check_chunk: current_command {problem}")
        base = np.asarray(current_command, dtype=float)
        last = self._last_target
        arms = self._arms
        tolerance = self.config.resync_tolerance
        if last is not None and np.abs(base[arms] - last[arms]).max() <= tolerance:
            base, previous_step = last, self._previous_step(last)
        else:
            previous_step = np.zeros(self.n)
        chunk = np.asarray(chunk, dtype=float) if _is_numeric(chunk) else None
        if chunk is None or chunk.ndim != 2 or chunk.shape[1] != self.n:
            shape = None if chunk is None else chunk.shape
            return ChunkReport(
                False, 0, f"chunk has shape {shape}, expected (T, {self.n})", float("nan"), 0
            )
        first, reason = self._first_limit_violation(base, previous_step, chunk)
        horizon = chunk.shape[0] if first is None else first
        min_distance, checked = float("inf"), 0
        lower_bound: np.ndarray | None = None
        previous = base
        for t in range(horizon):
            step = chunk[t] - previous
            previous = chunk[t]
            checked = t + 1
            if lower_bound is not None:
                lower_bound = lower_bound - self.proximity.approach_bound(step)
                if np.all(lower_bound >= self._min_distance - TOLERANCE):
                    continue
            distances = self.proximity.evaluate(chunk[t], self._min_distance, jacobian=False)
            lower_bound = distances.distance
            if distances.exact.any():
                min_distance = min(min_distance, float(distances.distance[distances.exact].min()))
            bad = np.flatnonzero(
                distances.exact & (distances.distance < self._min_distance - TOLERANCE)
            )
            if bad.size:
                i = bad[np.argmin(distances.distance[bad])]
                return ChunkReport(
                    False,
                    t,
                    f"step {t}: {self.proximity.names[i]} at {distances.distance[i]:.4f} m, "
                    f"below its minimum {self._min_distance[i]:.4f} m",
                    min_distance,
                    checked,
                )
        return ChunkReport(first is None, first, reason, min_distance, checked)

    def _first_limit_violation(
        self, base: np.ndarray, previous_step: np.ndarray, chunk: np.ndarray
    ) -> tuple[int | None, str | None]:
        """First step breaking a non-collision limit, with a reason naming the joint (or row).

        Each listed bound limit checks the whole chunk (`BoundsLimit.chunk_violations`); every
        target must also lie in the URDF range (the filter never returns one outside it), a
        check merged with the position limit's (one "position" label). Listed row limits are
        checked step by step, up to the first step found unsafe.
        """
        names = self.robot.command_names
        finite = np.all(np.isfinite(chunk), axis=1)
        starts = np.vstack([base, chunk[:-1]])
        steps = chunk - starts
        previous = np.vstack([previous_step, steps[:-1]])
        previous[:, self._grippers] = 0.0
        checks: dict[str, tuple[np.ndarray, np.ndarray | None]] = {}

        def check(label: str, bad: np.ndarray, values: np.ndarray | None) -> None:
            if label in checks:  # one label, one check: the joint named is the first of both
                earlier, values = checks[label]
                bad = earlier | bad
            checks[label] = (bad, values)

        with np.errstate(invalid="ignore"):
            check("non-finite value", ~finite[:, None] & np.ones((1, self.n), bool), None)
            outside = (chunk < self.lower - TOLERANCE) | (chunk > self.upper + TOLERANCE)
            check("position", outside, chunk)
            for limit in self._bound_limits:
                check(limit.name, *limit.chunk_violations(starts, previous, steps, TOLERANCE))
        first, reason = None, None
        for label, (bad, values) in checks.items():
            rows = np.flatnonzero(bad.any(axis=1))
            if rows.size and (first is None or rows[0] < first):
                t = int(rows[0])
                j = int(np.flatnonzero(bad[t])[0])
                detail = "" if values is None else f" ({values[t, j]:.4f})"
                first, reason = t, f"step {t}: {label} of {names[j]}{detail}"
        for limit in self._row_limits:
            for t in range(chunk.shape[0] if first is None else first):
                if not finite[t]:
                    continue
                rows = limit.step_rows(starts[t], previous[t])
                violation = rows.violation(steps[t])
                if rows.rows and violation.max() > TOLERANCE:
                    i = int(np.argmax(violation))
                    first, reason = t, f"step {t}: {rows.names[i]} ({violation[i]:.4f})"
                    break
        return first, reason


@dataclass(frozen=True)
class _Layout:
    """Roles of the stacked bounds' rows: the first `yielding` rows yield to the others where
    they conflict (`BoundsLimit.yields`), and `kept` are the other rows that stay when the
    relaxable limits are relaxed (`BoundsLimit.relaxable`)."""

    yielding: int
    kept: np.ndarray

    @staticmethod
    def of(limits: Sequence[BoundsLimit]) -> _Layout:
        """The layout of `limits` stacked in this order (yielding limits must come first)."""
        yielding = sum(1 for limit in limits if limit.yields)
        if any(limit.yields for limit in limits[yielding:]):
            raise ValueError("yielding limits must be stacked first")
        kept = [i for i, limit in enumerate(limits) if not (limit.yields or limit.relaxable)]
        return _Layout(yielding, np.array(kept, dtype=int))


#: The layout of the default stack `DEFAULT_LIMITS`: position yields, acceleration relaxes.
_DEFAULT_LAYOUT = _Layout(1, np.array([1, 3]))


def _combine(
    lower: np.ndarray,
    upper: np.ndarray,
    relax_acceleration: bool,
    layout: _Layout = _DEFAULT_LAYOUT,
) -> Bounds:
    """Intersect the stacked limits (rows in `SafetyFilter.limit_names` order, see `_Layout`).

    Where position and motion bounds conflict (a joint outside its range, or braking that is
    numerically tight) take the step the motion bounds allow that is nearest the position range:
    motion limits are physical, and the position range is then restored over the next steps.
    With `relax_acceleration` the relaxable limits (acceleration) are left out.
    """
    soft = layout.yielding
    if relax_acceleration:
        hard_lower, hard_upper = lower[layout.kept], upper[layout.kept]
    else:
        hard_lower, hard_upper = lower[soft:], upper[soft:]
    kin_lower = hard_lower.max(axis=0, initial=-np.inf)
    kin_upper = hard_upper.min(axis=0, initial=np.inf)
    if soft == 0:
        return Bounds(kin_lower, kin_upper)
    if soft == 1:
        soft_lower, soft_upper = lower[0], upper[0]
    else:
        soft_lower, soft_upper = lower[:soft].max(axis=0), upper[:soft].min(axis=0)
    combined_lower = np.maximum(kin_lower, soft_lower)
    combined_upper = np.minimum(kin_upper, soft_upper)
    conflict = combined_lower > combined_upper
    if conflict.any():
        nearest = np.where(soft_upper < kin_lower, kin_lower, kin_upper)
        combined_lower[conflict] = combined_upper[conflict] = nearest[conflict]
    return Bounds(combined_lower, combined_upper)


def _shifted(rows: Constraint, offset: np.ndarray) -> Constraint:
    """Rows taken where the robot is (`actual`) written on the step dq from the last target
    (`base` = actual + offset), holding at both ends of the robot's next move (module
    docstring): G (dq + offset) <= h (it reaches the target) and G dq <= h (it keeps its lag),
    i.e. G dq <= h - max(G offset, 0).

    The lag is credited only where catching up brings a pair closer; a lag that would carry it
    apart (the robot deeper than its target, as when it trails a target sliding along a
    surface) leaves the row as if the robot stayed that far behind.
    """
    if rows.rows == 0 or not offset.any():
        return rows
    return Constraint(rows.G, rows.h - np.maximum(rows.G @ offset, 0.0), rows.names)


def _reachable_rows(rows: Constraint, bounds: Bounds) -> Constraint:
    """Drop rows that no step inside the bounds can violate (exact: the optimum is unchanged).

    max over the box of G_i dq is sum_j max(G_ij lower_j, G_ij upper_j).
    """
    lower, upper = np.maximum(bounds.lower, -1e9), np.minimum(bounds.upper, 1e9)  # 0 * inf
    reach = np.maximum(rows.G * lower, rows.G * upper).sum(axis=1)
    keep = reach > rows.h
    if keep.all():
        return rows
    return Constraint(rows.G[keep], rows.h[keep], tuple(np.array(rows.names, dtype=object)[keep]))


#: numpy dtype kinds of real numbers: bool, complex, object and strings are refused, not cast.
_REAL_KINDS = "iuf"


def _dtype_problem(value: object) -> str | None:
    """Why `value` is not an array of real numbers, or None if it is."""
    try:
        dtype = np.asarray(value).dtype
    except Exception:
        return "is not numeric"
    return None if dtype.kind in _REAL_KINDS else f"is not numeric (dtype {dtype})"


def _is_numeric(value: object) -> bool:
    return _dtype_problem(value) is None


def _vector_problem(value: object, n: int) -> str | None:
    """Why `value` is not a finite real vector of length n, or None if it is."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.shape == (n,)
        and np.isfinite(value).all()
    ):
        return None  # the usual case, decided in two cheap checks
    problem = _dtype_problem(value)
    if problem is not None:
        return problem
    array = np.asarray(value, dtype=float)
    if array.shape != (n,):
        return f"has shape {array.shape}, expected ({n},)"
    if not np.all(np.isfinite(array)):
        bad = np.flatnonzero(~np.isfinite(array)).tolist()
        return f"has non-finite values at {bad}"
    return None
