"""ACT-style temporal ensembling of overlapping action chunks.

Each predicted chunk contributes its first `horizon` actions (30 in the paper). The action for
control step s averages every stored chunk's prediction for s with weights exp(-m * i), where
i = 0 is the oldest prediction (ACT, Zhao et al. 2023): m > 0 favours older predictions, which
makes the executed motion smooth; m = 0 is a plain mean.

A chunk predicted at step p covers steps p .. p + horizon - 1. If a step is covered by no chunk
(predictions further apart than the horizon), the last chunk's final action is held rather
than inventing motion.

`latest` dimensions (the grippers, `inference.ensemble_gripper: false`) take the newest
prediction instead of the blend: closing a gripper is a decision made on arrival, and
blending chunks that planned it for different arrival times turns it into a ramp that starts
with the earliest plan (measured on a coke-bottle pick: the fingers narrowed from 0.039 to
0.018 m over 30 steps while the hand was still held above the bottle).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np


def ensemble_weights(count: int, m: float) -> np.ndarray:
    """Normalised weights exp(-m * i), i = 0 the oldest of `count` predictions."""
    if count < 1:
        raise ValueError("ensemble_weights needs at least one prediction")
    weights = np.exp(-m * np.arange(count, dtype=float))
    return weights / weights.sum()


class TemporalEnsembler:
    """Stores recent chunks by the step they were predicted at and blends them per step."""

    def __init__(self, horizon: int = 30, m: float = 0.01, latest: Sequence[int] = ()) -> None:
        if horizon < 1:
            raise ValueError(f"ensemble horizon must be at least 1, got {horizon}")
        self.horizon, self.m = int(horizon), float(m)
        self.latest = [int(i) for i in latest]
        self._chunks: deque[tuple[int, np.ndarray]] = deque()
        self._last: np.ndarray | None = None

    def reset(self) -> None:
        """Forget every stored prediction (e.g. when the instruction they were made for ends)."""
        self._chunks.clear()
        self._last = None

    def __len__(self) -> int:
        return len(self._chunks)

    def add(self, step: int, chunk: np.ndarray) -> None:
        """Store a (K, D) chunk predicted at control step `step` (its row 0 acts at `step`)."""
        chunk = np.asarray(chunk, dtype=float)
        if chunk.ndim != 2 or len(chunk) == 0:
            raise ValueError(f"a chunk is (K, D) with K >= 1, got shape {chunk.shape}")
        if self._chunks and step < self._chunks[-1][0]:
            raise ValueError(f"chunk for step {step} after one for step {self._chunks[-1][0]}")
        self._chunks.append((int(step), chunk[: self.horizon].copy()))

    def action(self, step: int) -> np.ndarray:
        """The blended action for control step `step`; drops chunks that no longer cover it."""
        expired = [(s, c) for s, c in self._chunks if step - s >= len(c)]
        if expired:
            self._last = expired[-1][1][-1]
            self._chunks = deque((s, c) for s, c in self._chunks if step - s < len(c))
        if not self._chunks:
            if self._last is None:
                raise RuntimeError("no chunk has been predicted yet")
            return self._last.copy()
        predictions = np.stack(
            [chunk[step - start] for start, chunk in self._chunks if step >= start]
        )
        action = ensemble_weights(len(predictions), self.m) @ predictions
        if self.latest:
            action[self.latest] = predictions[-1, self.latest]
        return action
