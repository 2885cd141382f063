"""The cosine decay both trainers use (the policy's `train.lr_schedule=cosine`, the estimator's)."""

from __future__ import annotations

import math


def cosine_decay(high: float, low: float, progress: float) -> float:
    """`high` at progress 0 down to `low` at 1 (progress clipped to [0, 1]) on a half cosine."""
    progress = min(1.0, max(0.0, progress))
    return low + 0.5 * (high - low) * (1.0 + math.cos(math.pi * progress))
