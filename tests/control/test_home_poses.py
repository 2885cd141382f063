"""Home poses: the mean first action, saved atomically, and the path that advances to one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from control.home_poses import HomePoses, UnknownTaskError
from control.safety_filter_config import SafetyFilterConfig
from control.trajectory import PathLimits


@pytest.fixture(scope="module")
def limits(robot):
    return PathLimits.from_configs(robot, SafetyFilterConfig())


@pytest.fixture()
def poses(robot, limits):
    home = robot.home_command
    return HomePoses.from_episodes(
        {"pick lemon": [home + 0.1, home + 0.3], "open drawer": [home - 0.2]}, limits
    )


def test_home_pose_is_the_mean_first_action(poses, robot):
    np.testing.assert_allclose(poses["pick lemon"], robot.home_command + 0.2)
    np.testing.assert_allclose(poses["open drawer"], robot.home_command - 0.2)
    assert poses.tasks == ["open drawer", "pick lemon"]


def test_save_and_load_round_trip_atomically(poses, tmp_path, limits):
    path = tmp_path / "sub" / "home_poses.json"
    poses.save(path)
    assert sorted(p.name for p in path.parent.iterdir()) == ["home_poses.json"]  # no temp left
    loaded = HomePoses.load(path, limits)
    assert loaded.tasks == poses.tasks
    for task in poses.tasks:
        np.testing.assert_array_equal(loaded[task], poses[task])
    assert json.loads(path.read_text()).keys() == set(poses.tasks)


def test_unknown_task_names_the_known_ones(poses, robot):
    with pytest.raises(UnknownTaskError, match=r"'wipe table'.*\['open drawer', 'pick lemon'\]"):
        poses.advance_path(robot.home_command, "wipe table")
    with pytest.raises(KeyError):
        poses["wipe table"]


def test_advance_path_ends_at_the_home_pose_at_rest(poses, robot, limits):
    path = poses.advance_path(robot.home_command, "pick lemon")
    np.testing.assert_array_equal(path.targets[-1], poses["pick lemon"])
    np.testing.assert_allclose(path.velocities[-1], 0.0, atol=1e-12)
    assert np.all(np.abs(np.diff(path.positions, axis=0)) <= limits.velocity * limits.dt + 1e-9)


def test_bad_episodes_fail_early(limits):
    with pytest.raises(ValueError, match="at least one"):
        HomePoses.from_episodes({"task": []}, limits)
    with pytest.raises(ValueError, match="finite"):
        HomePoses({"task": np.array([np.nan, 0.0])})
