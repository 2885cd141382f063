"""The limit interface: the filter stacks the limits its config lists, a new limit is one class
plus one registry entry, unknown names fail at config load, and the default list is the
filter's behaviour as before (every limit held, the same targets whatever the list's order)."""

from __future__ import annotations

import numpy as np
import pytest

from control.limits import (
    DEFAULT_LIMITS,
    LIMIT_FACTORIES,
    Bounds,
    BoundsLimit,
    Constraint,
    LimitContext,
    RowsLimit,
    build_limits,
    register_limit,
)
from control.safety_filter import SafetyFilter
from control.safety_filter_config import SafetyFilterConfig
from tests.control.test_safety_filter import assert_within_limits

#: The custom limit's bound on joint 0's step.
CAP = 1e-3


class Joint0Cap(BoundsLimit):
    """|dq_0| <= CAP: the smallest bounds limit there is."""

    name = "joint0_cap"

    def __init__(self, n: int) -> None:
        self.lower, self.upper = np.full(n, -np.inf), np.full(n, np.inf)
        self.lower[0], self.upper[0] = -CAP, CAP

    def step_bounds(self, base, previous, out=None) -> Bounds:
        if out is None:
            return Bounds(self.lower, self.upper)
        out[0][:], out[1][:] = self.lower, self.upper
        return Bounds(out[0], out[1])


class PairSum(RowsLimit):
    """One row: the steps of both arms' first joints add up to at most CAP."""

    name = "pair_sum"

    def __init__(self, n: int) -> None:
        self.G = np.zeros((1, n))
        self.G[0, [0, 7]] = 1.0

    def step_rows(self, base, previous) -> Constraint:
        return Constraint(self.G, np.array([CAP]), ("pair_sum:joint1+joint1",))


@pytest.fixture()
def custom_limits(monkeypatch):
    """Registers `joint0_cap` and `pair_sum` for one test (the registry is restored after)."""
    monkeypatch.setitem(LIMIT_FACTORIES, "joint0_cap", lambda c: Joint0Cap(c.robot.command_dim))
    monkeypatch.setitem(LIMIT_FACTORIES, "pair_sum", lambda c: PairSum(c.robot.command_dim))


def moving(report) -> list[str]:
    """The binding limits but the gripper range (the grippers rest at their open end)."""
    return [name for name in report.active if not name.startswith("gripper:")]


def started(kinematics, robot, **config) -> SafetyFilter:
    filt = SafetyFilter(kinematics, SafetyFilterConfig(**config))
    filt.reset(robot.home_command)
    return filt


def test_a_registered_limit_binds_exactly_when_listed(custom_limits, kinematics, robot):
    home = robot.home_command
    proposal = home.copy()
    proposal[0] += 0.01  # far from every built-in limit: passes unchanged without the cap
    proposal[2] -= 0.005
    capped = started(kinematics, robot, limits=(*DEFAULT_LIMITS, "joint0_cap"))
    assert capped.limit_names == (*DEFAULT_LIMITS, "joint0_cap")
    target, report = capped.filter(home, proposal)
    expected = proposal.copy()
    expected[0] = home[0] + CAP
    np.testing.assert_allclose(target, expected, rtol=0, atol=1e-15)
    assert report.solver == "clip" and moving(report) == ["joint0_cap:left/panda_joint1"]
    target, report = capped.filter(target, 2 * target - proposal)  # the other way: -CAP
    assert target[0] == pytest.approx(home[0], abs=1e-15)

    plain = started(kinematics, robot)
    assert "joint0_cap" not in plain.limit_names
    target, report = plain.filter(home, proposal)
    np.testing.assert_allclose(target, proposal, rtol=0, atol=1e-15)
    assert report.active == () and not report.modified


def test_a_listed_bounds_limit_is_checked_in_chunks(custom_limits, kinematics, robot):
    capped = started(kinematics, robot, limits=(*DEFAULT_LIMITS, "joint0_cap"))
    home = robot.home_command
    chunk = np.repeat(home[None], 6, axis=0)
    chunk[:, 0] += np.arange(1, 7) * 0.5 * CAP
    assert capped.check_chunk(home, chunk).safe
    chunk[3:, 0] += CAP  # step 3 moves joint 0 by 1.5 CAP
    report = capped.check_chunk(home, chunk)
    assert not report.safe and report.first_unsafe_step == 3
    assert report.reason == "step 3: joint0_cap of left/panda_joint1 (0.0015)"
    assert started(kinematics, robot).check_chunk(home, chunk).safe


def test_a_registered_row_limit_goes_to_the_qp(custom_limits, kinematics, robot):
    home = robot.home_command
    proposal = home.copy()
    proposal[0] += 0.01
    proposal[7] += 0.01  # the row allows CAP together: the closest point splits it evenly
    filt = started(kinematics, robot, limits=(*DEFAULT_LIMITS, "pair_sum"))
    target, report = filt.filter(home, proposal)
    np.testing.assert_allclose(target[[0, 7]] - home[[0, 7]], [CAP / 2, CAP / 2], atol=1e-9)
    np.testing.assert_allclose(np.delete(target, [0, 7]), np.delete(proposal, [0, 7]))
    assert report.solver == filt.config.solver and report.collision_rows == 0
    assert moving(report) == ["pair_sum:joint1+joint1"]
    chunk = np.repeat(home[None], 2, axis=0)
    chunk[1, [0, 7]] += CAP
    report = filt.check_chunk(home, chunk)
    assert report.first_unsafe_step == 1 and "pair_sum:joint1+joint1" in report.reason


