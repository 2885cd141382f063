"""Per-feature statistics (min/max/mean/std/count, quantiles) as LeRobot's `meta/stats.json`
holds them.

Each episode's stats are computed once, when it is written, and stored with it; the dataset's
stats are aggregated from those (exactly, by pooled mean and variance), so refreshing the
metadata after an episode never re-reads earlier episodes' frames or videos.

Quantiles use LeRobot's levels and key names (`q01` ... `q99`: its QUANTILES normalisation
needs `q01`/`q99`); over episodes they are pooled as LeRobot pools them, a count-weighted mean
of the episodes' quantiles (an approximation: quantiles do not combine exactly).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

Stats = dict[str, list]
#: Frames per episode and camera that image stats look at (LeRobot samples too).
IMAGE_STATS_FRAMES = 32
#: Quantile levels LeRobot 0.6 writes, and their keys: 0.01 -> "q01".
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{round(q * 100):02d}" for q in QUANTILES)


def array_stats(values: np.ndarray) -> Stats:
    """Stats over frames of an (N,) or (N, D) array; per column, shape (D,) ((1,) for scalars)."""
    data = np.asarray(values, dtype=np.float64)
    data = data.reshape(len(data), -1)
    if len(data) == 0:
        raise ValueError("stats of an empty array")
    return {
        "min": data.min(axis=0).tolist(),
        "max": data.max(axis=0).tolist(),
        "mean": data.mean(axis=0).tolist(),
        "std": data.std(axis=0).tolist(),
        "count": [len(data)],
        **{
            key: np.quantile(data, level, axis=0).tolist()
            for key, level in zip(QUANTILE_KEYS, QUANTILES, strict=True)
        },
    }


def image_stats(frames: np.ndarray, max_frames: int = IMAGE_STATS_FRAMES) -> Stats:
    """Per-channel stats of (T, H, W, 3) uint8 frames scaled to [0, 1], shaped (3, 1, 1)."""
    picks = np.unique(
        np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int)
    )
    pixels = frames[picks].reshape(-1, frames.shape[-1]).astype(np.float64) / 255.0
    raw = array_stats(pixels)

    def shaped(values: list) -> list:
        return [[[v]] for v in values]

    return {
        "min": shaped(raw["min"]),
        "max": shaped(raw["max"]),
        "mean": shaped(raw["mean"]),
        "std": shaped(raw["std"]),
        "count": [len(picks)],
        **{key: shaped(raw[key]) for key in QUANTILE_KEYS},
    }


def aggregate_stats(per_episode: Iterable[Mapping[str, Stats]]) -> dict[str, Stats]:
    """Combine episodes' stats feature by feature: pooled mean and variance, overall min/max."""
    grouped: dict[str, list[Stats]] = {}
    for episode in per_episode:
        for feature, stats in episode.items():
            grouped.setdefault(feature, []).append(stats)
    return {feature: _pool(items) for feature, items in grouped.items()}


def _pool(items: list[Stats]) -> Stats:
    counts = np.array([s["count"][0] for s in items], dtype=np.float64)
    means = np.array([s["mean"] for s in items], dtype=np.float64)
    stds = np.array([s["std"] for s in items], dtype=np.float64)
    weights = (counts / counts.sum()).reshape((-1,) + (1,) * (means.ndim - 1))
    mean = (weights * means).sum(axis=0)
    variance = (weights * (stds**2 + (means - mean) ** 2)).sum(axis=0)
    pooled: Stats = {
        "min": np.min([s["min"] for s in items], axis=0).tolist(),
        "max": np.max([s["max"] for s in items], axis=0).tolist(),
        "mean": mean.tolist(),
        "std": np.sqrt(np.maximum(variance, 0.0)).tolist(),
        "count": [int(counts.sum())],
    }
    for key in QUANTILE_KEYS:  # only where every episode has it (older ones may not)
        if all(key in s for s in items):
            values = np.array([s[key] for s in items], dtype=np.float64)
            pooled[key] = (weights * values).sum(axis=0).tolist()
    return pooled


def keep_existing(new: Mapping[str, Stats], old: Mapping[str, Stats]) -> dict[str, Stats]:
    """`new`, plus the keys of `old` it lacks (quantiles another tool such as LeRobot's
    `recompute_stats` added, which the episodes' own stats cannot rebuild)."""
    merged = {feature: dict(stats) for feature, stats in new.items()}
    for feature, stats in old.items():
        if feature in merged and isinstance(stats, Mapping):
            for key, value in stats.items():
                merged[feature].setdefault(key, value)
    return merged
