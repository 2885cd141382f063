"""The expert's IK: `control.ik.ArmIK` (placo, with the controller's collision distances)."""

from __future__ import annotations

import numpy as np

from control.ik import ArmIK, IKConfig
from robots.pinocchio_model import RobotKinematics


class PlacoArmSolver:
    """`switchvla.expert.motion.ArmSolver` over the controller's placo IK.

    The scripts plan in a grasp frame whose z is the gripper's approach and y its closing
    direction (`switchvla.expert.grasps`); the gripper config says where those lie in its TCP
    frame, and poses are converted here, in and out (nothing to do for the Panda's hand)."""

    def __init__(self, kinematics: RobotKinematics, config: IKConfig | None = None) -> None:
        self.kinematics = kinematics
        self.ik = ArmIK(kinematics, config)
        rotation = kinematics.config.grasp.tcp_from_grasp
        self.tcp_from_grasp = None if np.array_equal(rotation, np.eye(3)) else rotation

    def solve(
        self, command: np.ndarray, arm_index: int, tcp_pose: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        if self.tcp_from_grasp is not None:
            tcp_pose = tcp_pose.copy()
            tcp_pose[:3, :3] = tcp_pose[:3, :3] @ self.tcp_from_grasp.T
        result = self.ik.solve(arm_index, tcp_pose, seed_command=command, frame="tcp")
        return result.command, result.success

    def tcp_pose(self, command: np.ndarray, arm_index: int) -> np.ndarray:
        """The grasp-frame pose at the arm's TCP."""
        pose = self.kinematics.tcp_pose(command, arm_index)
        if self.tcp_from_grasp is not None:
            pose[:3, :3] = pose[:3, :3] @ self.tcp_from_grasp
        return pose
