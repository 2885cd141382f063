"""Each limit on its own: no effect far from its bound, binding at it, derivations hold."""

from __future__ import annotations

import numpy as np
import pytest

from control.limits.acceleration_limit import AccelerationLimit
from control.limits.configuration_limit import ConfigurationLimit, braking_step
from control.limits.constraint import Bounds, Constraint
from control.limits.gripper_limit import GripperLimit
from control.limits.velocity_limit import VelocityLimit

LOWER = np.array([-1.0, -2.0, 0.0])
UPPER = np.array([1.0, 2.0, 0.04])
ARMS = np.array([0, 1])
DECEL = np.array([0.05, 0.05, np.inf])


def test_configuration_limit_is_loose_far_from_the_bound_and_binds_at_it():
    limit = ConfigurationLimit(LOWER, UPPER, ARMS, margin=0.1, deceleration=DECEL)
    middle = limit.bounds(np.array([0.0, 0.0, 0.02]))
    assert np.all(middle.upper[:2] > 0.25) and np.all(middle.lower[:2] < -0.25)
    assert middle.upper[2] == np.inf and middle.lower[2] == -np.inf  # not its variable
    at_limit = limit.bounds(np.array([0.9, -1.9, 0.02]))
    assert at_limit.upper[0] == pytest.approx(0.0) and at_limit.lower[1] == pytest.approx(0.0)


def test_configuration_limit_points_back_inside_from_outside():
    limit = ConfigurationLimit(LOWER, UPPER, ARMS, margin=0.1, deceleration=DECEL)
    outside = limit.bounds(np.array([0.95, 0.0, 0.0]))
    assert outside.upper[0] == pytest.approx(-0.05)  # must move back by 0.05
    assert outside.lower[0] < -0.05


@pytest.mark.parametrize("room", [0.0, 0.01, 0.05, 0.07, 0.084, 0.3, 2.0, 7.777])
def test_braking_step_can_always_stop_in_time(room):
    """From the largest allowed step, braking by `a` per step never passes the limit, and each
    decelerated step is again allowed (the bound is self-consistent)."""
    a = 0.05

    def allowed(r: float) -> float:
        return float(braking_step(np.array([max(r, 0.0)]), np.array([a]))[0])

    step, left = allowed(room), room
    assert step <= room + 1e-12
    while step > 1e-12:
        assert step <= allowed(left) + 1e-12
        left -= step
        assert left >= -1e-12
        step = max(step - a, 0.0)
    assert left == pytest.approx(0.0, abs=1e-9)  # the largest step uses all the room


def test_braking_step_is_the_largest_that_stops_in_time():
    a, rooms = 0.05, np.linspace(0.0, 1.0, 101)
    bigger = braking_step(rooms, np.full(rooms.size, a)) + 1e-6
    for room, step in zip(rooms, bigger, strict=True):
        covered = sum(max(step - i * a, 0.0) for i in range(int(step / a) + 2))
        assert covered > room


def test_velocity_limit_is_the_urdf_rate_times_factor_over_one_step():
    limit = VelocityLimit(np.array([2.0, 3.0, 0.2]), dt=0.1, indices=ARMS, factor=0.5)
    bounds = limit.bounds()
    np.testing.assert_allclose(bounds.upper, [0.1, 0.15, np.inf])
    np.testing.assert_allclose(bounds.lower, [-0.1, -0.15, -np.inf])


def test_acceleration_limit_centres_on_the_previous_step_and_brakes():
    limit = AccelerationLimit(np.array([10.0, 10.0, 1.0]), dt=0.1, indices=ARMS)
    previous = np.array([0.3, -0.05, 0.0])
    bounds = limit.bounds(previous)
    np.testing.assert_allclose(bounds.lower[:2], previous[:2] - 0.1)
    np.testing.assert_allclose(bounds.upper[:2], previous[:2] + 0.1)
    np.testing.assert_allclose(limit.braking_step(previous), [0.2, 0.0, 0.0])
    assert np.all(Bounds(bounds.lower, bounds.upper).contains(limit.braking_step(previous)))


def test_gripper_limit_clips_to_the_range_only():
    limit = GripperLimit(LOWER, UPPER, np.array([2]))
    bounds = limit.bounds(np.array([0.5, 0.5, 0.03]))
    assert bounds.lower[2] == pytest.approx(-0.03) and bounds.upper[2] == pytest.approx(0.01)
    assert np.all(np.isinf(bounds.lower[:2])) and np.all(np.isinf(bounds.upper[:2]))


def test_out_buffers_give_the_same_bounds():
    limits = [
        (ConfigurationLimit(LOWER, UPPER, ARMS, 0.1, DECEL).bounds, np.array([0.5, -1.0, 0.01])),
        (AccelerationLimit(np.array([10.0, 10.0, 1.0]), 0.1, ARMS).bounds, np.array([0.1, 0, 0])),
        (GripperLimit(LOWER, UPPER, np.array([2])).bounds, np.array([0.5, -1.0, 0.01])),
    ]
    for bounds_of, argument in limits:
        plain = bounds_of(argument)
        out = (np.empty(3), np.empty(3))
        written = bounds_of(argument, out=out)
        np.testing.assert_array_equal(plain.lower, out[0])
        np.testing.assert_array_equal(plain.upper, written.upper)


def test_constraint_rows_from_bounds_match_the_bounds():
    bounds = Bounds(np.array([-1.0, -np.inf]), np.array([2.0, 3.0]))
    rows = Constraint.from_bounds(bounds, ("a", "b"))
    assert rows.rows == 3
    for x in ([0.0, 0.0], [2.5, 0.0], [-1.5, 3.5]):
        x = np.array(x)
        assert (rows.violation(x).max() <= 0) == bool(bounds.contains(x).all())


def test_far_from_the_limits_the_fast_path_changes_nothing_that_binds():
    """With max_step, far joints skip the braking formula; min(bound, max_step) is the same."""
    max_step = np.array([0.15, 0.15])
    fast = ConfigurationLimit(LOWER, UPPER, ARMS, 0.1, DECEL, max_step=max_step)
    plain = ConfigurationLimit(LOWER, UPPER, ARMS, 0.1, DECEL)
    for q in np.linspace(-1.2, 1.2, 49):
        command = np.array([q, 0.7 * q, 0.02])
        a, b = fast.bounds(command), plain.bounds(command)
        np.testing.assert_allclose(
            np.minimum(a.upper[:2], max_step), np.minimum(b.upper[:2], max_step)
        )
        np.testing.assert_allclose(
            np.maximum(a.lower[:2], -max_step), np.maximum(b.lower[:2], -max_step)
        )
