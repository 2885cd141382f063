"""The safety filter: stays inside every limit for any proposal, holds on bad input, keeps
collision distances, and checks chunks ahead."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import control.safety_filter as safety_module
from control.qp import QPResult
from control.safety_filter import SafetyFilter
from control.safety_filter_config import SafetyFilterConfig
from tests.control.conftest import ROOT

TOL = 1e-6


@pytest.fixture()
def safety(kinematics, robot):
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    return filt


def assert_within_limits(
    filt: SafetyFilter,
    previous: np.ndarray,
    before: np.ndarray,
    target: np.ndarray,
    acceleration_relaxed: bool = False,
) -> None:
    """Position (with margin), velocity, acceleration and gripper range of one step."""
    arms = filt._arms
    step, last = target - before, before - previous
    assert np.all(np.isfinite(target))
    assert np.all(target >= filt.lower - TOL) and np.all(target <= filt.upper + TOL)
    cfg = filt.configuration_limit
    assert np.all(target[arms] >= cfg.lower[arms] - TOL)
    assert np.all(target[arms] <= cfg.upper[arms] + TOL)
    assert np.all(np.abs(step[arms]) <= filt.velocity_limit.max_step[arms] + TOL)
    change = np.abs(step[arms] - last[arms])
    if not acceleration_relaxed:  # collisions outrank smoothness, and the report says so
        assert np.all(change <= filt.acceleration_limit.max_change[arms] + TOL)


def min_distances_ok(filt: SafetyFilter, kinematics, command: np.ndarray, before=None) -> bool:
    distances = kinematics.distances(command)
    floor = filt.collision_limit.min_distance
    if before is not None:  # a pair already inside its minimum may not get closer
        floor = np.minimum(floor, kinematics.distances(before))
    return bool(np.all(distances >= floor - filt.config.distance_tolerance - 1e-6))


def test_random_and_hostile_proposals_never_leave_the_limits(safety, robot, kinematics):
    rng = np.random.default_rng(0)
    current, previous = robot.home_command.copy(), robot.home_command.copy()
    span = robot.command_upper - robot.command_lower
    for step in range(2500):
        kind = step % 5
        if kind == 0:  # anywhere, even outside the joint range
            proposal = rng.uniform(
                robot.command_lower - 0.5 * span, robot.command_upper + 0.5 * span
            )
        elif kind == 1:  # a big jump from here
            proposal = current + rng.normal(scale=1.0, size=16)
        elif kind == 2:  # drive the arms into each other
            proposal = current.copy()
            proposal[0] -= 0.5
            proposal[7] += 0.5
            proposal[1] += rng.uniform(-0.3, 0.5)
            proposal[8] += rng.uniform(-0.3, 0.5)
        elif kind == 3:  # into the table
            proposal = current.copy()
            proposal[1] += 0.6
            proposal[8] += 0.6
            proposal[3] += 0.4
        else:  # small noise
            proposal = current + rng.normal(scale=0.02, size=16)
        target, report = safety.filter(current, proposal)
        assert not report.relaxed or report.reason  # every relaxation is explained
        assert_within_limits(safety, previous, current, target, "acceleration" in report.relaxed)
        assert min_distances_ok(safety, kinematics, target, current), report
        previous, current = current, target


@pytest.mark.parametrize(
    "proposal",
    [np.full(16, np.nan), np.full(16, np.inf), np.zeros(15), np.zeros((2, 16)), "home", None],
    ids=["nan", "inf", "short", "matrix", "string", "none"],
)
def test_bad_proposals_hold_and_decelerate(safety, robot, proposal):
    current = robot.home_command.copy()
    moving = current.copy()
    for _ in range(4):  # build up speed on joint 1 and 2 of the left arm
        aim = moving.copy()
        aim[0] += 0.3
        aim[1] += 0.3
        moving, _ = safety.filter(moving, aim)
    speed = np.abs(moving - safety._last_base)[:2]
    assert np.all(speed > 0.05)
    target, report = safety.filter(moving, proposal)
    assert report.held and report.reason and "proposal" in report.reason
    assert np.all(np.isfinite(target))
    new_speed = np.abs(target - moving)[:2]
    assert np.all(new_speed < speed)  # slowing down ...
    assert np.all(speed - new_speed <= safety.acceleration_limit.max_change[:2] + TOL)  # ... gently
    for _ in range(10):
        target, report = safety.filter(target, proposal)
    assert np.all(np.abs(target - safety._last_base) < 1e-9)  # at rest, holding


def test_a_partly_nan_proposal_never_passes(safety, robot):
    proposal = robot.home_command.copy()
    proposal[3] = np.nan
    target, report = safety.filter(robot.home_command, proposal)
    assert report.held and "non-finite" in report.reason
    np.testing.assert_allclose(target, robot.home_command)


def test_failed_solves_hold_and_say_why(safety, robot, monkeypatch, near_command):
    safety.reset(near_command)
    monkeypatch.setattr(
        safety_module,
        "solve_closest",
        lambda *args, **kwargs: QPResult(None, "daqp", "no solution (infeasible or not converged)"),
    )
    proposal = near_command.copy()
    proposal[0] -= 0.3
    proposal[7] += 0.3
    target, report = safety.filter(near_command, proposal)
    assert report.held and "QP failed" in report.reason
    assert np.all(np.isfinite(target))


def test_arms_driven_into_each_other_stop_at_the_minimum_distance(safety, robot, kinematics):
    current = robot.home_command.copy()
    goal = current.copy()
    goal[0], goal[7] = -1.2, 1.2
    for _ in range(80):
        current, report = safety.filter(current, goal)
    cross = np.array([p.kind == "cross" for p in kinematics.pairs])
    closest = kinematics.distances(current)[cross].min()
    assert closest == pytest.approx(safety.config.min_distance["cross"], abs=2e-3)
    assert report.collision_rows > 0 and any(a.startswith("collision:") for a in report.active)


def test_far_from_every_limit_the_proposal_passes_unchanged(safety, robot):
    proposal = robot.home_command.copy()
    proposal[2] += 0.01
    target, report = safety.filter(robot.home_command, proposal)
    np.testing.assert_allclose(target, proposal)
    assert not report.modified and report.active == () and report.solver == "clip"
    assert report.moved == report.correction < 1e-12


def test_measured_joints_far_from_the_last_target_restart_the_filter(safety, robot):
    measured = robot.home_command.copy()
    measured[0] += 0.5
    target, report = safety.filter(measured, measured)
    assert "restarting" in report.reason
    np.testing.assert_allclose(target, measured)


@pytest.mark.parametrize("solver", ["daqp", "osqp", "proxqp"])
def test_every_solver_finds_the_same_target(kinematics, robot, near_command, solver):
    filt = SafetyFilter(kinematics, SafetyFilterConfig(solver=solver))
    filt.reset(near_command)
    proposal = near_command.copy()
    proposal[0] -= 0.1
    proposal[7] += 0.1
    target, report = filt.filter(near_command, proposal)
    reference = SafetyFilter(kinematics)
    reference.reset(near_command)
    expected, _ = reference.filter(near_command, proposal)
    assert report.solver == solver
    np.testing.assert_allclose(target, expected, atol=2e-5)


def test_check_chunk_reports_the_first_unsafe_step(safety, robot):
    home = robot.home_command
    path = home + np.outer(np.arange(1, 11) * 0.001, np.ones(16))
    path[:, 14:] = home[14:]
    assert safety.check_chunk(home, path).safe
    fast = path.copy()
    fast[6:, 2] += 0.5
    report = safety.check_chunk(home, fast)
    assert not report.safe and report.first_unsafe_step == 6 and "panda_joint3" in report.reason
    broken = path.copy()
    broken[4, 0] = np.nan
    assert safety.check_chunk(home, broken).first_unsafe_step == 4
    far = path.copy()
    far[3:, 1] = robot.command_upper[1]  # past the margin (and too fast)
    assert safety.check_chunk(home, far).first_unsafe_step == 3
    assert not safety.check_chunk(home, np.zeros((3, 5))).safe


def test_check_chunk_sees_collisions_ahead(safety, robot, near_command):
    safety.reset(near_command)
    steps = np.arange(1, 31)[:, None] * 0.004
    chunk = np.repeat(near_command[None], 30, axis=0)
    chunk[:, 0] -= steps[:, 0]
    chunk[:, 7] += steps[:, 0]
    report = safety.check_chunk(near_command, chunk)
    assert not report.safe and "~" in report.reason and report.first_unsafe_step > 0


def test_config_errors_name_the_field_and_the_choices():
    with pytest.raises(ValueError, match=r"solver 'gurobi' unavailable; valid: \[.*daqp.*\]"):
        SafetyFilterConfig(solver="gurobi")
    with pytest.raises(ValueError, match=r"unknown field.*'speed'.*valid"):
        SafetyFilterConfig.from_dict({"speed": 1})
    with pytest.raises(ValueError, match="velocity_factor"):
        SafetyFilterConfig(velocity_factor=1.5)
    with pytest.raises(ValueError, match="min_distance"):
        SafetyFilterConfig(min_distance={"self": 0.01})


def test_the_default_controller_yaml_is_the_default_config():
    raw = yaml.safe_load(Path(ROOT / "configs/controller/default.yaml").read_text())
    assert SafetyFilterConfig.from_dict(raw) == SafetyFilterConfig()


def test_a_lagging_robot_is_kept_clear_along_its_own_path(kinematics, robot):
    """Given measured joints that trail the target, the rows are taken where the robot is, so
    the robot's own straight path to each new target keeps the distance too."""
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    target = measured = robot.home_command.copy()
    goal = robot.home_command.copy()
    goal[0], goal[7] = -1.4, 1.4
    cross = np.array([p.kind == "cross" for p in kinematics.pairs])
    for _ in range(60):
        new_target, report = filt.filter(measured, goal)
        assert report.reason is None or "restarting" not in report.reason
        for s in np.linspace(0.0, 1.0, 5):  # the segment the robot travels this period
            point = measured + s * (new_target - measured)
            assert kinematics.distances(point)[cross].min() >= 0.03 - 2e-3
        measured = measured + 0.6 * (new_target - measured)  # a servo catching up 60%
        target = new_target
    assert kinematics.distances(target)[cross].min() < 0.04  # it did get close


