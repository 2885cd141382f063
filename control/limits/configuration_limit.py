"""Joint position limits, kept `margin` inside the URDF range, with room to brake.

With r = (upper - margin) - q the room left before the limit, the plain bound is dq <= r.
That alone is not enough once accelerations are limited: a joint running at full speed towards
its limit would need to stop in one step, which the acceleration limit forbids, and the QP
would become infeasible one step later. So the step is also bounded by the largest step from
which the joint can still stop in time when it decelerates by `a = a_max dt^2` per step.

Braking from a step u takes the steps u, u - a, ..., u - k a with k = floor(u / a), covering

    D(u) = (k + 1) u - a k (k + 1) / 2,

increasing and piecewise linear in u. The largest u with D(u) <= r lies on the piece whose
k is the largest with D(k a) = a k (k + 1) / 2 <= r, that is
k = floor((sqrt(1 + 8 r / a) - 1) / 2), and there

    u_max(r) = r / (k + 1) + a k / 2       (<= r, = r when k = 0).

The bound is self-consistent: braking from u_max(r) covers exactly r, so after the step the
room is D(u) - u = D(u - a) and the decelerated step u - a is again allowed; a braking joint
never meets an infeasible step. The lower side is the mirror image.
"""

from __future__ import annotations

import numpy as np

from control.limits.constraint import Bounds
from control.limits.limit import BoundsLimit


def braking_step(room: np.ndarray, deceleration: np.ndarray) -> np.ndarray:
    """Largest step from which a joint still stops within `room` (>= 0), braking by `deceleration`.

    An infinite deceleration (or an infinite room) gives the room itself.
    """
    a = np.where(np.isfinite(deceleration), deceleration, _NO_BRAKING)
    return _braking(np.asarray(room, dtype=float), a)


def _braking(room: np.ndarray, a: np.ndarray) -> np.ndarray:
    finite = np.isfinite(room)
    step = _braking_finite(np.where(finite, room, 0.0), a)
    return np.where(finite, step, room)


def _braking_finite(room: np.ndarray, a: np.ndarray) -> np.ndarray:
    """u_max(r) of the module docstring, for finite rooms r >= 0."""
    k = np.floor(0.5 * (np.sqrt(1.0 + 8.0 * room / a) - 1.0))
    return room / (k + 1.0) + 0.5 * a * k


def _room_for(max_step: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The room D(u) needed to stop from a step u = max_step (module docstring), per entry."""
    u = np.broadcast_to(np.asarray(max_step, float), a.shape)
    k = np.floor(u / a)
    return (k + 1.0) * u - 0.5 * a * k * (k + 1.0)


#: A deceleration so large that braking_step(r) == r for any r < 1e11 (used for "no limit").
_NO_BRAKING = 1e12


class ConfigurationLimit(BoundsLimit):
    """Position limits on the variables in `indices`, `margin` inside [lower, upper].

    Its bounds yield to the motion limits where they conflict (`yields`, see the filter): a
    joint outside its range moves back as fast as velocity and acceleration allow.
    """

    name = "position"
    yields = True

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        indices: np.ndarray,
        margin: float | np.ndarray = 0.0,
        deceleration: np.ndarray | None = None,
        max_step: np.ndarray | None = None,
    ) -> None:
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        self.n = lower.size
        self.indices = np.asarray(indices, dtype=int)
        margin = np.broadcast_to(np.asarray(margin, float), lower.shape)
        # A margin wider than half the range would leave no room: keep at least the middle.
        margin = np.minimum(margin, 0.999 * 0.5 * (upper - lower))
        self.lower = np.full(self.n, -np.inf)
        self.upper = np.full(self.n, np.inf)
        self.lower[self.indices] = (lower + margin)[self.indices]
        self.upper[self.indices] = (upper - margin)[self.indices]
        decel = np.full(self.n, np.inf) if deceleration is None else np.asarray(deceleration, float)
        decel = np.where(np.isfinite(decel), decel, _NO_BRAKING)[self.indices]
        contiguous = np.array_equal(self.indices, np.arange(self.indices[0], self.indices[-1] + 1))
        self._part = slice(self.indices[0], self.indices[-1] + 1) if contiguous else self.indices
        # Both sides of the limited variables at once: row 0 is the room above (upper - q),
        # row 1 the room below (q - lower); the braking formula's constants per row.
        self._ends = np.stack((self.upper[self.indices], -self.lower[self.indices]))
        self._sign = np.array([[1.0], [-1.0]])
        a = np.stack((decel, decel))
        self._eight_over_a, self._half_a = 8.0 / a, 0.5 * a
        # Beyond this room the braking bound exceeds `max_step` (pass the velocity limit's),
        # so the plain room serves: braking_step(far) >= max_step, as braking_step increases.
        self._far = np.full_like(a, np.inf) if max_step is None else _room_for(max_step, a)
        self._free = np.isin(np.arange(self.n), self.indices, invert=True)

    def bounds(
        self, command: np.ndarray, out: tuple[np.ndarray, np.ndarray] | None = None
    ) -> Bounds:
        """Bounds on dq at `command`: within the limit and slow enough to stop before it.

        With `out` (lower, upper arrays) the bounds are written there (no allocation). Given
        `max_step` (the velocity limit per step), joints with more room than it takes to stop
        from `max_step` get the plain room: there the velocity limit binds before braking.

        A joint already outside its (margin) range gets a bound below zero on that side (it must
        move back inside); the safety filter caps that demand at what velocity and acceleration
        allow. (min(room, u_max(max(room, 0))) is the room itself when the room is negative.)
        """
        signed_room = self._ends - self._sign * command[self._part]
        if (signed_room > self._far).all():  # far from every limit: braking never binds first
            step = signed_room
        else:
            room = np.maximum(signed_room, 0.0)
            k = np.floor(0.5 * (np.sqrt(1.0 + self._eight_over_a * room) - 1.0))
            step = room / (k + 1.0) + self._half_a * k  # u_max(room) <= room
            # at or past the limit: the (non-positive) room itself
            step = np.where(signed_room <= 0.0, signed_room, step)
        lower, upper = (np.empty(self.n), np.empty(self.n)) if out is None else out
        lower[self._free], upper[self._free] = -np.inf, np.inf
        np.negative(step[1], out=lower[self._part])
        upper[self._part] = step[0]
        return Bounds(lower, upper)

    def step_bounds(
        self,
        base: np.ndarray,
        previous: np.ndarray,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Bounds:
        """`bounds(base)`: within the (margin) range, slow enough to stop before it."""
        return self.bounds(base, out)

    def chunk_violations(
        self, starts: np.ndarray, previous: np.ndarray, steps: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Targets outside the (margin) range, quoting the targets. (A chunk is checked against
        the range itself: whether it brakes in time shows as its acceleration.)"""
        targets = starts + steps
        return (targets < self.lower - tolerance) | (targets > self.upper + tolerance), targets
