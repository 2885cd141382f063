"""Datasets in LeRobot's own v3.0 layout: several episodes per data and video file, located
through meta/episodes/, with or without the project's meta/switchvla.json."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from switchvla.data.errors import DatasetError
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.stats import QUANTILE_KEYS
from switchvla.data.synthetic import CAMERAS, synthetic_episode, write_synthetic_dataset
from switchvla.data.video_io import decode_video, encode_video

EPISODES = "meta/episodes/chunk-000/file-000.parquet"
PACKED_DATA = "data/chunk-000/file-000.parquet"
LENGTHS = (6, 8, 5)


def episodes_with_distinct_images():
    """Three short episodes whose images differ by a brightness step, so a frame read from
    the wrong segment of a shared video shows."""
    records = []
    for k, length in enumerate(LENGTHS):
        record = synthetic_episode("lemon_to_plate", seed=k, length=length, image_size=(16, 16))
        images = {
            c: np.clip(f.astype(int) + 60 * k, 0, 255).astype(np.uint8)
            for c, f in record.images.items()
        }
        records.append(dataclasses.replace(record, images=images))
    return records


def pack_into_one_file(root: Path) -> None:
    """Rewrite a one-episode-per-file dataset as LeRobot stores it: all rows in one data file,
    each camera's frames in one video file, meta/episodes/ pointing into both."""
    meta = pq.read_table(root / EPISODES).to_pylist()
    fps = json.loads((root / "meta/info.json").read_text())["fps"]
    data_files = sorted((root / "data").rglob("*.parquet"))
    tables = [pq.read_table(p).replace_schema_metadata(None) for p in data_files]
    for path in data_files:
        path.unlink()
    pq.write_table(pa.concat_tables(tables), root / PACKED_DATA)
    for camera in CAMERAS:
        folder = root / f"videos/observation.images.{camera}"
        files = sorted(folder.rglob("*.mp4"))
        frames = [
            decode_video(p, row["length"], (16, 16, 3)) for p, row in zip(files, meta, strict=True)
        ]
        for path in files:
            path.unlink()
        encode_video(np.concatenate(frames), folder / "chunk-000/file-000.mp4", fps)
    start = 0.0
    for row in meta:
        row["data/file_index"] = 0
        duration = row["length"] / fps
        for camera in CAMERAS:
            key = f"videos/observation.images.{camera}"
            row[f"{key}/file_index"] = 0
            row[f"{key}/from_timestamp"] = start
            row[f"{key}/to_timestamp"] = start + duration
        start += duration
    pq.write_table(pa.Table.from_pylist(meta), root / EPISODES)


@pytest.fixture(scope="module")
def records():
    return episodes_with_distinct_images()


@pytest.fixture(scope="module")
def packed(tmp_path_factory, records) -> Path:
    root = write_synthetic_dataset(tmp_path_factory.mktemp("packed") / "ds", records)
    pack_into_one_file(root)
    return root


@pytest.fixture
def copy(packed, tmp_path) -> Path:
    root = tmp_path / "ds"
    shutil.copytree(packed, root)
    return root


def test_three_episodes_in_one_file_read_rows_bounds_and_tasks(packed, records):
    assert len(list((packed / "data").rglob("*.parquet"))) == 1
    reader = DatasetReader(packed)
    assert reader.num_episodes == 3 and reader.num_frames == sum(LENGTHS)
    np.testing.assert_array_equal(reader.episode_bounds, [[0, 6], [6, 14], [14, 19]])
    assert reader.tasks == [records[0].instruction]
    np.testing.assert_array_equal(reader.arrays.state, np.concatenate([r.state for r in records]))
    np.testing.assert_array_equal(reader.arrays.episode_index, np.repeat([0, 1, 2], LENGTHS))
    for k, original in enumerate(records):
        record = reader.load_episode(k, cameras=())
        assert record.seed == original.seed
        np.testing.assert_array_equal(record.action, original.action)


def test_video_segments_of_a_shared_file_decode_to_their_episode(packed, records):
    reader = DatasetReader(packed)
    for k, original in enumerate(records):
        for camera in CAMERAS:
            frames = reader.video(k, camera)
            assert frames.shape == original.images[camera].shape
            # encoded twice (lossy, 16x16): a few levels off; a neighbour segment is 60 off
            assert np.abs(frames.astype(int) - original.images[camera]).mean() < 8.0


def test_episode_deleted_from_the_middle_reads_the_remaining_rows(copy, records):
    delete_middle_episode(copy)

    reader = DatasetReader(copy)
    kept = [records[0], records[2]]
    assert [e.seed for e in reader.episodes] == [0, 2]
    np.testing.assert_array_equal(reader.episode_bounds, [[0, 6], [6, 11]])
    np.testing.assert_array_equal(reader.arrays.action, np.concatenate([r.action for r in kept]))
    np.testing.assert_array_equal(reader.arrays.episode_index, np.repeat([0, 1], [6, 5]))
    frames = reader.video(1, "top")
    assert np.abs(frames.astype(int) - records[2].images["top"]).mean() < 8.0


def test_without_switchvla_json_frames_read_and_home_poses_or_views_fail_clearly(copy, records):
    (copy / "meta/switchvla.json").unlink()
    reader = DatasetReader(copy)
    assert reader.spec.cameras == CAMERAS and reader.spec.image_size == (16, 16)
    assert reader.num_episodes == 3 and reader.tasks == [records[0].instruction]
    np.testing.assert_array_equal(reader.arrays.state, np.concatenate([r.state for r in records]))
    assert reader.load_episode(2).images["top"].shape == records[2].images["top"].shape
    with pytest.raises(DatasetError, match=r"switchvla\.json: file missing: home poses"):
        reader.home_poses  # noqa: B018
    with pytest.raises(DatasetError, match=r"switchvla\.json: file missing: camera views"):
        reader.top_camera  # noqa: B018


