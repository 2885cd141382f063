"""Joint velocity limits as a bound on the change of the target over one step.

|dq_i| <= factor * v_i * dt, with v_i the URDF velocity limit. The commanded target, not the
measured joint, is what moves at this rate; the position servo follows it with a small lag.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds


class VelocityLimit:
    """Symmetric bound on the variables in `indices`; others stay free."""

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
