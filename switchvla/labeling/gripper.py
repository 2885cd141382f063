"""Contact from the gripper alone: commanded closed, stopped part-way by something held.

A parallel gripper that holds an object is commanded more closed than it is, and its finger
position stays still somewhere between fully closed (nothing held) and open. The same signal
removes a VLM's false positives: no contact is possible while the gripper is open or shut on
nothing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from switchvla.data.episode import EpisodeRecord
from switchvla.labeling.base import DEFAULT_ARMS, acting_arm, gripper_column
from switchvla.labeling.imputation import mode_filter


@dataclass(frozen=True)
class GripperHeuristic:
    closed_width: float = 0.003  # finger position (m) at or below which the gripper holds nothing
    open_width: float = 0.037  # at or above which it is open (0.04 m fully open)
    steady_tol: float = 0.001  # m per frame: the fingers are not moving
    steady_frames: int = 3  # the hold lasts at least this many frames
    command_margin: float = 0.002  # commanded this much more closed than measured: squeezing
    use_command: bool = True  # False where actions carry no gripper target

    def plausible(self, width: np.ndarray) -> np.ndarray:
        """Where contact is physically possible: neither open nor shut on nothing."""
        width = np.asarray(width, dtype=float)
        return (width > self.closed_width) & (width < self.open_width)

    def holding(self, width: np.ndarray, command: np.ndarray | None = None) -> np.ndarray:
        """(T,) bool: closed on something, steady for at least `steady_frames` frames."""
        width = np.asarray(width, dtype=float)
        mask = self.plausible(width)
        mask &= np.abs(np.diff(width, prepend=width[:1])) <= self.steady_tol
        if self.use_command and command is not None:
            mask &= np.asarray(command, dtype=float) < width - self.command_margin
        return _drop_short_runs(mask, self.steady_frames)


def _drop_short_runs(mask: np.ndarray, min_length: int) -> np.ndarray:
    out = mask.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start < min_length:
            out[start:stop] = False
    return out


@dataclass
class GripperLabeler:
    heuristic: GripperHeuristic = field(default_factory=GripperHeuristic)
    window: int = 1  # mode filter over the dense labels; 1 leaves them as they are
    arms: tuple[str, ...] = DEFAULT_ARMS
    name: str = "gripper"

    def label(self, episode: EpisodeRecord) -> np.ndarray:
        column = gripper_column(acting_arm(episode, self.arms), episode.state.shape[1], self.arms)
        held = self.heuristic.holding(episode.state[:, column], episode.action[:, column])
        return mode_filter(held.astype(np.int8), self.window)

    def cameras_for(self, arm: str | None) -> tuple[str, ...]:
        return ()

    def fingerprint(self) -> dict[str, Any]:
        return {"labeler": self.name, "window": self.window, "heuristic": asdict(self.heuristic)}
