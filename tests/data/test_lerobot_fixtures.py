"""Datasets real LeRobot 0.6.1 wrote (`interop/lerobot/make_fixtures.py`) read correctly.

`plain` packs four episodes into one data file and one AV1 video per camera; `deleted` is an
h264 dataset after LeRobot's `delete_episodes` (rows and segments moved, episodes renumbered);
`merged` joins two datasets. Each frame's values are a function of its source episode's seed
and frame index (the manifest lists them), so every row and every video frame is checked
against what LeRobot was given, not against what the reader returned before.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from switchvla.data.errors import DatasetError, SpecMismatchError
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.spec import DatasetSpec
from switchvla.data.stats import QUANTILE_KEYS
from switchvla.data.synthetic import ARMS, JOINT_NAMES, synthetic_episode

FIXTURES = Path(__file__).parent / "fixtures" / "lerobot-0.6.1"
MANIFEST = json.loads((FIXTURES / "manifest.json").read_text())
NAMES = ("plain", "deleted", "merged")
#: Largest error of a decoded grey level (AV1 at crf 30 and h264 both keep flat frames close).
LEVEL_TOLERANCE = 3.0


def image_level(seed: int, frame: int, camera_index: int) -> int:
    """The grey level `make_fixtures.py` gave the frame (its `image_level`)."""
    return 40 + 30 * (seed % 7) + 2 * frame + 10 * camera_index


def expected_state(seed: int, length: int, n_joints: int) -> np.ndarray:
    frames = np.arange(length, dtype=np.float32)[:, None]
    return seed + 0.01 * frames + 0.001 * np.arange(n_joints, dtype=np.float32)[None, :]


@pytest.mark.parametrize("name", NAMES)
def test_episodes_boundaries_and_tasks(name):
    reader = DatasetReader(FIXTURES / name)
    episodes = MANIFEST["episodes"][name]
    assert reader.num_episodes == len(episodes)
    lengths = [length for _, _, length in episodes]
    starts = np.cumsum([0, *lengths])
    np.testing.assert_array_equal(reader.episode_bounds, np.stack([starts[:-1], starts[1:]], 1))
    assert [e.instruction for e in reader.episodes] == [task for _, task, _ in episodes]
    assert [reader.tasks[e.task_index] for e in reader.episodes] == [t for _, t, _ in episodes]
    assert all(e.seed is None for e in reader.episodes)  # LeRobot records none: not invented
    assert not reader.has_project_meta and reader.spec.cameras == tuple(MANIFEST["cameras"])


@pytest.mark.parametrize("name", NAMES)
def test_every_frame_holds_what_lerobot_was_given(name):
    reader = DatasetReader(FIXTURES / name)
    arrays = reader.arrays
    n_joints = len(reader.spec.joint_names)
    for index, (seed, _, length) in enumerate(MANIFEST["episodes"][name]):
        start, stop = reader.episode_bounds[index]
        state = expected_state(seed, length, n_joints)
        np.testing.assert_allclose(arrays.state[start:stop], state, atol=1e-5)
        np.testing.assert_allclose(arrays.action[start:stop], state + 0.5, atol=1e-5)
        np.testing.assert_array_equal(arrays.frame_index[start:stop], np.arange(length))
        np.testing.assert_array_equal(arrays.episode_index[start:stop], index)
    assert arrays.contact_state is None and arrays.gripper_contact is None


@pytest.mark.parametrize("name", NAMES)
def test_every_video_frame_comes_from_its_own_segment(name):
    reader = DatasetReader(FIXTURES / name)
    codec = reader.info["features"]["observation.images.top"]["info"]["video.codec"]
    assert codec == MANIFEST["codec"][name]
    for index, (seed, _, length) in enumerate(MANIFEST["episodes"][name]):
        for k, camera in enumerate(MANIFEST["cameras"]):
            frames = reader.video(index, camera)
            assert frames.shape == (length, *MANIFEST["image_size"])
            levels = frames.reshape(length, -1).mean(axis=1)
            wanted = [image_level(seed, t, k) for t in range(length)]
            np.testing.assert_allclose(levels, wanted, atol=LEVEL_TOLERANCE)


def test_stats_carry_lerobots_quantiles():
    stats = json.loads((FIXTURES / "merged/meta/stats.json").read_text())
    assert set(QUANTILE_KEYS) <= set(stats["observation.state"])


def test_features_needing_the_projects_metadata_say_so():
    reader = DatasetReader(FIXTURES / "plain")
    with pytest.raises(DatasetError, match="home poses are recorded only there"):
        _ = reader.home_poses
    with pytest.raises(DatasetError, match=r"no column contact_state.*LeRobot wrote does not"):
        reader.load_episode(0)
    with pytest.raises(DatasetError, match="no column contact_state"):
        reader.require_columns(("contact_state",), "training")


# --- a project dataset after LeRobot's `delete_episodes` ------------------------------------------
PROJECT_EPISODES = (("lemon_to_plate", 0, 9), ("cookie", 2, 8), ("lemon_to_plate", 3, 6))


def project_spec() -> DatasetSpec:
    first = synthetic_episode(*PROJECT_EPISODES[0], image_size=(32, 32))
    return DatasetSpec.for_episode(first, JOINT_NAMES, arm_names=ARMS)


def test_a_project_dataset_lerobot_edited_reads_its_labels_and_images():
    reader = DatasetReader(FIXTURES / "project-deleted")
    assert reader.num_episodes == 3 and not reader.has_project_meta
    for index, (task, seed, length) in enumerate(PROJECT_EPISODES):
        original = synthetic_episode(task, seed, length, image_size=(32, 32))
        record = reader.load_episode(index)
        np.testing.assert_allclose(record.state, original.state, atol=1e-6)
        np.testing.assert_array_equal(record.contact_state, original.contact_state)
        error = np.abs(record.images["top"].astype(int) - original.images["top"]).max()
        assert error <= 16, f"episode {index}: decoded top camera off by {error}"


def test_a_project_dataset_lerobot_edited_reopens_and_resumes(tmp_path):
    root = shutil.copytree(FIXTURES / "project-deleted", tmp_path / "ds")
    with DatasetWriter(root, project_spec()) as writer:
        assert writer.num_episodes == 3
        assert not writer.has_episode(("lemon_to_plate", 0))  # seeds unknown: never matched
        index = writer.write_episode(synthetic_episode("coke", 4, 5, image_size=(32, 32)))
    assert index == 3
    reader = DatasetReader(root)
    assert reader.num_episodes == 4 and reader.has_project_meta
    np.testing.assert_array_equal(reader.episode_bounds[-1], [23, 28])
    assert reader.episodes[3].seed == 4 and reader.episodes[0].seed is None
    np.testing.assert_allclose(
        reader.load_episode(3).state, synthetic_episode("coke", 4, 5).state, atol=1e-6
    )
    stats = json.loads((root / "meta/stats.json").read_text())
    assert set(QUANTILE_KEYS) <= set(stats["action"])
    reader.load_episode(1)  # LeRobot's packing of the earlier episodes still reads


def test_appending_another_layout_to_a_lerobot_dataset_is_refused(tmp_path):
    root = shutil.copytree(FIXTURES / "plain", tmp_path / "ds")
    with pytest.raises(SpecMismatchError, match=r"cameras.*features"):
        DatasetWriter(root, project_spec())
