"""The decoded-frame cache: one file per dataset, built once, and several read as one array."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.data.lerobot_reader import DatasetReader
from switchvla.policies.common.images import resize_frames
from switchvla.training.frame_cache import StackedFrames, open_frame_cache, open_frame_caches
from tests.policy.helpers import TASKS_WS2, make_dataset


def test_stacked_frames_index_like_their_concatenation():
    rng = np.random.default_rng(0)
    parts = [rng.integers(0, 255, (n, 2, 4, 4, 3), dtype=np.uint8) for n in (5, 1, 7)]
    stacked, whole = StackedFrames(parts), np.concatenate(parts)
    assert stacked.shape == whole.shape and len(stacked) == 13
    index = np.array([12, 0, 5, 4, 6, 5])
    np.testing.assert_array_equal(stacked[index], whole[index])
    with pytest.raises(IndexError, match="out of range for 13"):
        stacked[np.array([13])]
    with pytest.raises(ValueError, match="do not stack"):
        StackedFrames([parts[0], parts[0][:, :1]])


def test_caches_of_two_datasets_hold_each_dataset_s_frames(dataset_dir, tmp_path):
    ws2 = make_dataset(tmp_path / "ws2", episodes_per_task=1, scene="workstation2", tasks=TASKS_WS2)
    readers = [DatasetReader(dataset_dir), DatasetReader(ws2)]
    cache = tmp_path / "cache"
    frames = open_frame_caches(readers, ["top"], 16, cache)
    assert (cache / "dataset0").is_dir() and (cache / "dataset1").is_dir()
    assert len(frames) == readers[0].num_frames + readers[1].num_frames
    first_of_ws2 = resize_frames(readers[1].video(0, "top"), 16)[0]
    np.testing.assert_array_equal(frames[np.array([readers[0].num_frames])][0, 0], first_of_ws2)
    # One dataset keeps the folder it always had: existing runs do not decode again.
    single = open_frame_caches(readers[:1], ["top"], 16, tmp_path / "one")
    np.testing.assert_array_equal(
        single, open_frame_cache(readers[0], ["top"], 16, tmp_path / "one", build=False)
    )
