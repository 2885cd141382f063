"""Offline fixtures for the controller tests: the dual Panda over a table, no MuJoCo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from robots.description import RobotConfig
from robots.obstacles import BoxObstacle
from robots.pinocchio_model import RobotKinematics

ROOT = Path(__file__).resolve().parents[2]

#: Table top at z = 0, the arms based on it at y = +-0.30 facing +x.
TABLE = BoxObstacle("table", (1.0, 1.4, 0.05), (0.35, 0.0, -0.025))


@pytest.fixture(scope="session")
def robot() -> RobotConfig:
    raw = yaml.safe_load((ROOT / "configs/robot/dual_panda.yaml").read_text())
    return RobotConfig.from_dict(raw)


@pytest.fixture(scope="session")
def kinematics(robot) -> RobotKinematics:
    return RobotKinematics(robot, world_from_table=np.eye(4), obstacles=(TABLE,))


@pytest.fixture(scope="session")
def near_command(robot) -> np.ndarray:
    """Both arms turned towards each other: hands 3.8 cm apart, five pairs within 0.10 m."""
    command = robot.home_command.copy()
    command[0], command[7] = -0.4, 0.4
    return command


def random_commands(robot: RobotConfig, rng: np.random.Generator, count: int) -> np.ndarray:
    """Commands drawn uniformly inside the joint limits."""
    return rng.uniform(robot.command_lower, robot.command_upper, size=(count, robot.command_dim))
