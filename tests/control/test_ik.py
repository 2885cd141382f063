"""IK with placo: reachable targets within 1 mm, unreachable ones the best in-limit answer."""

from __future__ import annotations

import numpy as np
import pytest

from control.ik import ArmIK
from robots.transforms import rotation_angle


@pytest.fixture(scope="module")
def ik(kinematics):
    return ArmIK(kinematics)


def _reachable_targets(robot, kinematics, arm_index, count, seed):
    """TCP poses of random clear configurations near home (so they are reachable)."""
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        command = robot.home_command.copy()
        arm = robot.arm_slice(arm_index)
        command[arm] += rng.normal(scale=0.35, size=7)
        command = np.clip(command, robot.command_lower + 0.05, robot.command_upper - 0.05)
        if kinematics.distances(command).min() < 0.05:
            continue
        kinematics.forward(command)
        found.append(kinematics.frame_pose(kinematics.tcp_frames[arm_index]))
    return found


@pytest.mark.parametrize("arm", ["left", "right"])
def test_reachable_targets_are_reached_within_a_millimetre(ik, robot, kinematics, arm):
    index = robot.arm_index(arm)
    for target in _reachable_targets(robot, kinematics, index, 6, seed=index):
        result = ik.solve(arm, target, robot.home_command)
        assert result.success, result.reason
        kinematics.forward(result.command)
        pose = kinematics.frame_pose(kinematics.tcp_frames[index])
        assert np.linalg.norm(pose[:3, 3] - target[:3, 3]) < 1e-3
        assert rotation_angle(pose[:3, :3].T @ target[:3, :3]) < 1e-2
        other = robot.arm_slice(1 - index)
        np.testing.assert_array_equal(result.command[other], robot.home_command[other])
        assert np.all(result.arm_command >= robot.command_lower[robot.arm_slice(index)])
        assert np.all(result.arm_command <= robot.command_upper[robot.arm_slice(index)])


def test_hand_frame_targets_work_too(ik, robot, kinematics):
    command = robot.home_command.copy()
    command[:7] += [0.3, 0.2, -0.1, 0.3, 0.1, -0.2, 0.3]
    kinematics.forward(command)
    target = kinematics.frame_pose(kinematics.hand_frames[0])
    result = ik.solve(0, target, robot.home_command, frame="hand")
    assert result.success and result.position_error < 1e-3


def test_unreachable_targets_return_the_best_in_limit_answer(ik, robot):
    target = np.eye(4)
    target[:3, 3] = [1.6, 0.3, 0.4]  # 1.6 m away: beyond the reach of the arm
    result = ik.solve("left", target, robot.home_command)
    assert not result.success and "not reached" in result.reason
    lower = robot.command_lower[:7] + ik.config.position_margin
    upper = robot.command_upper[:7] - ik.config.position_margin
    assert np.all(result.arm_command >= lower - 1e-9)
    assert np.all(result.arm_command <= upper + 1e-9)
    assert result.position_error > 0.5  # stretched towards it as far as it goes


def test_the_other_arm_is_avoided(ik, robot, kinematics):
    """A target inside the right arm's hand: IK stops short and keeps the distance."""
    command = robot.home_command.copy()
    command[7] = 0.45  # right arm turned towards the middle
    kinematics.forward(command)
    right_hand = kinematics.frame_pose(kinematics.hand_frames[1])
    target = right_hand.copy()
    result = ik.solve("left", target, command, frame="hand")
    assert not result.success
    cross = np.array([p.kind == "cross" for p in kinematics.pairs])
    assert kinematics.distances(result.command)[cross].min() >= 0.03 - 1e-3


def test_bad_arguments_fail_early(ik, robot):
    with pytest.raises(ValueError, match="unknown arm"):
        ik.solve("middle", np.eye(4))
    with pytest.raises(ValueError, match="frame"):
        ik.solve("left", np.eye(4), frame="elbow")
    with pytest.raises(ValueError, match="4x4"):
        ik.solve("left", np.eye(3))
