"""Every robot config in configs/robot/ loads and its two models agree: adding a robot adds
these tests. Each check stays at a few seconds per robot (one environment, no rendering)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.description import RobotConfig
from robots.pinocchio_model import RobotKinematics, home_overlaps
from robots.transforms import rotation_angle
from switchvla.config import compose_config, group_choices, load_config
from switchvla.errors import ConfigError

ROBOTS = group_choices("robot")


@pytest.fixture(scope="module", params=ROBOTS)
def robot_env(request):
    from switchvla.sim.env import WorkstationEnv

    env = WorkstationEnv.from_config(
        load_config([f"robot={request.param}", "sim.render=false", "sim.safety_filter=true"])
    )
    yield env
    env.close()


def test_every_robot_config_is_tested():
    assert "dual_panda" in ROBOTS and len(ROBOTS) >= 2


@pytest.mark.parametrize("name", ROBOTS)
def test_command_layout_is_arms_then_one_gripper_per_arm(name):
    robot = load_config([f"robot={name}"]).robot
    n = robot.arm_dof
    assert robot.command_dim == robot.n_arms * n + robot.n_arms == len(robot.command_names)
    for k, arm in enumerate(robot.arms):
        names = robot.command_names[robot.arm_slice(k)]
        assert names == tuple(arm.prefix + j for j in robot.arm_joints)
        assert robot.command_names[robot.gripper_index(k)] == arm.prefix + robot.gripper.joint
    assert np.all(robot.command_lower < robot.command_upper)
    assert np.all(
        (robot.home_command >= robot.command_lower) & (robot.home_command <= robot.command_upper)
    )
    closed, opened = robot.gripper_range
    limits = robot.joint_limits[robot.gripper.joint]
    assert robot.gripper.normalised(closed, limits) == 0.0
    assert robot.gripper.normalised(opened, limits) == 1.0
    assert robot.gripper.command(0.5, limits) == pytest.approx(0.5 * (closed + opened))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("scene", group_choices("scene"))
def test_home_is_collision_free_in_the_controllers_model(name, scene):
    config = load_config([f"robot={name}", f"scene={scene}"])
    kinematics = RobotKinematics(
        config.robot, config.scene.world_from_table, config.scene.obstacles()
    )
    assert home_overlaps(kinematics) == []


def test_fk_agrees_between_mujoco_and_pinocchio(robot_env):
    env = robot_env
    rng = np.random.default_rng(0)
    robot, kin = env.robot, env.kinematics
    for _ in range(20):
        command = rng.uniform(robot.command_lower, robot.command_upper)
        env._write_joints(command)
        mujoco.mj_kinematics(env.model, env.data)
        kin.forward(command)
        for arm, body in enumerate(env.index.hand_bodies):
            pose = kin.frame_pose(kin.hand_frames[arm])
            assert np.linalg.norm(pose[:3, 3] - env.data.xpos[body]) <= 1e-3
            relative = pose[:3, :3].T @ env.data.xmat[body].reshape(3, 3)
            assert rotation_angle(relative) <= 0.01


def test_the_safety_filter_steps_from_home_and_moves(robot_env):
    env = robot_env
    robot = env.robot
    safety = env.safety_filter  # the robot's own filter settings over configs/controller
    home = robot.home_command
    safety.reset(home)
    proposal = home.copy()
    proposal[robot.arm_slice(0)] += 0.02
    target, report = safety.filter(home, proposal)
    assert not report.held and not report.fault
    assert np.all(np.isfinite(target))
    assert np.linalg.norm(target - home) > 0.0
    obs = env.reset(0)
    for _ in range(5):
        obs = env.step(robot.home_command)
    assert not env.robot_contacts()
    assert np.max(np.abs(obs.joint_positions[: robot.arm_dof] - home[: robot.arm_dof])) < 0.05


def test_a_fixed_gripper_joint_is_refused_at_load():
    with pytest.raises(ConfigError, match=r"robot\.gripper\.joint.*fixed"):
        load_config(["robot.gripper.joint=panda_hand_joint"])


def test_a_mesh_format_neither_read_nor_converted_is_refused_naming_the_file():
    raw = compose_config()["robot"]
    substitutions = {**raw["mesh_substitutions"], "link0.stl": "link0.ply"}
    with pytest.raises(ConfigError, match=r"link0\.ply.*not supported"):
        RobotConfig.from_dict(dict(raw, mesh_substitutions=substitutions))


def test_dae_meshes_are_converted_to_obj_for_both_models():
    raw = compose_config()["robot"]
    robot = RobotConfig.from_dict(dict(raw, mesh_substitutions={}))  # the visual .dae meshes
    assert ".dae" not in robot.urdf_text and ".obj" in robot.urdf_text
    kinematics = RobotKinematics(robot)
    assert len(kinematics.capsules) == len(RobotKinematics(load_config().robot).capsules)
    mujoco.MjSpec.from_string(robot.urdf_text).compile()


def test_a_colliding_home_pose_is_refused_naming_the_pairs():
    with pytest.raises(ConfigError, match=r"not collision-free.*~"):
        load_config(
            ["robot.arms.left.base_xyz=[0.0,0.0,0.0]", "robot.arms.right.base_xyz=[0.0,0.0,0.0]"]
        )
