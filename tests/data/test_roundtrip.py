"""Write synthetic episodes, read them back: arrays, images, meta as in LeRobot v3.0."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from switchvla.data.errors import DatasetError, SpecMismatchError
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.spec import DatasetSpec
from switchvla.data.synthetic import ARMS, CAMERAS, JOINT_NAMES, synthetic_episode


@pytest.fixture(scope="module")
def episodes():
    return [
        synthetic_episode("lemon_to_plate", seed=3, length=20, task_id="R1.1"),
        synthetic_episode("coke_to_plate", seed=5, length=24, arm="left", target="coke_bottle"),
    ]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, episodes) -> Path:
    root = tmp_path_factory.mktemp("roundtrip")
    spec = DatasetSpec.for_episode(episodes[0], JOINT_NAMES, arm_names=ARMS)
    with DatasetWriter(root, spec) as writer:
        assert [writer.write_episode(e) for e in episodes] == [0, 1]
        writer.write_home_poses({"lemon_to_plate": [0.1] * 16})
    return root


def test_episodes_read_back_equal(dataset, episodes):
    reader = DatasetReader(dataset)
    assert reader.num_episodes == 2 and reader.num_frames == 44 and len(reader) == 44
    for index, original in enumerate(episodes):
        record = reader.load_episode(index)
        assert (record.task, record.seed, record.instruction) == (
            original.task,
            original.seed,
            original.instruction,
        )
        np.testing.assert_array_equal(record.state, original.state)
        np.testing.assert_array_equal(record.action, original.action)
        np.testing.assert_array_equal(record.contact_state, original.contact_state)
        np.testing.assert_array_equal(record.phase, original.phase)
        np.testing.assert_array_equal(record.gripper_contact, original.gripper_contact)
        for name, poses in original.object_poses.items():
            np.testing.assert_array_equal(record.object_poses[name], poses)
        for camera in CAMERAS:
            decoded, source = record.images[camera], original.images[camera]
            assert decoded.shape == source.shape and decoded.dtype == np.uint8
            assert np.abs(decoded.astype(int) - source).mean() < 3.0  # lossy H.264
        assert record.extras["arm"] == original.extras["arm"]
        np.testing.assert_array_equal(record.extras["contact_state_sim"], original.contact_state)
        record.validate()


def test_fast_arrays_and_boundaries_without_video(dataset, episodes):
    reader = DatasetReader(dataset)
    arrays = reader.arrays
    np.testing.assert_array_equal(arrays.state, np.concatenate([e.state for e in episodes]))
    np.testing.assert_array_equal(
        arrays.contact_state, np.concatenate([e.contact_state for e in episodes])
    )
    assert arrays.state.dtype == np.float32 and arrays.contact_state.dtype == np.int8
    assert reader.episode_bounds.tolist() == [[0, 20], [20, 44]]
    assert reader.tasks == ["lemon to plate", "coke to plate"]
    assert reader.task_names == ["lemon_to_plate", "coke_to_plate"]
    assert arrays.task_index.tolist() == [0] * 20 + [1] * 24
    assert arrays.episode_index.tolist() == [0] * 20 + [1] * 24
    assert arrays.frame_index.tolist() == list(range(20)) + list(range(24))
    assert reader[25]["task"] == "coke to plate" and reader[25]["frame_index"] == 5
    assert reader.find_episode("coke_to_plate", 5) == 1
    np.testing.assert_array_equal(reader.home_poses["lemon_to_plate"], [0.1] * 16)


def test_info_json_is_lerobot_v3(dataset):
    info = json.loads((dataset / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 15
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, 44, 2)
    assert info["chunks_size"] == 1000 and info["splits"] == {"train": "0:2"}
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == (
        "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    )
    features = info["features"]
    for camera in CAMERAS:
        video = features[f"observation.images.{camera}"]
        assert video["dtype"] == "video" and video["shape"] == [32, 32, 3]
        assert video["info"]["video.codec"] == "h264"
        assert video["info"]["video.pix_fmt"] == "yuv420p"
    assert features["observation.state"] == {
        "dtype": "float32",
        "shape": [16],
        "names": list(JOINT_NAMES),
    }
    assert features["action"]["shape"] == [16]
    assert features["observation.object_poses"]["shape"] == [14]
    assert features["observation.object_poses"]["names"][:2] == ["lemon.x", "lemon.y"]
    assert features["gripper_contact"]["names"] == ["left", "right"]
    for name in ("contact_state", "phase", "timestamp", "frame_index", "episode_index", "index"):
        assert features[name]["shape"] == [1]
    assert features["task_index"]["dtype"] == "int64"
    for name in ("data/chunk-000/file-000.parquet", "data/chunk-000/file-001.parquet"):
        assert (dataset / name).is_file()
    for camera in CAMERAS:
        assert (dataset / f"videos/observation.images.{camera}/chunk-000/file-001.mp4").is_file()


def test_episodes_tasks_and_stats_meta(dataset, episodes):
    tasks = pd.read_parquet(dataset / "meta/tasks.parquet")
    assert tasks.index.name == "task"
    assert tasks["task_index"].to_dict() == {"lemon to plate": 0, "coke to plate": 1}
    meta = pq.read_table(dataset / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [m["episode_index"] for m in meta] == [0, 1]
    assert meta[1]["tasks"] == ["coke to plate"] and meta[1]["length"] == 24
    assert (meta[1]["dataset_from_index"], meta[1]["dataset_to_index"]) == (20, 44)
    assert (meta[1]["data/chunk_index"], meta[1]["data/file_index"]) == (0, 1)
    key = "videos/observation.images.top"
    assert meta[1][f"{key}/file_index"] == 1
    assert meta[1][f"{key}/from_timestamp"] == 0.0
    assert meta[1][f"{key}/to_timestamp"] == pytest.approx(24 / 15)
    assert (meta[1]["task_name"], meta[1]["seed"]) == ("coke_to_plate", 5)

    stats = json.loads((dataset / "meta/stats.json").read_text())
    state = np.concatenate([e.state for e in episodes]).astype(np.float64)
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(0), atol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["std"], state.std(0), atol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["min"], state.min(0), atol=1e-6)
    assert stats["observation.state"]["count"] == [44]
    assert np.array(stats["observation.images.top"]["mean"]).shape == (3, 1, 1)
    assert set(stats) >= {"action", "contact_state", "index", "observation.images.left_wrist"}


def test_rewriting_a_stored_episode_changes_nothing(dataset, episodes):
    with DatasetWriter(dataset) as writer:
        assert writer.has_episode(("coke_to_plate", 5))
        assert not writer.has_episode(("coke_to_plate", 6))
        assert writer.write_episode(episodes[1]) == 1
        assert writer.num_episodes == 2
    assert DatasetReader(dataset).num_frames == 44


def test_a_different_spec_or_unfitting_episode_is_refused(dataset, episodes, tmp_path):
    spec = DatasetSpec.for_episode(episodes[0], JOINT_NAMES, fps=30)
    with pytest.raises(ValueError, match=r"differing fields: fps: 15 in the dataset, 30 now \("):
        DatasetWriter(dataset, spec)
    with DatasetWriter(tmp_path / "new", DatasetSpec.for_episode(episodes[0], JOINT_NAMES)) as w:
        small = synthetic_episode("other", seed=1, length=20, image_size=(16, 16))
        with pytest.raises(ValueError, match=r"images\.left_wrist frames"):
            w.write_episode(small)
        assert w.num_episodes == 0
    with pytest.raises(ValueError, match="not a dataset yet"):
        DatasetWriter(tmp_path / "nothing")
    with pytest.raises(ValueError, match="image_size"):
        DatasetSpec.for_episode(episodes[0], JOINT_NAMES, image_size=(31, 32))


def test_a_recording_is_compared_key_by_key_and_unrecorded_keys_are_not(episodes, tmp_path):
    """Each differing key is named with both values; a key one side lacks (a dataset from
    before it was recorded) is not compared; a dataset without a recording keeps none."""
    first = DatasetSpec.for_episode(episodes[0], JOINT_NAMES)
    recorded = dataclasses.replace(first, recording={"sim.fps": 15, "cam.rpy": [0.0, 1.0]})
    with DatasetWriter(tmp_path / "new", recorded):
        pass
    other = dataclasses.replace(first, recording={"sim.fps": 15, "cam.rpy": [0.0, 2.0], "x": 1})
    with pytest.raises(SpecMismatchError, match=r"fields: cam\.rpy: \[0\.0, 1\.0\] in the dataset, "
                       r"\[0\.0, 2\.0\] now \(") as caught:  # fmt: skip
        DatasetWriter(tmp_path / "new", other)
    assert caught.value.differences == [("cam.rpy", [0.0, 1.0], [0.0, 2.0])]
    assert isinstance(caught.value, DatasetError)
    with DatasetWriter(tmp_path / "new", dataclasses.replace(other, recording={"x": 1})):
        pass  # nothing both record differs
    with DatasetWriter(tmp_path / "old", first):
        pass
    with DatasetWriter(tmp_path / "old", recorded) as writer:
        assert writer.spec.recording is None  # not claimed for episodes recorded before
    with pytest.raises(ValueError, match="recording invalid"):
        dataclasses.replace(first, recording={"x": float("nan")})


def test_only_one_writer_at_a_time(dataset):
    with DatasetWriter(dataset), pytest.raises(DatasetError, match="another DatasetWriter"):
        DatasetWriter(dataset)
