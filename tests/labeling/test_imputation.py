"""Nearest-neighbour imputation, the mode filter and sparse sampling, on their own."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from switchvla.labeling.imputation import densify, impute_nearest, mode_filter, sample_frames


def test_sampling_at_one_third_hz():
    assert sample_frames(100, fps=15, rate_hz=1 / 3).tolist() == [0, 45, 90]
    assert sample_frames(1, fps=15, rate_hz=1 / 3).tolist() == [0]
    assert sample_frames(5, fps=15, rate_hz=30).tolist() == [0, 1, 2, 3, 4]  # at most every frame
    with pytest.raises(ValueError):
        sample_frames(0, 15, 1 / 3)


def test_impute_nearest_with_ties_going_to_the_earlier_frame():
    out = impute_nearest(np.array([0, 4]), np.array([1, 0]), 7)
    assert out.tolist() == [1, 1, 1, 0, 0, 0, 0]  # frame 2 is equidistant: the earlier label
    assert out.dtype == np.int8


def test_impute_nearest_ends_and_single_label():
    assert impute_nearest(np.array([3]), np.array([1]), 6).tolist() == [1] * 6
    assert impute_nearest(np.array([2, 3]), np.array([0, 1]), 6).tolist() == [0, 0, 0, 1, 1, 1]


def test_impute_rejects_bad_input():
    with pytest.raises(ValueError, match="at least one"):
        impute_nearest(np.array([], dtype=int), np.array([]), 5)
    with pytest.raises(ValueError, match="increasing"):
        impute_nearest(np.array([3, 1]), np.array([0, 1]), 5)
    with pytest.raises(ValueError, match="outside"):
        impute_nearest(np.array([5]), np.array([1]), 5)
    with pytest.raises(ValueError, match="one label per"):
        impute_nearest(np.array([0, 1]), np.array([1]), 5)


def test_mode_filter_removes_isolated_outliers_and_keeps_steps():
    labels = np.array([0, 0, 1, 0, 0, 1, 1, 0, 1, 1, 1])
    assert mode_filter(labels, 3).tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]
    step = np.array([0] * 5 + [1] * 5)
    assert mode_filter(step, 5).tolist() == step.tolist()  # edges of long runs stay put
    assert mode_filter(labels, 1).tolist() == labels.tolist()  # K=1: identity


def test_mode_filter_window_is_i_minus_to_i_plus_half():
    # K=4 covers [i-2, i+2] (5 frames), like K=5.
    labels = np.array([1, 1, 0, 0, 1, 1, 1, 0, 0])
    assert mode_filter(labels, 4).tolist() == mode_filter(labels, 5).tolist()


def test_mode_filter_ties_at_the_ends_keep_the_frame_label():
    # At frame 0 the window [0, 1] holds one 1 and one 0: a tie, so frame 0 keeps its label.
    assert mode_filter(np.array([1, 0, 0, 0]), 3).tolist() == [1, 0, 0, 0]
    assert mode_filter(np.array([0, 1, 1, 1]), 3).tolist() == [0, 1, 1, 1]
    # A window wider than the episode: a clear majority wins everywhere, a tie keeps labels.
    assert mode_filter(np.array([1, 0, 1]), 99).tolist() == [1, 1, 1]
    assert mode_filter(np.array([1, 0]), 99).tolist() == [1, 0]


def test_mode_filter_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 1"):
        mode_filter(np.array([0, 1]), 0)
    with pytest.raises(ValueError, match="0 or 1"):
        mode_filter(np.array([0, 2]), 3)


def test_densify_is_imputation_then_filter():
    frames, labels = np.array([0, 10, 20, 30]), np.array([0, 1, 0, 0])
    out = densify(frames, labels, 40, window=1)
    assert out[:6].sum() == 0 and out[6:16].all() and out[16:].sum() == 0
    frames, labels = np.arange(0, 60, 10), np.array([0, 0, 0, 1, 0, 0])
    assert densify(frames, labels, 60, window=1)[26:36].all()  # 25 and 35: ties go earlier
    assert densify(frames, labels, 60, window=31).sum() == 0  # a lone sample is an outlier


@given(st.lists(st.integers(0, 1), min_size=1, max_size=60), st.integers(1, 25))
def test_mode_filter_properties(labels, window):
    labels = np.array(labels, dtype=np.int8)
    out = mode_filter(labels, window)
    assert out.shape == labels.shape and set(np.unique(out)) <= {0, 1}
    if labels.min() == labels.max():
        assert np.array_equal(out, labels)  # constant sequences are fixed points
    assert np.array_equal(mode_filter(1 - labels, window), 1 - out)  # symmetric in 0/1


@given(st.lists(st.booleans(), min_size=1, max_size=50), st.data())
def test_imputation_keeps_labelled_frames(mask, data):
    length = len(mask)
    frames = np.flatnonzero(mask)
    if len(frames) == 0:
        frames = np.array([0])
    labels = np.array(
        data.draw(st.lists(st.integers(0, 1), min_size=len(frames), max_size=len(frames)))
    )
    out = impute_nearest(frames, labels, length)
    np.testing.assert_array_equal(out[frames], labels)
