"""Robot descriptions and the two models built from each: MuJoCo (simulation) and Pinocchio
(control). A new robot is a new `configs/robot/*.yaml`, not new code."""

from robots.description import COMMAND_ORDER, RobotConfig

__all__ = ["COMMAND_ORDER", "RobotConfig"]
