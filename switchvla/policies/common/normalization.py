"""Mean/std normalisation of states, actions and object poses, computed on the training split.

The network sees (x - mean) / std; the stats travel in the checkpoint so inference undoes
exactly what training did. A floor on std keeps dimensions that barely move in the data (an
idle gripper) from turning sensor noise into huge inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Smallest std used (joint radians / gripper metres); below it a dimension is "still".
STD_FLOOR = 1e-2


@dataclass(frozen=True)
class NormStats:
    mean: np.ndarray  # (D,)
    std: np.ndarray  # (D,), floored

    @staticmethod
    def fit(values: np.ndarray, floor: float | np.ndarray = STD_FLOOR) -> NormStats:
        data = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
        if len(data) == 0:
            raise ValueError("normalisation stats of an empty array")
        return NormStats(data.mean(axis=0), np.maximum(data.std(axis=0), floor))

    def normalize(self, values: np.ndarray) -> np.ndarray:
        return ((np.asarray(values, dtype=np.float64) - self.mean) / self.std).astype(np.float32)

    def denormalize(self, values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=np.float64) * self.std + self.mean

    def to_dict(self) -> dict[str, list[float]]:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> NormStats:
        mean, std = np.asarray(raw["mean"], float), np.asarray(raw["std"], float)
        if mean.shape != std.shape or mean.ndim != 1:
            raise ValueError(f"stats mean {mean.shape} and std {std.shape} must be equal 1-D")
        if not (np.all(np.isfinite(mean)) and np.all(std > 0)):
            raise ValueError("stats need finite means and positive stds")
        return NormStats(mean, std)
