"""Gripper commands are clipped to their range and otherwise left as proposed.

The gripper value is the finger joint position (0 closed .. 0.04 m open). Policies command
it as open/close jumps and the force-limited finger actuator is what shapes the motion, so no
velocity or acceleration limit applies to it here; only the range is enforced.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds


class GripperLimit:
    """Bounds keeping `command + dq` inside [lower, upper] on the gripper variables."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, indices: np.ndarray) -> None:
        self.indices = np.asarray(indices, dtype=int)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.n = self.lower.size

    def bounds(self, command: np.ndarray) -> Bounds:
        idx = self.indices
        lower, upper = np.full(self.n, -np.inf), np.full(self.n, np.inf)
        lower[idx] = self.lower[idx] - command[idx]
        upper[idx] = self.upper[idx] - command[idx]
        return Bounds(lower, upper)
