"""The two shapes every limit returns: per-variable bounds and general inequality rows.

All limits speak in the same variable: `dq`, the change of the 16-value commanded target over
one control step (units of the command: rad for arm joints, m for grippers). Bounds are kept
apart from rows because QP solvers take them natively and because, with a diagonal cost, a
problem with bounds only is solved exactly by clipping.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Bounds:
    """`lower <= dq <= upper` elementwise; +-inf where a limit leaves a variable free."""

    lower: np.ndarray
    upper: np.ndarray

    @staticmethod
    def free(n: int) -> Bounds:
        return Bounds(np.full(n, -np.inf), np.full(n, np.inf))

    def intersect(self, other: Bounds) -> Bounds:
        return Bounds(np.maximum(self.lower, other.lower), np.minimum(self.upper, other.upper))

    def contains(self, dq: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
        """Per-variable flag: dq lies inside the bounds (within `tolerance`)."""
        return (dq >= self.lower - tolerance) & (dq <= self.upper + tolerance)

    def binding(self, dq: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
        """Per-variable flag: dq sits on a finite bound (the limit is active)."""
        at_lower = np.isfinite(self.lower) & (dq <= self.lower + tolerance)
        at_upper = np.isfinite(self.upper) & (dq >= self.upper - tolerance)
        return at_lower | at_upper


@dataclass(frozen=True)
class Constraint:
    """Inequality rows `G dq <= h`, with one name per row for reports."""

    G: np.ndarray
    h: np.ndarray
    names: tuple[str, ...] = field(default=())

    @staticmethod
    def empty(n: int) -> Constraint:
        return Constraint(np.zeros((0, n)), np.zeros(0), ())

    @staticmethod
    def from_bounds(bounds: Bounds, names: Sequence[str] = ()) -> Constraint:
        """Rows `dq <= upper` and `-dq <= -lower` for the finite bounds (for solvers or tests)."""
        n = bounds.lower.size
        eye = np.eye(n)
        up, low = np.isfinite(bounds.upper), np.isfinite(bounds.lower)
        labels = list(names) if names else [str(i) for i in range(n)]
        return Constraint(
            np.vstack([eye[up], -eye[low]]),
            np.concatenate([bounds.upper[up], -bounds.lower[low]]),
            tuple([f"{labels[i]}<=" for i in np.flatnonzero(up)])
            + tuple([f"{labels[i]}>=" for i in np.flatnonzero(low)]),
        )

    @property
    def rows(self) -> int:
        return int(self.h.size)

    def violation(self, dq: np.ndarray) -> np.ndarray:
        """`G dq - h`: positive entries are violated rows."""
        return self.G @ dq - self.h

    def stack(self, other: Constraint) -> Constraint:
        G, h = np.vstack([self.G, other.G]), np.concatenate([self.h, other.h])
        return Constraint(G, h, self.names + other.names)
