"""The hand-follow probe: an estimator that reads no joints cannot follow the hand through
them; one that does reports a finite fraction, with the frames it probed."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from experiments.hand_follow import FollowSettings, HandFollowProbe, main
from switchvla.config import load_config
from switchvla.data.union import DatasetUnion
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    ESTIMATOR_FILE,
    EstimatorCheckpoint,
)
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader
from switchvla.training.estimator import train
from switchvla.training.estimator_settings import EstimatorTraining
from switchvla.training.frame_cache import open_frame_caches

SETTINGS = EstimatorTraining(steps=2, batch_size=4, eval_every=2, hidden=16, keypoint_channels=4)
#: Synthetic joints put the hand anywhere: a wide radius keeps every resting frame.
WIDE = FollowSettings(radius=100.0, episode_stride=1)


def probe(out, dataset_dir):
    reader = PoseReader(EstimatorCheckpoint.load(out / ESTIMATOR_FILE))
    union = DatasetUnion.open([str(dataset_dir)])
    frames = open_frame_caches(union.readers, list(reader.config.cameras), 64, out / "cache")
    config = load_config(["scene=workstation1"])
    return HandFollowProbe(config, reader, WIDE).run(union, frames)


@pytest.mark.parametrize("joints", [True, False])
def test_the_estimate_follows_the_joints_only_where_the_estimator_reads_them(
    dataset_dir, tmp_path, joints
):
    train([str(dataset_dir)], tmp_path, replace(SETTINGS, joints=joints))
    report = probe(tmp_path, dataset_dir)
    assert report["frames"] > 0 and report["tcp_shift_median_cm"] > 0.5
    if joints:
        assert math.isfinite(report["follow_median"]) and report["follow_median"] != 0.0
        assert math.isfinite(report["yaw_follow_median"]) and report["yaw_follow_median"] != 0.0
    else:
        assert report["follow_median"] == report["follow_p25"] == report["follow_p75"] == 0.0
        assert report["yaw_follow_p25"] == report["yaw_follow_p75"] == 0.0
    assert 0.0 <= report["yaw_error_median_deg"] <= report["yaw_error_p90_deg"] <= 180.0
    bands = report["horizontal_error_by_tcp_distance"]
    assert sum(row["frames"] for row in bands.values()) <= report["frames"]


def test_bad_arguments_are_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(
            [
                "--scene",
                "workstation1",
                "--estimator",
                "x",
                "--dataset",
                "d",
                "--cache-dir",
                str(tmp_path),
                "--radius",
                "0",
            ]
        )
    assert refused.value.code == 2 and "--radius must be > 0" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"none\.pt: no such file"):
        main(
            [
                "--scene",
                "workstation1",
                "--estimator",
                str(tmp_path / "none.pt"),
                "--dataset",
                "d",
                "--cache-dir",
                str(tmp_path),
            ]
        )
