"""The sim, gripper and noisy-oracle labelers, and building labelers from configs."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.data.synthetic import synthetic_episode
from switchvla.labeling.base import LabelingError, gripper_column
from switchvla.labeling.gripper import GripperHeuristic, GripperLabeler
from switchvla.labeling.imputation import densify
from switchvla.labeling.noisy_oracle import NoisyOracleLabeler
from switchvla.labeling.registry import make_labeler
from switchvla.labeling.sim import SimLabeler


def test_sim_labeler_returns_the_recorded_ground_truth():
    episode = synthetic_episode(length=30)
    np.testing.assert_array_equal(SimLabeler().label(episode), episode.contact_state)
    episode.extras["contact_state_sim"] = 1 - episode.contact_state  # as read after relabeling
    np.testing.assert_array_equal(SimLabeler().label(episode), 1 - episode.contact_state)


def test_gripper_columns_of_the_dual_arm_layout():
    assert gripper_column("left", 16) == 14 and gripper_column("right", 16) == 15


@pytest.mark.parametrize("arm", ["left", "right"])
def test_gripper_labeler_finds_the_hold_of_the_acting_arm(arm):
    episode = synthetic_episode(length=60, arm=arm)
    labels = GripperLabeler().label(episode)
    assert labels.dtype == np.int8 and labels.shape == (60,)
    np.testing.assert_array_equal(labels, episode.contact_state)


def test_gripper_heuristic_needs_a_steady_part_closed_squeeze():
    heuristic = GripperHeuristic(steady_frames=3)
    width = np.array([0.04, 0.03, 0.02, 0.02, 0.02, 0.02, 0.0, 0.0, 0.0, 0.04])
    command = np.array([0.04, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04])
    held = heuristic.holding(width, command)
    assert held.tolist() == [False, False, False, True, True, True, False, False, False, False]
    # Same widths, but commanded open: nothing is squeezed.
    assert not heuristic.holding(width, np.full(10, 0.04)).any()
    # A hold of two frames is too short.
    assert not heuristic.holding(np.array([0.04, 0.02, 0.02, 0.04]), np.zeros(4)).any()


def test_gripper_labeler_requires_the_acting_arm():
    episode = synthetic_episode(length=30)
    episode.extras.pop("arm")
    with pytest.raises(LabelingError, match=r"extras\['arm'\]"):
        GripperLabeler().label(episode)


def test_noisy_oracle_without_flips_is_sampled_truth():
    episode = synthetic_episode(length=200, segment=(60, 160))
    oracle = NoisyOracleLabeler(flip_rate=0.0, window=1)
    frames = oracle.sparse_frames(episode)
    assert frames.tolist() == [0, 45, 90, 135, 180]
    expected = densify(frames, episode.contact_state[frames], 200, 1)
    np.testing.assert_array_equal(oracle.label(episode), expected)


def test_noisy_oracle_flips_at_its_rate_reproducibly():
    episode = synthetic_episode(length=4500, segment=(1500, 3000))  # 100 samples
    always = NoisyOracleLabeler(flip_rate=1.0, window=1)
    frames = always.sparse_frames(episode)
    np.testing.assert_array_equal(always.label(episode)[frames], 1 - episode.contact_state[frames])
    noisy = NoisyOracleLabeler(flip_rate=0.2, window=1, seed=7)
    flipped = (noisy.label(episode)[frames] != episode.contact_state[frames]).mean()
    assert 0.08 < flipped < 0.35
    np.testing.assert_array_equal(noisy.label(episode), noisy.label(episode))
    other = NoisyOracleLabeler(flip_rate=0.2, window=1, seed=8).label(episode)
    assert not np.array_equal(other, noisy.label(episode))
    with pytest.raises(ValueError, match="flip_rate"):
        NoisyOracleLabeler(flip_rate=1.5)


def test_registry_builds_from_configs_and_names_bad_settings(monkeypatch):
    oracle = make_labeler("noisy_oracle", overrides={"flip_rate": 0.1, "window": 5, "seed": None})
    assert (oracle.flip_rate, oracle.window) == (0.1, 5)
    gripper = make_labeler("gripper", arms=("a", "b"))
    assert gripper.arms == ("a", "b") and gripper.heuristic.open_width == 0.037
    with pytest.raises(ValueError, match=r"unknown labeler 'human'; valid: \['sim', 'gripper'"):
        make_labeler("human")
    with pytest.raises(ValueError, match=r"labeler sim: unknown settings \['window'\]"):
        make_labeler("sim", overrides={"window": 3})
    with pytest.raises(ValueError, match=r"unknown settings \['flip_rate'\]"):
        make_labeler("gripper", overrides={"flip_rate": 0.1})
    monkeypatch.setenv("OPENAI_API_KEY", "test")
    vlm = make_labeler("vlm", overrides={"window": 7})
    assert vlm.config.window == 7 and vlm.config.gripper.closed_width == 0.003
    assert vlm.cameras_for("left") == ("left_wrist",)
