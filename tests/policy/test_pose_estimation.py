"""The pose estimator: trains and resumes on demonstrations, attaches to a state policy only,
and the pair acts on the estimates alone (the simulator's poses never reach the policy)."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
import torch

from experiments.simulator_pose import SimulatorPoseParts
from switchvla.config import load_config
from switchvla.policies.checkpoint import CheckpointError
from switchvla.policies.loading import load_policy
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    ESTIMATOR_FILE,
    RESUME_FILE,
    EstimatorCheckpoint,
)
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader, unit_quaternions
from switchvla.runtime.additions import ComposedPolicy
from switchvla.runtime.estimated_poses import EstimatedPoses
from switchvla.runtime.regrasp import Regrasp
from switchvla.runtime.resting_filter import RestingFilter
from switchvla.sim.observation import Observation
from switchvla.training.estimator import main, train
from switchvla.training.estimator_card import attach, estimator_card
from switchvla.training.estimator_settings import EstimatorTraining
from switchvla.training.trainer import main as train_policy
from tests.policy.test_checkpoint import observation
from tests.policy.test_train import command

SETTINGS = EstimatorTraining(steps=3, batch_size=4, eval_every=2, hidden=16, keypoint_channels=4)


@pytest.fixture(scope="module")
def estimator(dataset_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("pose")
    train([str(dataset_dir)], out, SETTINGS)
    return out


def test_training_reports_each_objects_error_in_cm(estimator):
    final = EstimatorCheckpoint.load(estimator / ESTIMATOR_FILE)
    assert final.step == 3 and final.training is None
    assert set(final.report["objects"]) == {"lemon", "plate"}
    for row in final.report["objects"].values():
        assert math.isfinite(row["position_rmse_cm"]) and row["spread_rmse_cm"] >= 0.0
    resume = EstimatorCheckpoint.load_resume(estimator / RESUME_FILE)
    assert resume.step == 3 and resume.training is not None  # written at step 2, then 3


def test_a_longer_run_resumes_where_the_last_stopped(dataset_dir, estimator, capsys):
    longer = EstimatorTraining(**{**SETTINGS.__dict__, "steps": 4})
    final = train([str(dataset_dir)], estimator, longer)
    assert final.step == 4
    assert "at step 3" in capsys.readouterr().out


def test_resuming_with_other_settings_is_refused(dataset_dir, estimator):
    with pytest.raises(ValueError, match="another dataset or settings"):
        train(
            [str(dataset_dir)], estimator, EstimatorTraining(**{**SETTINGS.__dict__, "hidden": 8})
        )


def test_quaternions_come_out_unit_with_w_non_negative():
    poses = np.array([[[0.1, 0.2, 0.3, -2.0, 0.0, 0.0, 2.0]]])
    out = unit_quaternions(poses)
    assert np.allclose(np.linalg.norm(out[..., 3:], axis=-1), 1.0)
    assert out[0, 0, 3] > 0 and np.allclose(out[0, 0, :3], poses[0, 0, :3])


def observation_without_poses(app_config) -> Observation:
    """Random images, and NaN where the simulator's poses would be."""
    nan = np.full(7, np.nan)
    return replace(observation(app_config), object_poses={"lemon": nan, "plate": nan})


def test_attached_to_a_state_policy_it_acts_on_the_estimates_alone(
    dataset_dir, estimator, tmp_path
):
    train_policy(command(dataset_dir, tmp_path / "state", 2, "policy.observation=state"))
    dest = attach(estimator / ESTIMATOR_FILE, tmp_path / "state", tmp_path / "camera")
    app_config = load_config(["scene=workstation1"])
    policy = load_policy(dest, app_config, device="cpu")
    assert isinstance(policy, ComposedPolicy)
    kinds = [type(a) for a in policy.additions]
    assert kinds == [EstimatedPoses, RestingFilter, Regrasp]  # estimate, filter, then recover
    assert policy.addition(RestingFilter).objects == ("lemon",)  # the pick-and-place target
    assert "this checkpoint reads the cameras" in (dest / "MODEL_CARD.md").read_text()
    again = attach(estimator / ESTIMATOR_FILE, dest, tmp_path / "camera2")  # a new estimator
    assert (again / "MODEL_CARD.md").read_text().count("## Pose estimator (") == 1
    # NaN simulator poses: had the policy read them, its action would be NaN.
    output = policy.step(observation_without_poses(app_config), "pick up lemon place on plate")
    assert np.all(np.isfinite(output.action)) and "pose_estimate" in output.timing_ms
    assert set(output.info["estimated_poses"]) == {"lemon", "plate"}
    assert set(output.info["raw_estimated_poses"]) == {"lemon", "plate"}  # before the filter
    seen, timing = policy.observed(observation_without_poses(app_config))
    assert set(timing) == {"pose_estimate", "resting_filter", "regrasp"}
    inputs = policy.policy.observation_inputs(seen)
    assert torch.isfinite(inputs.object_poses).all()
    no_cameras = load_config(["scene=workstation1", "sim.render=false"])
    with pytest.raises(CheckpointError, match="needs rendered cameras"):
        load_policy(dest, no_cameras, device="cpu")


