"""Joint velocity limits as a bound on the change of the target over one step.

|dq_i| <= factor * v_i * dt, with v_i the URDF velocity limit. The commanded target, not the
measured joint, is what moves at this rate; the position servo follows it with a small lag.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds
from control.limits.limit import BoundsLimit


class VelocityLimit(BoundsLimit):
    """Symmetric bound on the variables in `indices`; others stay free."""

    name = "velocity"

    def __init__(
        self, velocity: np.ndarray, dt: float, indices: np.ndarray, factor: float = 1.0
    ) -> None:
        velocity = np.asarray(velocity, float)
        self.indices = np.asarray(indices, dtype=int)
        self.max_step = np.full(velocity.size, np.inf)
        self.max_step[self.indices] = factor * velocity[self.indices] * dt
        self._bounds = Bounds(-self.max_step, self.max_step.copy())

    def bounds(self) -> Bounds:
        """The bounds do not depend on the state: the same object every step."""
        return self._bounds

    def step_bounds(
        self,
        base: np.ndarray,
        previous: np.ndarray,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Bounds:
        """`bounds()`, copied into `out` (lower, upper) if given."""
        if out is None:
            return self._bounds
        out[0][:] = self._bounds.lower
        out[1][:] = self._bounds.upper
        return Bounds(out[0], out[1])

    def chunk_violations(
        self, starts: np.ndarray, previous: np.ndarray, steps: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps faster than the limit, quoting the steps."""
        return np.abs(steps) > self.max_step + tolerance, steps