@pytest.mark.parametrize(
    ("limits", "unknown"),
    [(["position", "torque"], r"\['torque'\]"), (["collision"], r"\['collision'\].*collision")],
)
def test_unknown_limit_names_fail_at_load_naming_the_field_and_the_choices(limits, unknown):
    valid = r"valid: \['acceleration', 'gripper', 'position', 'velocity'\]"
    with pytest.raises(ValueError, match=rf"^controller\.limits .*{unknown}.*; {valid}$"):
        SafetyFilterConfig.from_dict({"limits": limits})
    with pytest.raises(ValueError, match=r"controller\.limits lists \['velocity'\] more than"):
        SafetyFilterConfig(limits=("velocity", "velocity"))
    with pytest.raises(ValueError, match=rf"controller\.limits must be a list.*{valid}"):
        SafetyFilterConfig(limits="position")


def test_registering_checks_names_and_what_the_factory_builds(monkeypatch, robot):
    with pytest.raises(ValueError, match="already registered as 'velocity'"):
        register_limit("velocity", lambda context: None)
    with pytest.raises(ValueError, match=r"controller\.collision"):
        register_limit("collision", lambda context: None)
    context = LimitContext(robot, SafetyFilterConfig(), DEFAULT_LIMITS)
    assert context.limit("acceleration") is context.limit("acceleration")  # built once
    monkeypatch.setitem(LIMIT_FACTORIES, "joint0_cap", lambda context: PairSum(16))
    with pytest.raises(TypeError, match="not a Limit named 'joint0_cap'"):
        context.limit("joint0_cap")


def hostile(robot, rng: np.random.Generator, step: int, current: np.ndarray) -> np.ndarray:
    """Anywhere, big jumps, arms into each other, into the table, small noise, now and then NaN."""
    span = robot.command_upper - robot.command_lower
    proposal = current.copy()
    kind = step % 6
    if kind == 0:
        return rng.uniform(robot.command_lower - 0.5 * span, robot.command_upper + 0.5 * span)
    if kind == 1:
        return current + rng.normal(scale=1.0, size=16)
    if kind == 2:
        proposal[0] -= 0.5
        proposal[7] += 0.5
    elif kind == 3:
        proposal[[1, 3, 8]] += 0.5
    elif step % 30 == 4:
        proposal[:] = np.nan
    else:
        proposal += rng.normal(scale=0.02, size=16)
    return proposal


@pytest.mark.parametrize("collision", [True, False])
def test_the_default_list_is_the_filter_as_before(kinematics, robot, collision):
    """Default config, the explicit default list and the list in another order: the same
    targets and reports, every step within the position, velocity and acceleration limits."""
    shuffled = ("gripper", "acceleration", "velocity", "position")  # position is stacked first
    filters = [
        started(kinematics, robot, collision=collision),
        started(kinematics, robot, collision=collision, limits=list(DEFAULT_LIMITS)),
        started(kinematics, robot, collision=collision, limits=shuffled),
    ]
    assert filters[0].limit_names == filters[1].limit_names == DEFAULT_LIMITS
    assert filters[2].limit_names == ("position", "gripper", "acceleration", "velocity")
    assert SafetyFilterConfig(limits=list(DEFAULT_LIMITS)) == SafetyFilterConfig()
    rng = np.random.default_rng(0)
    current = previous = robot.home_command.copy()
    for step in range(300):
        proposal = hostile(robot, rng, step, current)
        results = [filt.filter(current, proposal) for filt in filters]
        target, report = results[0]
        for other, other_report in results[1:]:
            np.testing.assert_array_equal(other, target)
            assert sorted(other_report.active) == sorted(report.active)
            assert other_report.relaxed == report.relaxed and other_report.reason == report.reason
        assert_within_limits(filters[0], previous, current, target, bool(report.relaxed))
        previous, current = current, target


def test_an_unlisted_limit_is_not_enforced(kinematics, robot):
    """Without `acceleration` the first step from rest goes at full speed, and a bad proposal
    stops at once (nothing to brake within); with it the step is one acceleration step."""
    home = robot.home_command
    proposal = home.copy()
    proposal[2] += 0.5
    free = started(kinematics, robot, limits=["position", "velocity", "gripper"])
    assert free.acceleration_limit is None and free.limit_names == (
        "position",
        "velocity",
        "gripper",
    )
    target, _ = free.filter(home, proposal)
    assert target[2] - home[2] == pytest.approx(free.velocity_limit.max_step[2])
    held, report = free.filter(target, np.full(16, np.nan))
    assert report.held and np.array_equal(held, target)
    smooth = started(kinematics, robot)
    target, _ = smooth.filter(home, proposal)
    assert target[2] - home[2] == pytest.approx(smooth.acceleration_limit.max_change[2])


def test_build_limits_follows_the_config(robot):
    """The listed limits in list order; the position limit brakes within the acceleration limit
    only where that is stacked (without it the plain room to the limit serves)."""
    limits = build_limits(robot, SafetyFilterConfig(limits=("velocity", "position")))
    assert list(limits) == ["velocity", "position"]
    near = robot.home_command.copy()
    near[2] = robot.command_upper[2] - 0.1  # 0.08 rad from the margin
    room = robot.command_upper[2] - SafetyFilterConfig().position_margin - near[2]
    plain = limits["position"].bounds(near).upper[2]
    braking = build_limits(robot, SafetyFilterConfig())["position"].bounds(near).upper[2]
    assert plain == pytest.approx(room) and braking < room - 1e-3
