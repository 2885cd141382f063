"""The robot config and the two models built from it agree with each other."""

import mujoco
import numpy as np
import pytest

from robots.description import RobotConfig
from robots.pinocchio_model import RobotKinematics
from robots.urdf import collision_points
from switchvla.config import compose_config, load_config


def test_command_layout_is_left_arm_right_arm_then_grippers(robot_config):
    names = robot_config.command_names
    assert len(names) == robot_config.command_dim == 16
    assert names[:7] == tuple(f"left/panda_joint{i}" for i in range(1, 8))
    assert names[7:14] == tuple(f"right/panda_joint{i}" for i in range(1, 8))
    assert names[14:] == ("left/panda_finger_joint1", "right/panda_finger_joint1")
    assert np.all(robot_config.command_lower < robot_config.command_upper)


def test_missing_or_wrong_fields_are_named():
    raw = compose_config()["robot"]
    broken = dict(raw, gripper=dict(raw["gripper"]))
    del broken["gripper"]["hand_frame"]
    with pytest.raises(ValueError, match="hand_frame"):
        RobotConfig.from_dict(broken)
    wrong = dict(raw, arm_joints=[*raw["arm_joints"][:-1], "no_such_joint"])
    with pytest.raises(ValueError, match="no_such_joint"):
        RobotConfig.from_dict(wrong)


def test_capsules_cover_the_collision_geometry(robot_config):
    kinematics = RobotKinematics(robot_config)
    from robots.capsule_fit import point_segment_distance

    arm = robot_config.arms[0]
    for link, points in collision_points(robot_config.arm_urdf_text(arm)).items():
        capsule = kinematics.capsules[link]
        assert np.all(point_segment_distance(points, capsule) <= capsule.radius + 1e-9), link


def test_collision_pairs_follow_srdf_and_cover_both_arms_and_the_table():
    config = load_config()
    kinematics = RobotKinematics(
        config.robot, config.scene.world_from_table, config.scene.obstacles()
    )
    pairs = {(p.first, p.second): p.kind for p in kinematics.pairs}
    disabled = {frozenset(p) for p in config.robot.srdf_disabled_pairs}
    for (first, second), kind in pairs.items():
        if kind == "self":
            local = frozenset((first.split("/", 1)[1], second.split("/", 1)[1]))
            assert local not in disabled
    assert pairs[("left/panda_hand", "right/panda_hand")] == "cross"
    assert pairs[("left/panda_hand", "table")] == "environment"
    assert ("left/panda_link0", "table") not in pairs  # mounted on it
    n_links = len(kinematics.capsules) // 2
    cross = [k for k in pairs.values() if k == "cross"]
    assert len(cross) == n_links * n_links - 1  # all but the two fixed bases


def test_home_pose_is_collision_free(robot_config):
    config = load_config()
    kinematics = RobotKinematics(
        robot_config, config.scene.world_from_table, config.scene.obstacles()
    )
    assert kinematics.distances(robot_config.home_command).min() > 0.02


def test_mujoco_and_pinocchio_hand_frames_agree():
    from switchvla.doctor import fk_agreement
    from switchvla.sim.env import WorkstationEnv

    env = WorkstationEnv.from_config(load_config(["sim.render=false"]))
    error_m, error_rad = fk_agreement(env, samples=200, seed=3)
    assert error_m <= 1e-3 and error_rad <= 1e-2
    # and the gripper mimic finger follows the driven one in MuJoCo
    env.reset(0)
    for _ in range(10):
        command = env.robot.home_command.copy()
        command[env.robot.gripper_index(0)] = 0.01
        env.step(command)
    finger2 = env.model.joint("left/panda_finger_joint2").id
    assert abs(env.data.qpos[env.model.jnt_qposadr[finger2]] - 0.01) < 2e-3
    assert env.model.opt.timestep == pytest.approx(0.002)
    assert env.model.nu == env.robot.command_dim
    assert all(
        env.model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT for i in range(env.model.nu)
    )


def test_a_link_may_get_several_capsules():
    """`collision.capsules_per_link`: the link's capsules are `<link>#k`, they cover its
    geometry together, pairs among them are skipped (one rigid body) and pairs with other
    links keep the link's SRDF and adjacency rules; a link without collision geometry is named."""
    import pytest

    from robots.capsule_fit import point_segment_distance
    from robots.pinocchio_model import link_of
    from switchvla.errors import ConfigError

    base = load_config()
    kinematics = RobotKinematics(
        load_config(["+robot.collision.capsules_per_link={panda_link5: 3}"]).robot
    )
    plain = RobotKinematics(base.robot)
    pieces = [f"left/panda_link5#{k}" for k in range(3)]
    assert (
        all(p in kinematics.capsules for p in pieces)
        and "left/panda_link5" not in kinematics.capsules
    )
    points = collision_points(base.robot.arm_urdf_text(base.robot.arms[0]))["left/panda_link5"]
    gaps = [
        point_segment_distance(points, kinematics.capsules[p]) - kinematics.capsules[p].radius
        for p in pieces
    ]
    assert np.all(np.min(gaps, axis=0) <= 1e-9)
    names = {(p.first, p.second) for p in kinematics.pairs}
    assert not any(
        a.startswith("left/panda_link5#") and b.startswith("left/panda_link5#") for a, b in names
    )

    def partners(kin, name):
        return {
            link_of(b if a == name else a)
            for a, b in ((p.first, p.second) for p in kin.pairs)
            if name in (a, b)
        }

    for piece in pieces:  # each piece pairs with the links the whole link paired with
        assert partners(kinematics, piece) == partners(plain, "left/panda_link5")
    with pytest.raises(ConfigError, match=r"capsules_per_link names \['panda_link9'\]"):
        RobotKinematics(load_config(["+robot.collision.capsules_per_link={panda_link9: 2}"]).robot)
    with pytest.raises(ConfigError, match=r"capsules_per_link\.panda_link5: a whole number"):
        load_config(["+robot.collision.capsules_per_link={panda_link5: 0}"])
