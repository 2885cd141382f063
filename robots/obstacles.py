"""Static obstacles of a scene (table, cabinet) shared by the simulator and the controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.transforms import pose_matrix


@dataclass(frozen=True)
class BoxObstacle:
    """An axis box in the world: `size` is the full extent (m) along its local axes."""

    name: str
    size: tuple[float, float, float]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        return pose_matrix(self.xyz, self.rpy)
