"""Gripper commands are clipped to their range and otherwise left as proposed.

The gripper value is the finger joint position (0 closed .. 0.04 m open). Policies command
it as open/close jumps and the force-limited finger actuator is what shapes the motion, so no
velocity or acceleration limit applies to it here; only the range is enforced.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds
from control.limits.limit import BoundsLimit


class GripperLimit(BoundsLimit):
    """Bounds keeping `command + dq` inside [lower, upper] on the gripper variables."""

    name = "gripper"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, indices: np.ndarray) -> None:
        self.indices = np.asarray(indices, dtype=int)
        self.n = np.asarray(lower).size
        # Full-length ends, infinite on the other variables: inf - command stays inf.
        self.lower = np.full(self.n, -np.inf)
        self.upper = np.full(self.n, np.inf)
        self.lower[self.indices] = np.asarray(lower, float)[self.indices]
        self.upper[self.indices] = np.asarray(upper, float)[self.indices]

    def bounds(
        self, command: np.ndarray, out: tuple[np.ndarray, np.ndarray] | None = None
    ) -> Bounds:
        """Bounds on dq; written into `out` (lower, upper) if given."""
        if out is None:
            return Bounds(self.lower - command, self.upper - command)
        np.subtract(self.lower, command, out=out[0])
        np.subtract(self.upper, command, out=out[1])
        return Bounds(out[0], out[1])

    def step_bounds(
        self,
        base: np.ndarray,
        previous: np.ndarray,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Bounds:
        """`bounds(base)`: the step keeps the grippers in their range."""
        return self.bounds(base, out)

    def chunk_violations(
        self, starts: np.ndarray, previous: np.ndarray, steps: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Targets outside the gripper range, quoting the targets."""
        targets = starts + steps
        return (targets < self.lower - tolerance) | (targets > self.upper + tolerance), targets
