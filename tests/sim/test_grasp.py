"""Contact parameters let a parallel-jaw grasp lift and carry every graspable object.

The arm is driven by a plain damped-least-squares IK on the Pinocchio model (independent of the
controller package), so this tests the simulator's contact model on its own."""

import numpy as np
import pinocchio as pin
import pytest

from robots.transforms import rpy_matrix
from tests.conftest import make_env

GRASPS = [
    ("workstation1", "lemon", "right"),
    ("workstation1", "coke_bottle", "right"),
    ("workstation1", "cookie", "left"),
    ("workstation2", "red_gum", "right"),
    ("workstation2", "tissue", "right"),
    ("workstation2", "sandwich", "left"),
]


def reach(kinematics, command, arm, target, iterations=200):
    command = command.copy()
    joints, frame = kinematics.config.arm_slice(arm), kinematics.tcp_frames[arm]
    lower, upper = kinematics.config.command_lower[joints], kinematics.config.command_upper[joints]
    goal = pin.SE3(target[:3, :3], target[:3, 3])
    for _ in range(iterations):
        q = kinematics.q_from_command(command)
        pin.forwardKinematics(kinematics.model, kinematics.data, q)
        pin.updateFramePlacements(kinematics.model, kinematics.data)
        error = pin.log6(kinematics.data.oMf[frame].actInv(goal)).vector
        if np.linalg.norm(error) < 1e-6:
            break
        jacobian = pin.computeFrameJacobian(kinematics.model, kinematics.data, q, frame, pin.LOCAL)
        arm_jacobian = (jacobian @ kinematics.selection)[:, joints]
        step = arm_jacobian.T @ np.linalg.solve(
            arm_jacobian @ arm_jacobian.T + 1e-6 * np.eye(6), error
        )
        command[joints] = np.clip(command[joints] + step, lower, upper)
    return command


def move(env, start, goal, steps):
    obs = None
    for i in range(1, steps + 1):
        s = i / steps
        obs = env.step(start + (10 * s**3 - 15 * s**4 + 6 * s**5) * (goal - start))
    return obs


@pytest.mark.parametrize(("scene", "name", "arm_name"), GRASPS)
def test_pick_lift_and_carry(scene, name, arm_name):
    env = make_env(scene, "sim.render=false")
    obs = env.reset(1)
    arm = env.robot.arm_index(arm_name)
    grip = env.robot.gripper_index(arm)
    pose = obs.object_poses[name]
    w, x, y, z = pose[3:]
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    start_z = pose[2]

    def tcp_at(dx, dy, height):
        target = np.eye(4)
        target[:3, :3] = rpy_matrix([0, 0, yaw]) @ rpy_matrix([np.pi, 0, 0])  # pointing down
        target[:3, 3] = [pose[0] + dx, pose[1] + dy, start_z + height]
        return target

    home = env.robot.home_command
    above = reach(env.kinematics, home, arm, tcp_at(0, 0, 0.15))
    down = reach(env.kinematics, above, arm, tcp_at(0, 0, 0.0))
    closed = down.copy()
    closed[grip] = 0.0
    move(env, home, above, 30)
    move(env, above, down, 20)
    obs = move(env, down, closed, 15)
    assert name in obs.gripper_contacts[arm_name]
    lifted = reach(env.kinematics, closed, arm, tcp_at(0, 0, 0.20))
    lifted[grip] = 0.0
    obs = move(env, closed, lifted, 25)
    assert obs.object_poses[name][2] > start_z + 0.17
    sideways = 0.1 if arm_name == "left" else -0.1
    carried = reach(env.kinematics, lifted, arm, tcp_at(0, sideways, 0.20))
    carried[grip] = 0.0
    obs = move(env, lifted, carried, 20)
    for _ in range(15):
        obs = env.step(carried)
    final = obs.object_poses[name]
    assert final[2] > start_z + 0.17
    assert np.hypot(final[0] - pose[0], final[1] - pose[1] - sideways) < 0.02
    assert name in obs.gripper_contacts[arm_name]
    assert env.warnings() == {}
