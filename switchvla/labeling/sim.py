"""The simulator's contact labels, as recorded: the reference the other labelers are scored on."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from switchvla.data.episode import EpisodeRecord
from switchvla.labeling.base import ground_truth


@dataclass
class SimLabeler:
    name: str = "sim"

    def label(self, episode: EpisodeRecord) -> np.ndarray:
        return ground_truth(episode)

    def cameras_for(self, arm: str | None) -> tuple[str, ...]:
        return ()

    def fingerprint(self) -> dict[str, Any]:
        return {"labeler": self.name}
