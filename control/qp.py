"""The closest-target QP, solved through qpsolvers, with the answer checked before use.

    minimise   1/2 (x - x_p)^T W (x - x_p)     (W diagonal: per-variable weights)
    subject to lower <= x <= upper,  G x <= h

A solver's answer is only accepted if it is finite and, clipped to the bounds (which then hold
exactly), satisfies every row to within `tolerance`; anything else (None, an exception, a loose
answer) is reported as a failure, so the caller never passes an unchecked vector on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from control.limits.constraint import Bounds, Constraint

#: Stand-in for an infinite bound: some solvers reject inf, and no step is this large.
_BIG = 1e9

#: Solvers that want sparse matrices (passing dense ones makes qpsolvers warn and convert).
_SPARSE_SOLVERS = frozenset({"osqp", "scs", "clarabel", "highs", "piqp", "qpalm", "mosek"})


@dataclass(frozen=True)
class QPResult:
    x: np.ndarray | None
    solver: str
    status: str  # "optimal", or why not

    @property
    def ok(self) -> bool:
        return self.x is not None


def solve_closest(
    target: np.ndarray,
    weights: np.ndarray,
    bounds: Bounds,
    constraint: Constraint,
    solver: str,
    options: dict[str, Any] | None = None,
    tolerance: float = 1e-6,
    hessian: np.ndarray | None = None,
) -> QPResult:
    """The point closest to `target` (weighted) inside `bounds` and `constraint`.

    `hessian` may pass diag(weights) prebuilt, to save rebuilding it every step.
    """
    lower = np.maximum(bounds.lower, -_BIG)
    upper = np.minimum(bounds.upper, _BIG)
    if np.any(lower > upper + tolerance):
        return QPResult(None, solver, "infeasible bounds")
    P = np.diag(weights) if hessian is None else hessian
    q = -weights * target
    G = constraint.G if constraint.rows else None
    h = constraint.h if constraint.rows else None
    if solver in _SPARSE_SOLVERS:
        P = sp.csc_matrix(P)
        G = sp.csc_matrix(G) if G is not None else None
    try:
        x = qpsolvers.solve_qp(P, q, G, h, lb=lower, ub=upper, solver=solver, **(options or {}))
    except Exception as error:  # a solver's failure must not escape the filter
        return QPResult(None, solver, f"solver error: {type(error).__name__}: {error}")
    if x is None:
        return QPResult(None, solver, "no solution (infeasible or not converged)")
    x = np.asarray(x, dtype=float)
    if x.shape != target.shape or not np.isfinite(x).all():
        return QPResult(None, solver, "non-finite solution")
    # Clipping makes the bounds hold exactly; the rows are then checked on what is returned.
    x = np.minimum(np.maximum(x, lower), upper)
    if constraint.rows and (constraint.G @ x - constraint.h).max() > tolerance:
        return QPResult(None, solver, "solution violates a row")
    return QPResult(x, solver, "optimal")
