"""Joints -> each arm's tool-centre-point pose in the world, for the pose estimator.

A wrist camera is rigid on its hand, so where it sees an object relative to the TCP is a
function of its image alone; placing that in the world is the arm's forward kinematics,
which an MLP that reads joints has to learn to a centimetre and does not
(docs/experiments/18-hand-relative-estimator.md). `HandFrames` computes it exactly with the
controller's Pinocchio model, so the estimator's wrist heads only read the image.
"""

from __future__ import annotations

import numpy as np

from robots.pinocchio_model import RobotKinematics

#: Camera-name suffix of a wrist camera: "left_wrist" rides on the arm named "left".
WRIST_SUFFIX = "_wrist"


def wrist_arm_name(camera: str) -> str | None:
    """The arm a wrist camera rides on, by name; None for a fixed camera."""
    return camera[: -len(WRIST_SUFFIX)] if camera.endswith(WRIST_SUFFIX) else None


class HandFrames:
    """The TCP frames that wrist cameras ride on, in the scene's world frame.

    `overrides`: the config overrides (`robot=...`, `scene=...`) that compose the robot and the
    scene the estimator was trained in (recorded in its config, so run time uses the same);
    `cameras`: the wrist cameras, in the order the frames are returned."""

    def __init__(self, overrides: tuple[str, ...], cameras: tuple[str, ...]) -> None:
        from switchvla.config import load_config

        config = load_config(list(overrides))
        self.overrides, self.cameras = tuple(overrides), tuple(cameras)
        self.kinematics = RobotKinematics(config.robot, config.scene.world_from_table)
        self.joint_names = tuple(config.robot.command_names)
        arms = []
        for camera in cameras:
            name = wrist_arm_name(camera)
            if name is None:
                raise ValueError(f"camera {camera!r} is not a wrist camera (no {WRIST_SUFFIX!r})")
            arms.append(config.robot.arm_index(name))
        self.frames = [self.kinematics.tcp_frames[arm] for arm in arms]

    def __call__(self, joints: np.ndarray) -> np.ndarray:
        """(N, D) joints in the robot's command order -> (N, cameras, 3, 4) float32
        world-from-TCP transforms (rotation, then translation) of each camera's arm."""
        joints = np.asarray(joints, dtype=float)
        if joints.ndim != 2 or joints.shape[1] != len(self.joint_names):
            raise ValueError(
                f"joints of shape {joints.shape}; expected (N, {len(self.joint_names)}) in "
                f"the order {list(self.joint_names)}"
            )
        out = np.empty((len(joints), len(self.frames), 3, 4), dtype=np.float32)
        for n, command in enumerate(joints):
            out[n] = self.kinematics.frame_poses(command, self.frames)[:, :3]
        return out
