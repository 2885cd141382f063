"""From sparse labelled frames to one label per frame, and the sliding-window mode filter.

Both steps follow the paper's appendix: 1-D nearest-neighbour imputation, then for each frame i
the mode of the labels in [i - K//2, i + K//2] (clipped at the episode's ends). Rules for the
cases the paper leaves open:
- a frame exactly between two labelled frames takes the earlier one's label;
- a tie in a window (only possible where the window is clipped at an end, since a full window
  holds 2*(K//2)+1 frames) keeps the frame's own label.
"""

from __future__ import annotations

import numpy as np


def sample_frames(length: int, fps: float, rate_hz: float) -> np.ndarray:
    """The frames a sparse labeler looks at: every round(fps / rate_hz) frames from frame 0."""
    if length < 1:
        raise ValueError(f"episode length {length} must be at least 1")
    if fps <= 0 or rate_hz <= 0:
        raise ValueError(f"fps ({fps}) and sample rate ({rate_hz} Hz) must be positive")
    step = max(1, int(round(fps / rate_hz)))
    return np.arange(0, length, step, dtype=np.int64)


def impute_nearest(frames: np.ndarray, labels: np.ndarray, length: int) -> np.ndarray:
    """(length,) int8: each frame gets the label of the nearest labelled frame (ties: earlier)."""
    frames = np.asarray(frames, dtype=np.int64)
    labels = np.asarray(labels)
    if frames.ndim != 1 or frames.shape != labels.shape or len(frames) == 0:
        raise ValueError(
            f"need one label per labelled frame and at least one: frames {frames.shape}, labels "
            f"{labels.shape}"
        )
    if np.any(np.diff(frames) <= 0):
        raise ValueError("labelled frames must be strictly increasing")
    if frames[0] < 0 or frames[-1] >= length:
        raise ValueError(f"labelled frames {frames[0]}..{frames[-1]} outside 0..{length - 1}")
    positions = np.arange(length)
    right = np.clip(np.searchsorted(frames, positions, side="left"), 0, len(frames) - 1)
    left = np.clip(right - 1, 0, len(frames) - 1)
    left_distance = np.abs(positions - frames[left])
    right_distance = np.abs(frames[right] - positions)
    nearest = np.where(right_distance < left_distance, right, left)
    return labels[nearest].astype(np.int8)


def mode_filter(labels: np.ndarray, window: int) -> np.ndarray:
    """(T,) int8: majority of the 0/1 labels in [i - window//2, i + window//2]; ties keep i's."""
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"labels must be 1-D, got shape {labels.shape}")
    if window < 1:
        raise ValueError(f"mode filter window {window} must be at least 1")
    if not np.isin(labels, (0, 1)).all():
        raise ValueError("mode filter labels must be 0 or 1")
    n, half = len(labels), window // 2
    ones = np.concatenate([[0], np.cumsum(labels, dtype=np.int64)])
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    count, size = ones[hi] - ones[lo], hi - lo
    out = np.where(2 * count > size, 1, 0)
    return np.where(2 * count == size, labels, out).astype(np.int8)


def densify(frames: np.ndarray, labels: np.ndarray, length: int, window: int) -> np.ndarray:
    """Sparse labels -> every frame: nearest-neighbour imputation, then the mode filter."""
    return mode_filter(impute_nearest(frames, labels, length), window)
