"""What every labeler shares: the interface, the acting arm and its gripper column."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from switchvla.data.episode import EpisodeRecord
from switchvla.errors import UserError

DEFAULT_ARMS = ("left", "right")


class LabelingError(UserError, RuntimeError):
    """Labels could not be produced (no usable answer, unreachable endpoint, bad episode)."""


class Labeler(Protocol):
    name: str

    def label(self, episode: EpisodeRecord) -> np.ndarray:
        """(T,) int8 contact labels, 1 where the acting gripper touches the task's target."""
        ...

    def cameras_for(self, arm: str | None) -> tuple[str, ...]:
        """The cameras `label` needs decoded (the CLI loads only those)."""
        ...

    def fingerprint(self) -> dict[str, Any]:
        """Name and parameters: stored with the labels, so a resumed run skips labelled episodes."""
        ...


def acting_arm(episode: EpisodeRecord, arms: tuple[str, ...] = DEFAULT_ARMS) -> str:
    arm = episode.extras.get("arm")
    if arm not in arms:
        raise LabelingError(
            f"episode {episode.task}/{episode.seed}: extras['arm'] is {arm!r}; valid: {list(arms)}"
        )
    return str(arm)


def gripper_column(arm: str, n_joints: int, arms: tuple[str, ...] = DEFAULT_ARMS) -> int:
    """State column of `arm`'s gripper: grippers are the last len(arms) columns, in arm order
    (14 left and 15 right in the 16-value dual-arm layout)."""
    return n_joints - len(arms) + arms.index(arm)


def ground_truth(episode: EpisodeRecord) -> np.ndarray:
    """The simulator's labels: kept in extras by the reader once labels were replaced."""
    truth = episode.extras.get("contact_state_sim", episode.contact_state)
    return np.asarray(truth, dtype=np.int8)
