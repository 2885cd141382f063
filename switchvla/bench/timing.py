"""Timing helpers shared by the benchmark suites."""

from __future__ import annotations

import json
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


def print_result(result: dict, as_json: bool) -> None:
    """A suite's figures: JSON with --json, else one aligned line per key."""
    if as_json:
        print(json.dumps(result, indent=2))
        return
    width = max((len(key) for key in result), default=0)
    for key, value in result.items():
        print(f"{key:>{width}}: {value}")
