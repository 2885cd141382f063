"""Collision avoidance rows: every checked pair stays at least its `min_distance` apart.

With d the distance of a pair at the current command and J_d its command-space Jacobian
(`control.proximity`, rows n^T (J_p2 - J_p1) at the closest points), the distance after the
step is, to first order, d + J_d dq. Asking it to close at most a fraction k (the gain) of the
remaining gap to d_min per step,

    d + J_d dq >= d_min + (1 - k)(d - d_min)     <=>     -J_d dq <= k (d - d_min),

keeps every row in displacement units (m) and makes a pair approach d_min geometrically: the
gap shrinks at most by the factor (1 - k) per step, which leaves the second-order error of the
linear model room to stay above d_min. A pair already inside d_min (d < d_min) gets a row that
asks it to move apart by k (d_min - d). Only pairs closer than the detection distance get a
row, a distance that grows with the speed of the last step (`within`), so fast approaches are
slowed down in time; the safety filter checks the exact distances after the step for any pair
the step could have brought below d_min from farther away (see `SafetyFilter`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from control.limits.constraint import Constraint
from control.limits.limit import RowsLimit
from control.proximity import PairDistances, Proximity


class CollisionLimit(RowsLimit):
    """Linearised distance rows of the pairs within `detection_distance`.

    The safety filter builds it itself (switched by `SafetyFilterConfig.collision`, not listed
    in `limits`): it takes the rows where the robot is rather than at the base, keeps their
    distances for the exact check after the step, and tightens rows there (`constraint`).
    `step_rows` is the plain interface: rows at the base, for the last step's speed.
    """

    name = "collision"

    def __init__(
        self,
        proximity: Proximity,
        min_distance: Mapping[str, float],
        detection_distance: float,
        gain: float = 0.5,
        lookahead: float = 1.0,
    ) -> None:
        self.proximity = proximity
        self.min_distance = np.array([float(min_distance[kind]) for kind in proximity.kinds])
        self.detection_distance = float(detection_distance)
        self.detection = np.full(proximity.n_pairs, self.detection_distance)
        self.gain = float(gain)
        self.lookahead = float(lookahead)
        self.row_names = np.array([f"collision:{name}" for name in proximity.names], dtype=object)
        self._lead = 1.0 + 1.0 / self.gain  # gap needed per unit approach speed
        # For row_limit: column scales (lookahead * lead, 1 / gain) and the detection gap.
        self._steps = np.empty((proximity.approach_matrix.shape[1], 2))
        self._step_scale = np.array([self.lookahead * self._lead, 1.0 / self.gain])
        self._detection_gap = self.detection - self.min_distance

    def within(self, previous_step: np.ndarray | None) -> np.ndarray | float:
        """Per-pair distance under which a pair gets a row, given the last step.

        A pair approaching at s per step needs its row before its gap to d_min shrinks below
        s / k: from then on the row lets it approach by k (d - d_min) per step, so the row must
        start where that still allows the current speed, or the filter would have to stop it
        abruptly (and a lagging servo would overshoot). Hence d_min + s (1 + 1/k), at least the
        detection distance. s is estimated as `speed_lookahead` times the certified bound
        `Proximity.approach_bound` of the last step (the bound is 2x or more above actual
        approaches); safety does not rest on the estimate, since the filter checks the exact
        distances after every step, it only decides how early a fast pair is slowed down.
        """
        if previous_step is None or not previous_step.any():
            return self.detection_distance
        speed = self.lookahead * self.proximity.approach_bound(previous_step)
        return np.maximum(self.detection, self.min_distance + speed * self._lead)

    def constraint(
        self,
        command: np.ndarray,
        forced: np.ndarray | None = None,
        tighten: np.ndarray | None = None,
        within: np.ndarray | float | None = None,
    ) -> tuple[Constraint, PairDistances]:
        """Rows at `command`, and the distances they came from.

        `within` (default: the detection distance) is the distance under which a pair gets a
        row (see `within`, `binding_limit`, `row_limit`); beyond it only certified lower bounds
        are known. `forced` (bool per pair) adds rows for pairs beyond it; `tighten` (m per
        pair) lowers the allowed approach of those pairs, to correct the linear model where the
        exact distance after a step undercut it.
        """
        if within is None:
            within = self.detection_distance
        if forced is not None:
            within = np.where(forced, np.inf, within)
        distances = self.proximity.evaluate(command, within, jacobian=True)
        return self.rows_from(distances, tighten), distances

    def step_rows(self, base: np.ndarray, previous: np.ndarray) -> Constraint:
        """Rows at `base` for the pairs within `within(previous)`."""
        return self.constraint(base, within=self.within(previous))[0]

    def row_limit(self, previous_step: np.ndarray, move: np.ndarray) -> np.ndarray:
        """min(`within(previous_step)`, `binding_limit(move)`) with one matmul for both."""
        steps = self._steps  # (command_dim, 2) scratch: |previous_step|, |move| * lead / gain
        np.abs(previous_step, out=steps[:, 0])
        np.abs(move, out=steps[:, 1])
        steps *= self._step_scale
        approach = self.proximity.approach_matrix @ steps
        ahead = np.maximum(approach[:, 0], self._detection_gap)
        return self.min_distance + np.minimum(ahead, approach[:, 1])

    def binding_limit(self, move: np.ndarray) -> np.ndarray:
        """Per pair, the distance below which its row can bind for `move` (from the point of
        linearisation to the planned target): the row asks for at most k (d - d_min) approach,
        and `move` brings the pair at most `approach_bound(move)` closer, so pairs farther than
        d_min + approach / k satisfy their row at that target whatever their Jacobian."""
        return self.min_distance + self.proximity.approach_bound(move) / self.gain + 1e-9

    def rows_from(self, distances: PairDistances, tighten: np.ndarray | None = None) -> Constraint:
        """The rows of already evaluated distances (evaluated with `jacobian=True`)."""
        near = distances.near
        h = self.gain * (distances.distance[near] - self.min_distance[near])
        if tighten is not None:
            h = h - tighten[near]
        return Constraint(-distances.rows, h, tuple(self.row_names[near]))