def test_the_diagnostic_takes_the_named_pose_parts_from_the_simulator(
    dataset_dir, estimator, tmp_path
):
    train_policy(command(dataset_dir, tmp_path / "state", 2, "policy.observation=state"))
    dest = attach(estimator / ESTIMATOR_FILE, tmp_path / "state", tmp_path / "camera")
    truth = {
        "lemon": np.array([0.5, -0.2, 0.8, 1.0, 0.0, 0.0, 0.0]),
        "plate": np.array([0.4, 0.0, 0.76, 0.0, 0.0, 0.0, 1.0]),
    }
    seen = replace(observation(load_config(["scene=workstation1"])), object_poses=truth)
    estimated = load_policy(dest, load_config(["scene=workstation1"]), device="cpu")
    named = "+policy.additions=[experiments.simulator_pose:positions]"
    mixed = load_policy(dest, load_config(["scene=workstation1", named]), device="cpu")
    assert mixed.addition(SimulatorPoseParts).parts == ("position",)
    estimates = estimated.observed(seen)[0].object_poses
    for name, pose in mixed.observed(seen)[0].object_poses.items():
        np.testing.assert_allclose(pose[:3], seen.object_poses[name][:3], atol=1e-6)
        np.testing.assert_allclose(pose[3:], estimates[name][3:])
    with pytest.raises(ValueError, match=r"valid parts \['position', 'orientation'\]"):
        SimulatorPoseParts(("colour",))
    bad = load_config(["scene=workstation1", "+policy.additions=[experiments.simulator_pose]"])
    with pytest.raises(CheckpointError, match="is not module:factory"):
        load_policy(dest, bad, device="cpu")


def test_a_state_policy_trains_on_the_estimated_poses(dataset_dir, estimator, tmp_path, capsys):
    from switchvla.data.union import DatasetUnion
    from switchvla.policies.checkpoint import read_checkpoint
    from switchvla.training.estimator import estimated_poses

    union = DatasetUnion.open(str(dataset_dir))
    poses = estimated_poses(estimator / ESTIMATOR_FILE, union, tmp_path / "cache", progress=False)
    assert poses.shape == union.arrays.object_poses.shape and np.all(np.isfinite(poses))
    assert not np.allclose(poses, union.arrays.object_poses, atol=1e-3)
    extra = ("policy.observation=state", f"policy.pose_estimator={estimator / ESTIMATOR_FILE}")
    train_policy(command(dataset_dir, tmp_path / "run", 2, *extra))
    stats = read_checkpoint(tmp_path / "run").stats["object_poses"]
    fitted = poses.reshape(len(poses), -1)
    assert np.allclose(stats.mean, fitted.mean(0), atol=0.05)  # of the estimates (train split)
    assert not np.allclose(stats.mean, union.arrays.object_poses.mean(0), atol=1e-4)
    capsys.readouterr()
    assert train_policy(command(dataset_dir, tmp_path / "rgb", 2, extra[1])) == 2
    assert "needs policy.observation=state" in capsys.readouterr().err
    assert (
        train_policy(
            command(dataset_dir, tmp_path / "x", 2, *extra[:1], "policy.pose_estimator=/x")
        )
        == 2
    )
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "rgb").exists() and not (tmp_path / "x").exists()


def test_attaching_to_a_camera_policy_is_refused(dataset_dir, estimator, tmp_path, capsys):
    train_policy(command(dataset_dir, tmp_path / "rgb", 2))
    with pytest.raises(ValueError, match="observation 'rgb'"):
        attach(estimator / ESTIMATOR_FILE, tmp_path / "rgb", tmp_path / "camera")
    capsys.readouterr()
    argv = ["attach", str(estimator / ESTIMATOR_FILE), str(tmp_path / "rgb"), str(tmp_path / "c")]
    assert main(argv) == 2
    assert re.match(r"^error: .*observation 'rgb'", capsys.readouterr().err)


