"""Closed-loop rollouts recorded as a dataset: every frame holds the rendered cameras, the
joints, the executed command and the simulator's poses; a re-run resumes; the pose estimator
trains on them beside demonstrations, the policy trainer refuses them."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.rollouts import ROLLOUT_SOURCE, jobs_of, main
from switchvla.data.union import DatasetUnion
from switchvla.eval.scenario import Scenario

SCENARIO = "name: lemon\ntasks: [lemon_to_plate]\nswitches: []\n"
#: A short trial: the judge gives the first stage 1.5 s.
SHORT = "criteria.stage_timeout_s=1.5"


@pytest.fixture(scope="module")
def rollouts(tmp_path_factory):
    root = tmp_path_factory.mktemp("rollouts")
    (root / "lemon.yaml").write_text(SCENARIO)
    out = root / "data"
    scenario = str(root / "lemon.yaml")
    argv = ["--scene", "workstation1", "--policy", "scripted", "--scenario", scenario]
    assert main([*argv, "--trials", "2", "--out", str(out), SHORT]) == 0
    return out, argv


def test_every_frame_pairs_the_cameras_and_joints_with_the_true_poses(rollouts):
    out, _ = rollouts
    union = DatasetUnion.open([str(out)])
    assert union.num_episodes == 2
    assert sorted(e.seed for e in union.episodes) == [5000, 5001]  # away from eval's 1000+
    for episode in union.episodes:
        assert episode.extras["source"] == ROLLOUT_SOURCE
        assert episode.extras["scenario"] == "lemon" and episode.length > 10
    assert set(union.spec.cameras) == {"top", "left_wrist", "right_wrist"}
    poses = union.arrays.object_poses
    assert poses is not None and np.all(np.isfinite(poses))
    assert union.arrays.state.shape == union.arrays.action.shape


def test_a_rerun_records_nothing_more(rollouts, capsys):
    out, argv = rollouts
    assert main([*argv, "--trials", "2", "--out", str(out), SHORT]) == 0
    assert "nothing to record" in capsys.readouterr().out
    assert DatasetUnion.open([str(out)]).num_episodes == 2


def test_the_policy_trainer_refuses_rollouts(rollouts, tmp_path):
    from switchvla.config import load_config
    from switchvla.policies.switchvla.configuration_switchvla import make_config
    from switchvla.training.batches import TrainingData
    from switchvla.training.trainer import compose_config, path_limits

    out, _ = rollouts
    load_config(["scene=workstation1"])
    limits = path_limits(compose_config(["scene=workstation1"]))
    config = make_config("tiny", observation="state", object_names=["lemon", "plate"])
    with pytest.raises(ValueError, match="2 closed-loop rollouts"):
        TrainingData(out, config, limits, p_cur=0.5, cache_dir=tmp_path / "c")


def test_the_pose_estimator_trains_on_rollouts(rollouts, tmp_path):
    from switchvla.training.estimator import train
    from switchvla.training.estimator_settings import EstimatorTraining

    out, _ = rollouts
    settings = EstimatorTraining(steps=1, batch_size=4, eval_every=1, hidden=8, keypoint_channels=2)
    final = train([str(out)], tmp_path / "est", settings)
    assert final.step == 1 and "lemon" in final.report["objects"]


def test_rollout_seeds_give_every_trial_its_own_layout():
    suite = [Scenario(f"s{i}", ("lemon_to_plate",), ()) for i in range(3)]
    seeds = [seed for _, seed in jobs_of(suite, 2, 5000)]
    assert sorted(seeds) == list(range(5000, 5006))


def test_bad_arguments_are_refused(tmp_path, capsys):
    for argv, message in (
        (["--scene", "nowhere", "--policy", "scripted"], "unknown scene 'nowhere'; valid:"),
        (["--policy", str(tmp_path / "none")], "no such checkpoint (or use 'scripted')"),
        (["--policy", "scripted", "--trials", "0"], "--trials and --workers must be at least 1"),
    ):
        with pytest.raises(SystemExit) as refused:
            main([*argv, "--out", str(tmp_path)])
        assert refused.value.code == 2 and message in capsys.readouterr().err
