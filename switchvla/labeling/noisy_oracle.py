"""A stand-in VLM: ground truth at the VLM's sample frames, each answer flipped at `flip_rate`.

Same sampling, imputation and mode filter as the VLM labeler, so experiments can ask how label
noise of a given rate propagates to training without calling a model. Flips are drawn from a
generator seeded by (seed, episode seed, task), so a run is reproducible.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from switchvla.data.episode import EpisodeRecord
from switchvla.labeling.base import ground_truth
from switchvla.labeling.imputation import densify, sample_frames


@dataclass
class NoisyOracleLabeler:
    flip_rate: float = 0.2
    sample_hz: float = 1 / 3
    window: int = 31
    seed: int = 0
    name: str = "noisy_oracle"

    def __post_init__(self) -> None:
        if not 0.0 <= self.flip_rate <= 1.0:
            raise ValueError(f"noisy_oracle flip_rate {self.flip_rate} must be in [0, 1]")

    def sparse_frames(self, episode: EpisodeRecord) -> np.ndarray:
        return sample_frames(episode.length, episode.fps, self.sample_hz)

    def label(self, episode: EpisodeRecord) -> np.ndarray:
        frames = self.sparse_frames(episode)
        rng = np.random.default_rng(
            [self.seed, int(episode.seed), zlib.crc32(episode.task.encode())]
        )
        flips = rng.random(len(frames)) < self.flip_rate
        answers = ground_truth(episode)[frames] ^ flips.astype(np.int8)
        return densify(frames, answers, episode.length, self.window)

    def cameras_for(self, arm: str | None) -> tuple[str, ...]:
        return ()

    def fingerprint(self) -> dict[str, Any]:
        return {
            "labeler": self.name,
            "flip_rate": self.flip_rate,
            "sample_hz": self.sample_hz,
            "window": self.window,
            "seed": self.seed,
        }
