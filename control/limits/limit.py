"""The one interface every limit of the safety filter implements (as mink's `Limit`).

A limit turns the state of a control step into a restriction on the step `dq` (the change of
the 16-value commanded target over one period). The state is

    base      the configuration the step starts from (the filter's last safe target),
    previous  the last executed step (base minus the target before it; zero on grippers),

and the control period dt, which a limit stores when it is built. A limit returns either

    `Bounds`      per-variable lower <= dq <= upper (`BoundsLimit.step_bounds`), or
    `Constraint`  inequality rows G dq <= h with a name per row (`RowsLimit.step_rows`),

and the filter stacks whatever its config lists (`SafetyFilterConfig.limits`, built through
`control.limits.registry`). Bounds are intersected and solved by clipping; rows go to the QP.
Reports name a binding bound `<name>:<command name>` (e.g. `acceleration:left/panda_joint1`)
and a binding row by the row's own name.

Two roles change how the filter combines the bounds (see `SafetyFilter`):

- `yields` (the position limit): where its bounds conflict with the others' (a joint outside
  its range, or numerically tight braking), the filter takes the step the other bounds allow
  that is nearest to it, instead of an empty intersection;
- `relaxable` (the acceleration limit): given up for one step when braking within it would
  break a collision row (reported in `FilterReport.relaxed` under the limit's name).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from control.limits.constraint import Bounds, Constraint


class Limit:
    """A restriction on the step dq: a `BoundsLimit` or a `RowsLimit`. `name` is its config
    name (`control.limits.registry`) and its prefix in reports."""

    name: str = ""


class BoundsLimit(Limit, ABC):
    """A limit that bounds each variable of the step separately."""

    #: Yield to the other bounds where they conflict (the step nearest to this limit is taken).
    yields: bool = False
    #: May be relaxed for one step so that braking keeps a collision distance.
    relaxable: bool = False

    @abstractmethod
    def step_bounds(
        self,
        base: np.ndarray,
        previous: np.ndarray,
        out: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Bounds:
        """Bounds on dq for a step from `base` after the step `previous`.

        With `out` (lower, upper arrays of the step's length) the bounds are written there and
        the returned `Bounds` holds those arrays: the filter's hot path allocates nothing else.
        """

    def chunk_violations(
        self, starts: np.ndarray, previous: np.ndarray, steps: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Which steps of a chunk break this limit: a (T, n) flag array and the (T, n) values
        a report quotes for them. Step t goes from `starts[t]` by `steps[t]`, after the step
        `previous[t]` (`SafetyFilter.check_chunk`).

        This default asks `step_bounds` step by step and quotes the steps; limits with a
        vectorised (or differently stated) check override it.
        """
        bad = np.zeros(steps.shape, dtype=bool)
        for t in range(steps.shape[0]):
            bounds = self.step_bounds(starts[t], previous[t])
            bad[t] = ~bounds.contains(steps[t], tolerance)
        return bad, steps


class RowsLimit(Limit, ABC):
    """A limit given as inequality rows on the step (couples variables, e.g. a distance)."""

    @abstractmethod
    def step_rows(self, base: np.ndarray, previous: np.ndarray) -> Constraint:
        """Rows G dq <= h for a step from `base` after the step `previous`, named per row."""
