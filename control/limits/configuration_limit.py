"""Joint position limits, kept `margin` inside the URDF range, with room to brake.

With r = (upper - margin) - q the room left before the limit, the plain bound is dq <= r.
That alone is not enough once accelerations are limited: a joint running at full speed towards
its limit would need to stop in one step, which the acceleration limit forbids, and the QP
would become infeasible one step later. So the step is also bounded by the largest step from
which the joint can still stop in time when it decelerates by `a = a_max dt^2` per step.

Braking from a step u in decrements of a covers u + (u - a) + (u - 2a) + ... which, for
u = k a, is a k (k + 1) / 2 = u (u + a) / (2 a). Setting that equal to r and solving for u:

    u_max(r) = (-a + sqrt(a^2 + 8 a r)) / 2.

The bound is self-consistent: if u = u_max(r), the room after the step is
r - u = u (u - a) / (2 a) = u_max^{-1}(u - a), so the decelerated step u - a is allowed next
time, and a braking joint never meets an infeasible step. The lower side is the mirror image.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds


def braking_step(room: np.ndarray, deceleration: np.ndarray) -> np.ndarray:
    """Largest step from which a joint still stops within `room` decelerating by `deceleration`.

    `room` must be >= 0; joints with infinite deceleration get `room` back (no braking needed).
    """
    a = deceleration
    with np.errstate(invalid="ignore"):
        step = 0.5 * (-a + np.sqrt(a * a + 8.0 * a * room))
    return np.where(np.isfinite(a), step, room)


class ConfigurationLimit:
    """Position limits on the variables in `indices`, `margin` inside [lower, upper]."""

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        indices: np.ndarray,
        margin: float | np.ndarray = 0.0,
        deceleration: np.ndarray | None = None,
    ) -> None:
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        self.indices = np.asarray(indices, dtype=int)
        margin = np.broadcast_to(np.asarray(margin, float), lower.shape)
        # A margin wider than half the range would leave no room: keep at least the middle.
        half = 0.5 * (upper - lower)
        margin = np.minimum(margin, 0.999 * half)
        self.lower = lower + margin
        self.upper = upper - margin
        self.n = lower.size
        self.deceleration = (
            np.full(self.n, np.inf) if deceleration is None else np.asarray(deceleration, float)
        )

    def bounds(self, command: np.ndarray) -> Bounds:
        """Bounds on dq at `command`: within the limit and slow enough to stop before it.

        A joint already outside its (margin) range gets an upper bound below zero (it must move
        back inside); the safety filter caps that demand at what velocity and acceleration allow.
        """
        idx = self.indices
        lower, upper = np.full(self.n, -np.inf), np.full(self.n, np.inf)
        room_up = self.upper[idx] - command[idx]
        room_down = command[idx] - self.lower[idx]
        a = self.deceleration[idx]
        up = np.minimum(room_up, braking_step(np.maximum(room_up, 0.0), a))
        down = np.minimum(room_down, braking_step(np.maximum(room_down, 0.0), a))
        upper[idx] = np.where(room_up >= 0.0, up, room_up)
        lower[idx] = np.where(room_down >= 0.0, -down, -room_down)
        return Bounds(lower, upper)
