"""LeRobot itself opens what the writer writes (runs only where `lerobot` is installed)."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

lerobot_dataset = pytest.importorskip("lerobot.datasets.lerobot_dataset")


def test_lerobot_dataset_opens_metadata_and_frames(tmp_path):
    episodes = [synthetic_episode("lemon_to_plate", 0, 20), synthetic_episode("coke", 1, 24)]
    root = write_synthetic_dataset(tmp_path / "ds", episodes)
    dataset = lerobot_dataset.LeRobotDataset("local/switchvla-test", root=root)
    assert dataset.num_episodes == 2 and dataset.num_frames == 44
    assert dataset.meta.video_keys == [
        "observation.images.left_wrist",
        "observation.images.right_wrist",
        "observation.images.top",
    ]
    assert dataset.meta.episodes[1]["dataset_from_index"] == 20
    frame = dataset.hf_dataset[25]
    np.testing.assert_allclose(frame["observation.state"].numpy(), episodes[1].state[5])
    assert int(frame["task_index"]) == 1 and int(frame["frame_index"]) == 5
    assert dataset.meta.tasks.loc["coke"].task_index == 1

    from lerobot.datasets.video_utils import get_video_info

    path = root / dataset.meta.get_video_file_path(1, "observation.images.top")
    info = get_video_info(path)
    assert {k: v for k, v in info.items() if k in ("video.codec", "video.fps")} == {
        "video.codec": "h264",
        "video.fps": 15,
    }
