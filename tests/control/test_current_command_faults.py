"""The filter trusts `current_command` only when the robot can be in that state: outside the
joint range, beyond reach of the last safe target or not real numbers, it is a fault and the
filter holds; a possible state still re-anchors it."""

from __future__ import annotations

import numpy as np
import pytest

from control.safety_filter import SafetyFilter

TOL = 1e-9


@pytest.fixture()
def moving(kinematics, robot) -> tuple[SafetyFilter, np.ndarray, np.ndarray]:
    """A filter whose last steps moved the first two left-arm joints at speed, with its last
    two targets."""
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    before = target = robot.home_command.copy()
    for _ in range(4):
        aim = target.copy()
        aim[:2] += 0.3
        before, (target, _) = target, filt.filter(target, aim)
    return filt, before, target


def assert_held_within_one_step(
    filt: SafetyFilter, before: np.ndarray, last: np.ndarray, target: np.ndarray
) -> None:
    """The target moved from the last safe target by at most one step's velocity limit, and
    more slowly than the step before (braking within the acceleration limit)."""
    step, previous = target - last, last - before
    arms = filt._arms
    assert np.all(np.abs(step[arms]) <= filt.velocity_limit.max_step[arms] + TOL)
    assert np.all(np.abs(step[arms]) <= np.abs(previous[arms]) + TOL)
    assert np.all(np.abs(step - previous)[arms] <= filt.acceleration_limit.max_change[arms] + TOL)


def test_a_current_command_outside_the_joint_range_is_a_fault_and_holds(moving, robot):
    filt, before, last = moving
    told = last.copy()
    told[0] = 10.0  # the robot "is" at +10 rad: outside every joint's range
    target, report = filt.filter(told, told)
    assert report.fault and report.held
    assert "fault: current_command puts left/panda_joint1 at 10" in report.reason
    assert "outside its range" in report.reason
    assert_held_within_one_step(filt, before, last, target)


def test_a_current_command_farther_than_the_robot_could_lag_is_a_fault(moving, robot):
    filt, before, last = moving
    told = last.copy()
    told[2] += 1.0  # in range, but 1 rad from the last target: more than lag plus two steps
    target, report = filt.filter(told, told)
    assert report.fault and report.held
    assert "puts left/panda_joint3 1.000 rad from the last safe target" in report.reason
    assert_held_within_one_step(filt, before, last, target)


def test_a_fault_clears_once_the_robot_reports_a_possible_state(safety_at_home, robot):
    home = robot.home_command
    told = home.copy()
    told[0] = 10.0
    proposal = home.copy()
    proposal[2] += 0.01
    held, report = safety_at_home.filter(told, proposal)
    assert report.fault
    np.testing.assert_array_equal(held, home)  # at rest, holding
    target, report = safety_at_home.filter(home, proposal)
    assert not report.fault and not report.held and report.reason is None
    np.testing.assert_allclose(target, proposal)


@pytest.mark.parametrize(
    "dtype", [bool, complex, object, str], ids=["bool", "complex", "object", "str"]
)
def test_a_proposal_of_non_real_numbers_holds_instead_of_being_cast(safety_at_home, robot, dtype):
    ones = np.ones(16, dtype=dtype)
    target, report = safety_at_home.filter(robot.home_command, ones)
    assert report.held and not report.fault
    assert "proposal is not numeric (dtype" in report.reason
    np.testing.assert_array_equal(target, robot.home_command)  # at rest: stays home


def test_a_boolean_current_command_is_a_fault_not_one_radian(safety_at_home, robot):
    proposal = robot.home_command.copy()
    proposal[2] += 0.01
    target, report = safety_at_home.filter(np.ones(16, dtype=bool), proposal)
    assert report.fault and report.held
    assert "current_command is not numeric (dtype bool)" in report.reason
    np.testing.assert_array_equal(target, robot.home_command)


def test_a_non_finite_current_command_is_a_fault_that_holds(safety_at_home, robot):
    """Before, the filter followed the proposal from its last target; a sensor gone NaN is no
    reason to keep moving."""
    told = robot.home_command.copy()
    told[4] = np.nan
    proposal = robot.home_command.copy()
    proposal[2] += 0.01
    target, report = safety_at_home.filter(told, proposal)
    assert report.fault and report.held
    assert "fault: current_command has non-finite values at [4]" in report.reason
    np.testing.assert_array_equal(target, robot.home_command)


def test_a_boolean_reset_command_is_refused(kinematics):
    with pytest.raises(ValueError, match=r"reset: command is not numeric \(dtype bool\)"):
        SafetyFilter(kinematics).reset(np.ones(16, dtype=bool))


def test_a_first_call_without_reset_refuses_a_state_outside_the_range(kinematics, robot):
    told = robot.home_command.copy()
    told[0] = 10.0
    with pytest.raises(ValueError, match=r"outside its range .* no safe target yet: call reset"):
        SafetyFilter(kinematics).filter(told, told)


def test_a_possible_lag_beyond_the_resync_tolerance_still_restarts(safety_at_home, robot):
    """0.3 rad behind (over the 0.25 rad resync tolerance, within 0.25 + 2 x 0.145 rad of
    reach): the robot can be there, so the filter restarts from it at rest, as before."""
    measured = robot.home_command.copy()
    measured[1] -= 0.3
    target, report = safety_at_home.filter(measured, measured)
    assert not report.fault and "restarting" in report.reason
    np.testing.assert_array_equal(target, measured)


@pytest.fixture()
def safety_at_home(kinematics, robot) -> SafetyFilter:
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    return filt
