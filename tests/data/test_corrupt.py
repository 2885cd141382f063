"""A truncated or corrupt file gives a DatasetError that names it."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from switchvla.data.errors import DatasetError
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

DATA = "data/chunk-000/file-001.parquet"
VIDEO = "videos/observation.images.right_wrist/chunk-000/file-001.mp4"


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pristine") / "ds"
    episodes = [synthetic_episode("lemon_to_plate", seed=s, length=20) for s in (0, 1)]
    return write_synthetic_dataset(root, episodes)


@pytest.fixture
def dataset(pristine, tmp_path) -> Path:
    root = tmp_path / "ds"
    shutil.copytree(pristine, root)
    return root


def truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def test_truncated_data_file(dataset):
    truncate(dataset / DATA)
    reader = DatasetReader(dataset)  # meta is intact
    with pytest.raises(DatasetError, match=DATA) as caught:
        reader.arrays  # noqa: B018
    assert caught.value.path == dataset / DATA
    with pytest.raises(DatasetError, match=DATA):
        reader.load_episode(1, cameras=())
    with pytest.raises(DatasetError, match=DATA):
        DatasetWriter(dataset)


def test_truncated_video(dataset):
    truncate(dataset / VIDEO, 0.6)
    reader = DatasetReader(dataset)
    reader.load_episode(1, cameras=("top",))  # other cameras still decode
    with pytest.raises(DatasetError, match=VIDEO):
        reader.load_episode(1)


def test_garbage_and_missing_video(dataset):
    (dataset / VIDEO).write_bytes(b"\x00" * 1000)
    with pytest.raises(DatasetError, match=VIDEO):
        DatasetReader(dataset).video(1, "right_wrist")
    (dataset / VIDEO).unlink()
    with pytest.raises(DatasetError, match=f"{VIDEO}: video file missing"):
        DatasetReader(dataset).video(1, "right_wrist")


@pytest.mark.parametrize(
    "name", ["meta/info.json", "meta/switchvla.json", "meta/episodes/chunk-000/file-000.parquet"]
)
def test_corrupt_meta_file(dataset, name):
    truncate(dataset / name)
    with pytest.raises(DatasetError, match=name):
        DatasetReader(dataset)


def test_truncated_tasks_and_missing_info(dataset):
    truncate(dataset / "meta/tasks.parquet")
    with pytest.raises(DatasetError, match=r"meta/tasks\.parquet"):
        DatasetReader(dataset)
    (dataset / "meta/info.json").unlink()
    with pytest.raises(DatasetError, match=r"meta/info\.json: file missing"):
        DatasetReader(dataset)
