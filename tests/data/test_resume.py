"""A killed collection resumes without duplicates or corrupt files."""

from __future__ import annotations

import json
import shutil

import numpy as np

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
