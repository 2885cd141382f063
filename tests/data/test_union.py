"""Several datasets read as one: numbering, tasks per scene, and the errors of a bad mix."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset
from switchvla.data.union import DatasetUnion, dataset_roots
from tests.data.test_resume import PANDA
from tests.policy.helpers import TASKS, TASKS_WS2, TOP_CAMERA, WRIST_CAMERA, make_dataset


@pytest.fixture(scope="module")
def two_scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("union")
    ws1 = make_dataset(root / "ws1", episodes_per_task=1, length=12, size=16)
    ws2 = make_dataset(
        root / "ws2", episodes_per_task=2, length=10, size=16, scene="workstation2", tasks=TASKS_WS2
    )
    return ws1, ws2


def test_episodes_frames_and_tasks_are_numbered_dataset_after_dataset(two_scenes):
    ws1, ws2 = two_scenes
    union = DatasetUnion.open([ws1, ws2])
    first, second = DatasetReader(ws1), DatasetReader(ws2)
    assert union.scenes == ["workstation1", "workstation2"]
    assert union.spec.scene == "workstation1+workstation2"
    assert union.num_episodes == 4 + 8 and union.num_frames == 4 * 12 + 8 * 10
    assert union.task_names == [t[0] for t in TASKS] + [t[0] for t in TASKS_WS2]
    assert union.task_scenes == ["workstation1"] * 4 + ["workstation2"] * 4
    bounds = union.episode_bounds
    assert bounds[0, 0] == 0 and np.all(bounds[1:, 0] == bounds[:-1, 1])
    assert bounds[-1, 1] == union.num_frames
    arrays = union.arrays
    np.testing.assert_array_equal(arrays.state[: first.num_frames], first.arrays.state)
    np.testing.assert_array_equal(arrays.state[first.num_frames :], second.arrays.state)
    for episode in union.episodes:  # every frame carries its episode's union numbers
        a, b = episode.from_index, episode.to_index
        assert np.all(arrays.episode_index[a:b] == episode.index)
        assert np.all(arrays.task_index[a:b] == episode.task_index)
        assert union.task_names[episode.task_index] == episode.task
        assert union.tasks[episode.task_index] == episode.instruction


def test_one_dataset_reads_as_itself(two_scenes):
    ws1, _ = two_scenes
    union, reader = DatasetUnion.open(ws1), DatasetReader(ws1)
    assert union.task_names == reader.task_names and union.tasks == reader.tasks
    assert union.spec == reader.spec
    np.testing.assert_array_equal(union.episode_bounds, reader.episode_bounds)
    np.testing.assert_array_equal(union.arrays.task_index, reader.arrays.task_index)


def test_the_same_task_in_two_collections_of_a_scene_is_one_task(two_scenes, tmp_path):
    ws1, _ = two_scenes
    again = make_dataset(tmp_path / "ws1-again", episodes_per_task=1, length=12, size=16)
    union = DatasetUnion.open([ws1, again])
    assert union.task_names == [t[0] for t in TASKS] and union.scenes == ["workstation1"]
    assert union.num_episodes == 8
    assert [e.task_index for e in union.episodes[4:]] == [e.task_index for e in union.episodes[:4]]


def test_a_task_told_two_ways_is_refused(two_scenes, tmp_path):
    ws1, _ = two_scenes
    other = write_synthetic_dataset(
        tmp_path / "other",
        [synthetic_episode("lemon_to_plate", instruction="grab the lemon", image_size=(16, 16))],
        wrist_camera=WRIST_CAMERA,
    )
    with pytest.raises(ValueError, match="task 'lemon_to_plate' is 'grab the lemon'"):
        DatasetUnion.open([ws1, other])


def test_datasets_of_another_rate_or_image_size_are_refused(two_scenes, tmp_path):
    ws1, _ = two_scenes
    fast = write_synthetic_dataset(
        tmp_path / "fast",
        [replace(synthetic_episode("x", fps=30.0, image_size=(16, 16)), scene="workstation2")],
    )
    with pytest.raises(ValueError, match="fps 30"):
        DatasetUnion.open([ws1, fast])
    big = write_synthetic_dataset(
        tmp_path / "big",
        [replace(synthetic_episode("x", image_size=(32, 32)), scene="workstation2")],
    )
    with pytest.raises(ValueError, match=r"image_size \(32, 32\)"):
        DatasetUnion.open([ws1, big])


def test_datasets_rendered_from_another_wrist_mount_are_refused(two_scenes, tmp_path):
    ws1, _ = two_scenes
    mount = {**WRIST_CAMERA, "fovy": 60.0}
    other = make_dataset(
        tmp_path / "other", episodes_per_task=1, length=12, size=16, wrist_camera=mount
    )
    assert DatasetReader(other).spec.wrist_camera == mount
    with pytest.raises(ValueError, match=r"wrist_camera .*'fovy': 60.0"):
        DatasetUnion.open([ws1, other])


def test_datasets_of_another_robot_are_refused_and_an_unrecorded_one_claims_none(
    two_scenes, tmp_path
):
    ws1, _ = two_scenes
    small = {"episodes_per_task": 1, "length": 12, "size": 16}
    panda = make_dataset(tmp_path / "panda", **small, robot=PANDA.to_dict())
    again = make_dataset(tmp_path / "again", **small, robot=PANDA.to_dict())
    assert DatasetUnion.open([panda, again]).spec.identity == PANDA
    assert DatasetUnion.open([ws1, panda]).spec.robot is None  # ws1 records no robot
    moved = replace(
        PANDA, mounts=(replace(PANDA.mounts[0], base_rpy=(0.0, 0.0, 0.1)),) + PANDA.mounts[1:]
    )
    other = make_dataset(tmp_path / "moved", **small, robot=moved.to_dict())
    with pytest.raises(
        ValueError, match=r"recorded on another robot .*\(mounts\.left\.base_rpy differ\)"
    ):
        DatasetUnion.open([panda, other])


def test_each_scene_keeps_its_top_camera_and_one_scene_has_one(two_scenes, tmp_path):
    ws1, ws2 = two_scenes
    union = DatasetUnion.open([ws1, ws2])
    assert union.top_cameras == {"workstation1": TOP_CAMERA, "workstation2": TOP_CAMERA}
    wide = {**TOP_CAMERA, "fovy": 58.0}
    other_ws2 = make_dataset(
        tmp_path / "ws2-wide", episodes_per_task=1, length=10, size=16,
        scene="workstation2", tasks=TASKS_WS2, top_camera=wide,
    )  # fmt: skip
    assert DatasetUnion.open([ws1, other_ws2]).top_cameras["workstation2"] == wide
    with pytest.raises(ValueError, match=r"top_camera .*'fovy': 58.0.*each scene's view"):
        DatasetUnion.open([ws2, other_ws2])


def test_dataset_list_errors(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        dataset_roots([])
    with pytest.raises(ValueError, match="listed twice"):
        dataset_roots([tmp_path / "a", tmp_path / "b" / ".." / "a"])
    assert dataset_roots(str(tmp_path)) == [tmp_path]
