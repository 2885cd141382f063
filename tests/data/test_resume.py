"""A killed collection resumes without duplicates or corrupt files."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from robots.identity import MountIdentity, RobotIdentity
from switchvla.data.errors import SpecMismatchError
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.spec import DatasetSpec
from switchvla.data.synthetic import JOINT_NAMES, synthetic_episode

JOBS = [("lemon_to_plate", 0), ("coke_to_plate", 1), ("lemon_to_plate", 2), ("coke_to_plate", 3)]


def episode(task: str, seed: int):
    return synthetic_episode(task, seed=seed, length=20 + seed)


def test_resume_after_a_kill_between_data_and_meta(tmp_path):
    root = tmp_path / "ds"
    spec = DatasetSpec.for_episode(episode(*JOBS[0]), JOINT_NAMES)
    with DatasetWriter(root, spec) as writer:
        writer.write_episode(episode(*JOBS[0]))
        writer.write_episode(episode(*JOBS[1]))
    stale_meta = tmp_path / "meta-after-2"
    shutil.copytree(root / "meta", stale_meta)
    with DatasetWriter(root) as writer:
        writer.write_episode(episode(*JOBS[2]))
    # The kill: episode 2's data file landed but meta/ was not refreshed; episode 3 got as far
    # as one video; a staging file was left behind.
    shutil.rmtree(root / "meta")
    shutil.copytree(stale_meta, root / "meta")
    orphan = root / "videos/observation.images.top/chunk-000/file-003.mp4"
    shutil.copy(root / "videos/observation.images.top/chunk-000/file-000.mp4", orphan)
    (root / ".tmp").mkdir(exist_ok=True)
    (root / ".tmp/file-003.x7f3.parquet").write_bytes(b"PAR1 half written")
    stray = root / "data/chunk-000/.file-003.k2j1.parquet"  # a temp file of another tool
    stray.write_bytes(b"PAR1 half written")

    stale = DatasetReader(root)  # what a trainer sees before anyone resumes: consistent
    assert stale.num_episodes == 2 and len(stale.arrays) == 41

    with DatasetWriter(root) as writer:
        assert not orphan.exists() and not stray.exists()
        assert not any((root / ".tmp").iterdir())
        assert [writer.has_episode(job) for job in JOBS] == [True, True, True, False]
        for job in JOBS:  # the collector re-runs its whole job list
            if not writer.has_episode(job):
                assert writer.write_episode(episode(*job)) == 3
            else:
                writer.write_episode(episode(*job))  # even a blind re-write is a no-op
        assert writer.num_episodes == 4

    reader = DatasetReader(root)
    keys = [(e.task, e.seed) for e in reader.episodes]
    assert keys == JOBS
    assert reader.episode_bounds.tolist() == [[0, 20], [20, 41], [41, 63], [63, 86]]
    np.testing.assert_array_equal(reader.arrays.frame_index[63:], np.arange(23))
    info = json.loads((root / "meta/info.json").read_text())
    assert (info["total_episodes"], info["total_frames"]) == (4, 86)
    assert sorted(p.name for p in (root / "data/chunk-000").iterdir()) == [
        f"file-{i:03d}.parquet" for i in range(4)
    ]
    reader.load_episode(3)  # its videos decode


def test_a_data_file_without_its_successors_meta_is_picked_up_by_reopening(tmp_path):
    root = tmp_path / "ds"
    spec = DatasetSpec.for_episode(episode(*JOBS[0]), JOINT_NAMES)
    with DatasetWriter(root, spec) as writer:
        writer.write_episode(episode(*JOBS[0]))
    (root / "meta/info.json").unlink()  # killed before the very first meta refresh finished
    with DatasetWriter(root) as writer:
        assert writer.has_episode(JOBS[0]) and writer.num_episodes == 1
    assert DatasetReader(root).num_episodes == 1


# --- the robot a dataset was recorded on ----------------------------------------------------

#: The dual Panda's identity as `configs/robot/dual_panda.yaml` gives it (no URDF is loaded).
PANDA = RobotIdentity(
    name="dual_panda",
    joint_names=JOINT_NAMES,
    mounts=(
        MountIdentity("left", (0.0, 0.3, 0.0), (0.0, 0.0, 0.0)),
        MountIdentity("right", (0.0, -0.3, 0.0), (0.0, 0.0, 0.0)),
    ),
    gripper_joint="panda_finger_joint1",
    gripper_units="m",
)
XARM_NAMES = tuple(
    [f"{arm}/joint{i}" for arm in ("left", "right") for i in range(1, 8)]
    + [f"{arm}/panda_finger_joint1" for arm in ("left", "right")]
)


def identified_spec(identity: RobotIdentity = PANDA) -> DatasetSpec:
    return DatasetSpec.for_episode(
        episode(*JOBS[0]),
        identity.joint_names,
        robot_type=identity.name,
        robot=identity.to_dict(),
    )


def test_the_robot_identity_travels_with_the_dataset_and_resumes_only_on_that_robot(tmp_path):
    root = tmp_path / "ds"
    with DatasetWriter(root, identified_spec()) as writer:
        writer.write_episode(episode(*JOBS[0]))
    reader = DatasetReader(root)
    assert reader.spec.identity == PANDA
    info = json.loads((root / "meta/info.json").read_text())
    assert info["robot_type"] == "dual_panda"  # LeRobot's field stays the robot's name
    with DatasetWriter(root, identified_spec()) as writer:  # the same robot resumes
        writer.write_episode(episode(*JOBS[1]))

    moved = dataclasses.replace(
        PANDA, mounts=(MountIdentity("left", (0.0, 0.35, 0.0), (0.0, 0.0, 0.0)), PANDA.mounts[1])
    )
    with pytest.raises(SpecMismatchError) as caught:
        DatasetWriter(root, identified_spec(moved))
    assert caught.value.differences == [
        ("robot.mounts.left.base_xyz", [0.0, 0.3, 0.0], [0.0, 0.35, 0.0])
    ]
    assert "\n" not in str(caught.value)

    xarm = dataclasses.replace(PANDA, name="dual_xarm7", joint_names=XARM_NAMES)
    named = r"joint_names: \('left/panda_joint1', .*robot_type: 'dual_panda' in the dataset, "
    with pytest.raises(SpecMismatchError, match=named + "'dual_xarm7' now") as caught:
        DatasetWriter(root, identified_spec(xarm))
    assert [name for name, _, _ in caught.value.differences] == ["joint_names", "robot_type"]
    assert DatasetReader(root).num_episodes == 2


def test_a_dataset_recorded_before_identities_reads_and_resumes_without_one(tmp_path):
    root = tmp_path / "old"
    with DatasetWriter(root, DatasetSpec.for_episode(episode(*JOBS[0]), JOINT_NAMES)) as writer:
        writer.write_episode(episode(*JOBS[0]))
    sidecar = json.loads((root / "meta/switchvla.json").read_text())
    del sidecar["spec"]["robot"]  # the sidecar as written before the field existed
    (root / "meta/switchvla.json").write_text(json.dumps(sidecar))
    assert DatasetReader(root).spec.robot is None  # not recorded, not invented
    with DatasetWriter(root, identified_spec()) as writer:
        assert writer.spec.robot is None  # not claimed for the episodes recorded before
        writer.write_episode(episode(*JOBS[1]))


def test_an_identity_that_contradicts_the_layout_is_refused():
    xarm = dataclasses.replace(PANDA, name="dual_xarm7", joint_names=XARM_NAMES)
    with pytest.raises(ValueError, match="robot 'dual_xarm7' but robot_type 'dual_panda'"):
        DatasetSpec.for_episode(episode(*JOBS[0]), XARM_NAMES, robot=xarm.to_dict())
    with pytest.raises(ValueError, match=r"robot joint_names .* differ from joint_names"):
        DatasetSpec.for_episode(
            episode(*JOBS[0]), XARM_NAMES, robot_type="dual_panda", robot=PANDA.to_dict()
        )
    with pytest.raises(ValueError, match="dataset spec robot invalid"):
        DatasetSpec.for_episode(episode(*JOBS[0]), JOINT_NAMES, robot={"name": "dual_panda"})
