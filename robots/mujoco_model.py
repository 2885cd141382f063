"""The simulator's model of the robot: each arm compiled from the URDF into an MjSpec and
attached to the scene at its mount, with position servos, a one-actuator gripper and a wrist
camera. Names match the Pinocchio model (`<prefix><urdf name>`)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from robots.description import ArmMount, RobotConfig
from robots.transforms import matrix_to_quat_wxyz, pose_matrix, rpy_matrix

#: MuJoCo collision group of robot geoms; scenes put their own geoms elsewhere.
ROBOT_GEOM_GROUP = 2


def wrist_camera_name(arm: ArmMount) -> str:
    return f"{arm.name}_wrist"


def _mujoco_urdf(urdf_text: str) -> str:
    """Add MuJoCo compiler options to a URDF: keep fixed links (hand and TCP frames stay bodies)
    and drop visual geoms (the collision meshes double as the low-poly visuals)."""
    root = ET.fromstring(urdf_text)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension,
        "compiler",
        fusestatic="false",
        discardvisual="true",
        balanceinertia="true",
        strippath="false",
    )
    return ET.tostring(root, encoding="unicode")


def _arm_spec(config: RobotConfig, arm: ArmMount) -> mujoco.MjSpec:
    """One arm (unprefixed names) with actuators, camera and contact settings."""
    spec = mujoco.MjSpec.from_string(_mujoco_urdf(config.urdf_text))
    limits = config.joint_limits
    for body in spec.bodies:
        body.gravcomp = 1.0  # the real arm's controller compensates gravity
    finger_geoms = set()
    for body_name in config.finger_links:
        for geom in spec.body(body_name).geoms:
            finger_geoms.add(geom.name)
            geom.friction = list(config.gripper.pad_friction)
            geom.condim = 4
            geom.solref = [0.005, 1.0]
            geom.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
    hand_bodies = {config.hand_frame, *config.finger_links}
    for geom in spec.geoms:
        geom.group = ROBOT_GEOM_GROUP
        color = "hand" if geom.parent.name in hand_bodies else "link"
        if color in config.colors:
            geom.rgba = list(config.colors[color])
    for joint_name, kp in zip(config.arm_joints, config.actuator.kp, strict=True):
        joint = spec.joint(joint_name)
        joint.armature = config.actuator.armature
        actuator = spec.add_actuator(name=joint_name, target=joint_name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        lim = limits[joint_name]
        actuator.set_to_position(kp=kp, dampratio=config.actuator.dampratio)
        actuator.ctrlrange = [lim.lower, lim.upper]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-lim.effort, lim.effort]
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    grip = limits[config.gripper.joint]
    gripper = spec.add_actuator(name=config.gripper.joint, target=config.gripper.joint)
    gripper.trntype = mujoco.mjtTrn.mjTRN_JOINT
    gripper.set_to_position(kp=config.gripper.kp, dampratio=1.0)
    gripper.ctrlrange = [grip.lower, grip.upper]
    gripper.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    gripper.forcerange = [-config.gripper.force_limit, config.gripper.force_limit]
    gripper.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for name in (config.gripper.joint, *config.gripper.mimic_joints):
        spec.joint(name).damping = [2.0, 0.0, 0.0]
        spec.joint(name).armature = 0.01
    camera = config.wrist_camera
    spec.body(camera.body).add_camera(
        name=wrist_camera_name(arm),
        pos=list(camera.xyz),
        quat=list(matrix_to_quat_wxyz(rpy_matrix(camera.rpy))),
        fovy=camera.fovy,
    )
    # The SRDF's never-colliding pairs stay out of MuJoCo's contact search as well.
    body_names = {b.name for b in spec.bodies}
    for first, second in config.srdf_disabled_pairs:
        if first in body_names and second in body_names:
            spec.add_exclude(bodyname1=first, bodyname2=second)
    return spec


def attach_robot(world: mujoco.MjSpec, config: RobotConfig, world_from_table: np.ndarray) -> None:
    """Attach every arm of the robot to `world` at its mount (in the table-top frame)."""
    for arm in config.arms:
        placement = world_from_table @ pose_matrix(arm.base_xyz, arm.base_rpy)
        frame = world.worldbody.add_frame(
            pos=list(placement[:3, 3]), quat=list(matrix_to_quat_wxyz(placement[:3, :3]))
        )
        frame.attach_body(_arm_spec(config, arm).worldbody.first_body(), arm.prefix, "")
    _rename_attached_cameras(world, config)


def _rename_attached_cameras(world: mujoco.MjSpec, config: RobotConfig) -> None:
    """Attachment prefixes camera names too; give wrist cameras their plain public names."""
    for arm in config.arms:
        camera = world.camera(arm.prefix + wrist_camera_name(arm))
        if camera is not None:
            camera.name = wrist_camera_name(arm)


class RobotIndex:
    """MuJoCo ids of the robot's actuators, joints and bodies, in command order."""

    def __init__(self, model: mujoco.MjModel, config: RobotConfig) -> None:
        names = config.command_names
        self.actuators = np.array([model.actuator(name).id for name in names])
        self.qpos = np.array([model.jnt_qposadr[model.joint(name).id] for name in names])
        self.qvel = np.array([model.jnt_dofadr[model.joint(name).id] for name in names])
        self.hand_bodies = [model.body(a.prefix + config.hand_frame).id for a in config.arms]
        prefixes = tuple(a.prefix for a in config.arms)
        self.robot_bodies = {
            i for i in range(model.nbody) if model.body(i).name.startswith(prefixes)
        }
        self.finger_bodies = [
            {model.body(a.prefix + link).id for link in config.finger_links} for a in config.arms
        ]
        self.arm_of_body = {
            i: k
            for k, a in enumerate(config.arms)
            for i in range(model.nbody)
            if model.body(i).name.startswith(a.prefix)
        }
