"""The expert's IK: `control.ik.ArmIK` (placo, with the controller's collision distances)."""

from __future__ import annotations

import numpy as np

from control.ik import ArmIK, IKConfig
from robots.pinocchio_model import RobotKinematics


class PlacoArmSolver:
    """`switchvla.expert.motion.ArmSolver` over the controller's placo IK."""

    def __init__(self, kinematics: RobotKinematics, config: IKConfig | None = None) -> None:
        self.kinematics = kinematics
        self.ik = ArmIK(kinematics, config)

    def solve(
        self, command: np.ndarray, arm_index: int, tcp_pose: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        result = self.ik.solve(arm_index, tcp_pose, seed_command=command, frame="tcp")
        return result.command, result.success

    def tcp_pose(self, command: np.ndarray, arm_index: int) -> np.ndarray:
        return self.kinematics.tcp_pose(command, arm_index)