def test_project_dataset_reads_as_before_with_its_metadata(tmp_path, records):
    root = write_synthetic_dataset(tmp_path / "ds", records)
    reader = DatasetReader(root)
    assert reader.has_project_meta and reader.home_poses == {}
    assert [loc.videos["top"].first_frame for loc in reader.locations] == [0, 0, 0]
    assert [loc.data_path.name for loc in reader.locations] == [
        "file-000.parquet",
        "file-001.parquet",
        "file-002.parquet",
    ]


def test_stats_carry_quantiles_and_a_rewrite_keeps_added_ones(tmp_path, records):
    root = write_synthetic_dataset(tmp_path / "ds", records[:2])
    stats = json.loads((root / "meta/stats.json").read_text())
    state = np.concatenate([r.state for r in records[:2]])
    for key in QUANTILE_KEYS:
        assert np.shape(stats["observation.state"][key]) == (state.shape[1],)
        assert np.shape(stats["observation.images.top"][key]) == (3, 1, 1)
    q = np.array(stats["observation.state"]["q01"]), np.array(stats["observation.state"]["q99"])
    assert np.all(q[0] >= state.min(0) - 1e-9) and np.all(q[1] <= state.max(0) + 1e-9)

    stats["action"]["q05"] = [7.0] * len(stats["action"]["mean"])  # as another tool adds
    (root / "meta/stats.json").write_text(json.dumps(stats))
    with DatasetWriter(root) as writer:
        writer.write_episode(records[2])
    rewritten = json.loads((root / "meta/stats.json").read_text())
    assert rewritten["action"]["q05"] == stats["action"]["q05"]
    assert set(QUANTILE_KEYS) <= set(rewritten["action"])
    assert rewritten["action"]["count"] == [sum(LENGTHS)]


def extra_episode():
    record = synthetic_episode("lemon_to_plate", seed=9, length=4, image_size=(16, 16))
    images = {
        c: np.clip(f.astype(int) + 200, 0, 255).astype(np.uint8) for c, f in record.images.items()
    }
    return dataclasses.replace(record, images=images, instruction="put the lemon back")


def delete_middle_episode(root: Path) -> None:
    data = pq.read_table(root / PACKED_DATA)
    pq.write_table(data.filter(pc.not_equal(data["episode_index"], 1)), root / PACKED_DATA)
    meta = [row for row in pq.read_table(root / EPISODES).to_pylist() if row["episode_index"] != 1]
    pq.write_table(pa.Table.from_pylist(meta), root / EPISODES)
    info = json.loads((root / "meta/info.json").read_text())
    info.update(total_episodes=2, total_frames=LENGTHS[0] + LENGTHS[2])
    (root / "meta/info.json").write_text(json.dumps(info))


def assert_reads(root: Path, old, new) -> None:
    reader = DatasetReader(root)
    everything = [*old, new]
    assert [e.seed for e in reader.episodes] == [r.seed for r in everything]
    assert [e.instruction for e in reader.episodes] == [r.instruction for r in everything]
    np.testing.assert_array_equal(
        reader.arrays.action, np.concatenate([r.action for r in everything])
    )
    for k, original in enumerate(everything):
        assert reader.tasks[reader.episodes[k].task_index] == original.instruction
        frames = reader.video(k, "top")
        assert frames.shape == original.images["top"].shape
        assert np.abs(frames.astype(int) - original.images["top"]).mean() < 8.0


@pytest.mark.parametrize("deleted", [False, True], ids=["packed", "after_deletion"])
def test_packed_dataset_reopens_and_appends_an_episode_of_its_own(copy, records, deleted):
    old = list(records)
    if deleted:
        delete_middle_episode(copy)
        old = [records[0], records[2]]
    packed_bytes = (copy / PACKED_DATA).read_bytes()
    new = extra_episode()
    with DatasetWriter(copy) as writer:
        assert writer.has_episode(("lemon_to_plate", 2))
        writer.write_episode(new)
    assert (copy / PACKED_DATA).read_bytes() == packed_bytes
    row = pq.read_table(copy / EPISODES).to_pylist()[-1]
    assert row["episode_index"] == 3 and row["data/file_index"] == 1
    assert row["videos/observation.images.top/file_index"] == 1
    assert row["videos/observation.images.top/from_timestamp"] == 0.0
    assert row["dataset_to_index"] - row["dataset_from_index"] == 4
    assert_reads(copy, old, new)
    with DatasetWriter(copy) as writer:  # reopening the mix of packed and own files
        assert writer.num_episodes == len(old) + 1 and writer.has_episode(("lemon_to_plate", 9))
    assert_reads(copy, old, new)


def test_resume_after_a_killed_append_removes_only_the_orphan_video(copy, records):
    orphan = copy / "videos/observation.images.top/chunk-000/file-001.mp4"
    shutil.copy(copy / "videos/observation.images.top/chunk-000/file-000.mp4", orphan)
    shared = sorted(copy.rglob("file-000.*"))
    with DatasetWriter(copy) as writer:
        assert writer.num_episodes == 3 and not orphan.exists()
        assert all(p.is_file() for p in shared)
        writer.write_episode(extra_episode())
    assert_reads(copy, list(records), extra_episode())
    with DatasetWriter(copy) as writer, pytest.raises(DatasetError, match="cannot be replaced"):
        writer.replace_columns(0, {"contact_state": np.zeros(LENGTHS[0], np.int8)})