def test_an_estimator_trained_at_another_size_reads_its_frames_at_that_size(dataset_dir, tmp_path):
    settings = EstimatorTraining(**{**SETTINGS.__dict__, "steps": 1, "image_size": 48})
    final = train([str(dataset_dir)], tmp_path / "e48", settings)
    assert final.config.image_size == 48
    assert any(p.name.startswith("frames_48px") for p in (tmp_path / "e48").rglob("*"))
    reader = PoseReader(EstimatorCheckpoint.load(tmp_path / "e48" / ESTIMATOR_FILE))
    poses = reader(observation(load_config(["scene=workstation1"])))  # 128 px renders in
    assert set(poses) == {"lemon", "plate"}
    assert all(np.all(np.isfinite(p)) for p in poses.values())
    card = estimator_card(
        EstimatorCheckpoint.load(tmp_path / "e48" / ESTIMATOR_FILE),
        tmp_path / "p" / "policy.pt",
        tmp_path / "c",
    )
    assert "--image-size 48" in card and "(48 px)" in card


def test_the_orientation_loss_weight_reaches_the_loss_and_the_card(dataset_dir, tmp_path):
    settings = EstimatorTraining(**{**SETTINGS.__dict__, "steps": 1, "quaternion_weight": 1.0})
    final = train([str(dataset_dir)], tmp_path / "q1", settings)
    assert final.provenance["training"]["quaternion_weight"] == 1.0
    card = estimator_card(final, tmp_path / "p" / "policy.pt", tmp_path / "c")
    assert "--quaternion-weight 1.0" in card and "| yaw RMSE (deg) |" in card
    for row in final.report["objects"].values():
        assert 0.0 <= row["yaw_rmse_deg"] <= 180.0


def test_a_fine_tune_starts_from_an_estimator_with_its_normalisation(
    dataset_dir, estimator, tmp_path
):
    initial = EstimatorCheckpoint.load(estimator / ESTIMATOR_FILE)
    settings = replace(SETTINGS, steps=1, lr=1e-12, init_from=str(estimator / ESTIMATOR_FILE))
    tuned = train([str(dataset_dir)], tmp_path / "tuned", settings)
    assert tuned.state_stats.to_dict() == initial.state_stats.to_dict()
    assert tuned.pose_stats.to_dict() == initial.pose_stats.to_dict()
    for name, weight in initial.weights.items():  # a negligible step from the initial weights
        torch.testing.assert_close(tuned.weights[name], weight, atol=1e-6, rtol=0)
    card = estimator_card(tuned, tmp_path / "p" / "policy.pt", tmp_path / "c")
    first, second = [line.strip() for line in card.splitlines() if " train --dataset" in line]
    assert f"--out OUT0 --steps {initial.step} --batch-size 4" in first  # the chain
    assert "--out OUT --steps 1 --batch-size 4 --lr 1e-12" in second
    assert second.endswith("--init-from OUT0/pose_estimator.safetensors")
    del tuned.provenance["initial_command"]  # an estimator trained before it was recorded
    card = estimator_card(tuned, tmp_path / "p" / "policy.pt", tmp_path / "c")
    assert f"--init-from {estimator / ESTIMATOR_FILE}" in card and "history keeps it" in card
    with pytest.raises(ValueError, match="another shape or objects"):
        train([str(dataset_dir)], tmp_path / "other", replace(settings, hidden=8))


def test_the_orientation_entries_weigh_as_configured(dataset_dir, tmp_path):
    from switchvla.policies.switchvla.configuration_switchvla import CAMERAS
    from switchvla.training.estimator import PoseFrames

    settings = replace(SETTINGS, quaternion_weight=0.5)
    data = PoseFrames([str(dataset_dir)], tmp_path / "cache", CAMERAS, 32, settings)
    weight = data.loss_weight.reshape(-1, 7)
    assert torch.all(weight[:, :3] == 1.0) and torch.all(weight[:, 3:] == 0.5)


def test_bad_arguments_are_refused(tmp_path, capsys):
    for flag, value, message in (
        ("--steps", "0", "--steps, --batch-size, --eval-every and --image-size must be >= 1"),
        ("--image-size", "0", "--steps, --batch-size, --eval-every and --image-size must be >= 1"),
        ("--quaternion-weight", "-1", "--quaternion-weight -1.0: must be >= 0"),
    ):
        assert main(["train", "--dataset", "d", "--out", str(tmp_path), flag, value]) == 2
        assert message in capsys.readouterr().err
    assert main(["train", "--dataset", str(tmp_path / "none"), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
