"""Joint acceleration limits as a bound on how much the step may change from the last one.

With u_prev the change of the target over the previous step, the second difference is
(dq - u_prev) / dt^2, so |accel_i| <= a_i becomes |dq_i - u_prev_i| <= a_i dt^2.
URDFs carry no acceleration limits: the values come from the controller config (the Franka
datasheet for the Panda).
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds
from control.limits.limit import BoundsLimit


class AccelerationLimit(BoundsLimit):
    """Bound around the previous step on the variables in `indices`; others stay free.

    The safety filter brakes within it (`braking_step`) when it holds, and relaxes it for a
    step when braking alone would break a collision row (`relaxable`).
    """

    name = "acceleration"
    relaxable = True

    def __init__(
        self, acceleration: np.ndarray, dt: float, indices: np.ndarray, factor: float = 1.0
    ) -> None:
        acceleration = np.asarray(acceleration, float)
        self.indices = np.asarray(indices, dtype=int)
        self.max_change = np.full(acceleration.size, np.inf)
        self.max_change[self.indices] = factor * acceleration[self.indices] * dt * dt

    def bounds(
        self, previous_step: np.ndarray, out: tuple[np.ndarray, np.ndarray] | None = None
    ) -> Bounds:
        """Bounds on dq around the previous step; written into `out` (lower, upper) if given."""
        if out is None:
            return Bounds(previous_step - self.max_change, previous_step + self.max_change)
        np.subtract(previous_step, self.max_change, out=out[0])
        np.add(previous_step, self.max_change, out=out[1])
        return Bounds(out[0], out[1])

    def step_bounds(
        self,
        base: np.ndarray,
        previous: np.ndarray,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Bounds:
        """`bounds(previous)`: the step may change by at most `max_change` from the last."""
        return self.bounds(previous, out)

    def chunk_violations(
        self, starts: np.ndarray, previous: np.ndarray, steps: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps changing faster than the limit, quoting the changes."""
        change = steps - previous
        return np.abs(change) > self.max_change + tolerance, change

    def braking_step(self, previous_step: np.ndarray) -> np.ndarray:
        """The step that slows every joint as fast as allowed: |u| shrinks by a dt^2, to 0."""
        change = np.where(np.isfinite(self.max_change), self.max_change, np.abs(previous_step))
        return np.sign(previous_step) * np.maximum(np.abs(previous_step) - change, 0.0)