def test_fast_approaches_get_rows_before_the_detection_distance(kinematics, robot):
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    current = robot.home_command.copy()
    goal = current.copy()
    goal[0], goal[7] = -1.4, 1.4
    cross = np.array([pair.kind == "cross" for pair in kinematics.pairs])
    early = []
    for _ in range(30):
        current, report = filt.filter(current, goal)
        arms_apart = kinematics.distances(current)[cross].min() > 0.1
        early.append(report.collision_rows > 0 and arms_apart)
    assert any(early)  # rows while the arms were still beyond the 0.10 m detection distance


def test_a_robot_trailing_its_target_along_the_table_stays_clear(kinematics, robot):
    """A servo lags each joint by a share of its step (the shoulder and elbow most, as heavy
    joints do), so a target sliding over the table leaves the robot off the segment from where
    it is to the target, deeper wherever a lagging joint is the one lifting the hand. The rows
    hold for the robot keeping its lag as well as for it catching up, so the robot itself stays
    at the table's minimum distance (crediting the lag with catching up, it came within 0.8 mm)."""
    lag = np.full(robot.command_dim, 0.1)
    lag[[1, 3]] = 0.4
    lag[list(robot.gripper_indices)] = 0.0
    start = robot.home_command.copy()
    start[1] = 0.55  # the left fingers 2 cm above the table
    goal = start.copy()
    goal[:7] = [0.79, -0.81, -2.66, -3.02, 1.82, 3.42, 0.62]
    filt = SafetyFilter(kinematics)
    filt.reset(start)
    environment = np.array([pair.kind == "environment" for pair in kinematics.pairs])
    d_min = filt.config.min_distance["environment"]
    target = measured = start.copy()
    closest = np.inf
    for _ in range(40):
        new_target, report = filt.filter(measured, goal)
        assert not report.fault
        measured = new_target - lag * (new_target - target)
        target = new_target
        closest = min(closest, kinematics.distances(measured)[environment].min())
    assert closest < d_min + 0.002  # it did slide along the table
    assert closest >= d_min - filt.config.distance_tolerance
