"""ACT temporal ensembling: weights exp(-m i) with i = 0 the oldest, overlap and expiry."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.policies.common.ensembling import TemporalEnsembler, ensemble_weights


def test_weights_favour_the_oldest_prediction_and_sum_to_one():
    weights = ensemble_weights(4, m=0.5)
    expected = np.exp(-0.5 * np.arange(4))
    np.testing.assert_allclose(weights, expected / expected.sum())
    assert weights[0] > weights[-1]
    np.testing.assert_allclose(ensemble_weights(3, m=0.0), np.full(3, 1 / 3))


def test_action_blends_the_chunks_that_cover_the_step():
    ensembler = TemporalEnsembler(horizon=3, m=0.5)
    ensembler.add(0, np.full((5, 2), 0.0))  # only its first 3 rows are kept
    ensembler.add(1, np.full((5, 2), 10.0))
    np.testing.assert_allclose(ensembler.action(0), [0.0, 0.0])
    w = ensemble_weights(2, 0.5)
    np.testing.assert_allclose(ensembler.action(1), [w[1] * 10.0] * 2)
    np.testing.assert_allclose(ensembler.action(2), [w[1] * 10.0] * 2)
    np.testing.assert_allclose(ensembler.action(3), [10.0, 10.0])  # chunk 0 covered 0..2
    assert len(ensembler) == 1


def test_rows_of_a_chunk_follow_the_step():
    ensembler = TemporalEnsembler(horizon=4, m=0.0)
    chunk = np.arange(8, dtype=float)[:, None]
    ensembler.add(2, chunk)
    assert [float(ensembler.action(s)[0]) for s in (2, 3, 4, 5)] == [0.0, 1.0, 2.0, 3.0]
    assert float(ensembler.action(9)[0]) == 3.0  # past the horizon: hold the last action


def test_errors():
    ensembler = TemporalEnsembler(horizon=2)
    with pytest.raises(RuntimeError, match="no chunk"):
        ensembler.action(0)
    ensembler.add(3, np.zeros((2, 1)))
    with pytest.raises(ValueError, match="after one for step 3"):
        ensembler.add(2, np.zeros((2, 1)))


def test_latest_dimensions_follow_the_newest_chunk_and_the_rest_blend():
    """A gripper that the newest chunk closes closes now, not by a ramp over the horizon."""
    ensembler = TemporalEnsembler(horizon=4, m=0.0, latest=[1])
    ensembler.add(0, np.array([[0.0, 0.04]] * 4))  # planned: joint 0, gripper open
    ensembler.add(1, np.array([[2.0, 0.0]] * 4))  # re-planned on arrival: close
    np.testing.assert_allclose(ensembler.action(1), [1.0, 0.0])
    blended = TemporalEnsembler(horizon=4, m=0.0)
    blended.add(0, np.array([[0.0, 0.04]] * 4))
    blended.add(1, np.array([[2.0, 0.0]] * 4))
    np.testing.assert_allclose(blended.action(1), [1.0, 0.02])
