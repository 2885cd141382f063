"""Minimum-jerk paths: at rest at both ends, inside the limits, as short as they allow."""

from __future__ import annotations

import numpy as np
import pytest

from control.safety_filter import SafetyFilter
from control.safety_filter_config import SafetyFilterConfig
from control.trajectory import (
    PEAK_ACCELERATION,
    PEAK_VELOCITY,
    PathLimits,
    minimum_jerk,
    minimum_jerk_path,
)


@pytest.fixture(scope="module")
def limits(robot):
    return PathLimits.from_configs(robot, SafetyFilterConfig())


def test_peak_constants_are_the_profile_maxima():
    tau = np.linspace(0.0, 1.0, 200001)
    _, velocity, acceleration = minimum_jerk(np.zeros(1), np.ones(1), 1.0, tau)
    assert velocity.max() == pytest.approx(PEAK_VELOCITY, rel=1e-6)
    assert np.abs(acceleration).max() == pytest.approx(PEAK_ACCELERATION, rel=1e-6)
    assert abs(PEAK_ACCELERATION - 5.7735) < 1e-4


def test_paths_start_and_end_at_rest_and_respect_the_limits(robot, limits):
    rng = np.random.default_rng(0)
    for _ in range(50):
        start, goal = rng.uniform(robot.command_lower, robot.command_upper, size=(2, 16))
        path = minimum_jerk_path(start, goal, limits)
        np.testing.assert_allclose(path.positions[0], start)
        np.testing.assert_array_equal(path.positions[-1], goal)
        np.testing.assert_allclose(path.velocities[[0, -1]], 0.0, atol=1e-12)
        np.testing.assert_allclose(path.accelerations[[0, -1]], 0.0, atol=1e-12)
        assert np.all(np.abs(path.velocities) <= limits.velocity + 1e-9)
        assert np.all(np.abs(path.accelerations) <= limits.acceleration + 1e-9)
        steps = np.diff(path.positions, axis=0)
        assert np.all(np.abs(steps) <= limits.velocity * limits.dt + 1e-9)
        changes = np.diff(np.vstack([np.zeros(16), steps, np.zeros(16)]), axis=0)
        assert np.all(np.abs(changes) <= limits.acceleration * limits.dt**2 + 1e-9)
        # As short as allowed: one step less would break a limit of some joint.
        shorter = path.duration_s - limits.dt
        delta = np.abs(goal - start)
        assert np.any(PEAK_VELOCITY * delta / limits.velocity > shorter) or np.any(
            PEAK_ACCELERATION * delta / limits.acceleration > shorter**2
        )


def test_the_safety_filter_passes_a_path_unchanged(kinematics, robot, limits):
    goal = robot.home_command.copy()
    goal[:7] += [0.6, 0.3, -0.4, 0.5, 0.3, -0.3, 0.8]
    path = minimum_jerk_path(robot.home_command, goal, limits)
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    current = robot.home_command
    for target in path.targets:
        current, report = filt.filter(current, target)
        np.testing.assert_allclose(current, target, atol=1e-9)
        assert not report.modified


def test_no_motion_is_a_single_sample(robot, limits):
    path = minimum_jerk_path(robot.home_command, robot.home_command, limits)
    assert len(path) == 1 and path.targets.shape == (0, 16) and path.duration_s == 0.0


def test_bad_input_fails_early(robot, limits):
    with pytest.raises(ValueError, match="same shape"):
        minimum_jerk_path(np.zeros(3), np.zeros(16), limits)
    with pytest.raises(ValueError, match="finite"):
        minimum_jerk_path(np.full(16, np.nan), robot.home_command, limits)
