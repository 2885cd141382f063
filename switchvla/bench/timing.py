"""Timing helpers shared by the benchmark suites."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def time_calls(fn: Callable[[], object], repeats: int, warmup: int = 3) -> np.ndarray:
    """Wall time (ms) of each of `repeats` calls of `fn`, after `warmup` untimed calls."""
    for _ in range(warmup):
        fn()
    samples = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        fn()
        samples[i] = (time.perf_counter() - start) * 1e3
    return samples


def summary(samples_ms: np.ndarray) -> dict[str, float]:
    return {
        "median_ms": float(np.median(samples_ms)),
        "p99_ms": float(np.percentile(samples_ms, 99)),
        "n": int(samples_ms.size),
    }
