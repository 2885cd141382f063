"""The hand-relative pose estimator: wrist heads read objects relative to the TCP, the exact
kinematics place them in the world, and the heads are fused by their predicted variance."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from robots.pinocchio_model import RobotKinematics
from switchvla.config import load_config
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    ESTIMATOR_FILE,
    EstimatorCheckpoint,
)
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.policies.pose_estimator.hand_frames import HandFrames
from switchvla.policies.pose_estimator.modeling_pose_estimator import (
    LOG_VARIANCE_RANGE,
    RELATIVE_SCALE,
    PoseEstimator,
    fuse,
)
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader
from switchvla.training.estimator import main, score, train
from switchvla.training.estimator_card import estimator_card
from switchvla.training.estimator_settings import EstimatorTraining
from tests.policy.test_checkpoint import observation

KINEMATICS = ("robot=dual_panda", "scene=workstation1")
WRISTS = ("left_wrist", "right_wrist")
SETTINGS = EstimatorTraining(
    steps=3, batch_size=4, eval_every=3, hidden=16, keypoint_channels=4, hand_relative=True
)


def random_joints(count: int, seed: int = 0) -> np.ndarray:
    robot = load_config(list(KINEMATICS)).robot
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.command_lower, robot.command_upper, size=(count, robot.command_dim))


def test_hand_frames_are_the_controllers_tcp_poses():
    config = load_config(list(KINEMATICS))
    kinematics = RobotKinematics(config.robot, config.scene.world_from_table)
    joints = random_joints(5)
    frames = HandFrames(KINEMATICS, ("right_wrist", "left_wrist"))(joints)
    assert frames.shape == (5, 2, 3, 4) and frames.dtype == np.float32
    for n, command in enumerate(joints):
        for k, arm in enumerate((1, 0)):  # in the cameras' order, not the arms'
            np.testing.assert_allclose(
                frames[n, k], kinematics.tcp_pose(command, arm)[:3], atol=1e-5
            )


def test_hand_frames_refuse_a_fixed_camera_and_misshapen_joints():
    with pytest.raises(ValueError, match="'top' is not a wrist camera"):
        HandFrames(KINEMATICS, ("top",))
    with pytest.raises(ValueError, match=r"expected \(N, 16\)"):
        HandFrames(KINEMATICS, WRISTS)(np.zeros((2, 7)))


def _set_output(head: torch.nn.Sequential, bias: torch.Tensor) -> None:
    last = head[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(bias)


def test_a_confident_wrist_head_places_its_reading_with_the_tcp_frame():
    config = PoseEstimatorConfig(
        object_names=("lemon",),
        state_dim=16,
        keypoint_channels=4,
        hidden=8,
        hand_relative=True,
        kinematics=KINEMATICS,
    )
    model = PoseEstimator(config).eval()
    low, high = LOG_VARIANCE_RANGE
    # The joint head: the mean pose, unsure; the left wrist head sure of a reading; the right
    # unsure.
    _set_output(model.head, torch.tensor([0.0] * 7 + [high] * 3))
    relative = torch.tensor([0.2, -0.1, 0.5])
    _set_output(model.wrist_heads[0], torch.cat([relative, torch.full((3,), low)]))
    _set_output(model.wrist_heads[1], torch.tensor([0.0] * 3 + [high] * 3))
    tcp = torch.from_numpy(HandFrames(KINEMATICS, WRISTS)(random_joints(3, seed=1)))
    images = torch.randint(0, 255, (3, 3, 64, 64, 3), dtype=torch.uint8)
    with torch.no_grad():
        parts = model.parts(images, torch.zeros(3, 16), tcp)
    expected = torch.einsum("bij,j->bi", tcp[:, 0, :, :3], relative * RELATIVE_SCALE)
    expected = expected + tcp[:, 0, :, 3]
    torch.testing.assert_close(parts["positions"][:, 1, 0], expected)
    fused = parts["poses"][:, :3] * model.position_std[0] + model.position_mean[0]
    torch.testing.assert_close(fused, expected, atol=1e-5, rtol=0)  # e^-17 weighs the others
    with pytest.raises(ValueError, match="needs the TCP frames"):
        model(images, torch.zeros(3, 16))


def test_the_fusion_takes_each_axis_from_the_head_sure_of_it():
    """A wrist head sure across its line of sight (TCP x, y) and unsure along it (z), a joint
    head sure of the height only: the fused position takes x, y from one and z from the other."""
    low, high = LOG_VARIANCE_RANGE
    turn = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # TCP z is world z
    positions = torch.tensor([[[[0.1, 0.2, 0.3]], [[0.5, 0.6, 0.7]]]])  # joint head, wrist head
    axes = torch.stack([torch.eye(3), turn])[None]
    log_variance = torch.tensor([[[[high, high, low]], [[low, low, high]]]])
    fused = fuse(positions, axes, log_variance)
    torch.testing.assert_close(fused, torch.tensor([[[0.5, 0.6, 0.3]]]), atol=1e-5, rtol=0)
    equal = torch.zeros_like(log_variance)  # equally sure: the mean
    torch.testing.assert_close(fuse(positions, axes, equal), positions.mean(1))


def test_a_hand_relative_config_needs_a_wrist_camera_and_kinematics():
    with pytest.raises(ValueError, match="needs a wrist camera"):
        PoseEstimatorConfig(("lemon",), 16, cameras=("top",), hand_relative=True).validate()
    with pytest.raises(ValueError, match="needs kinematics"):
        PoseEstimatorConfig(("lemon",), 16, hand_relative=True).validate()


@pytest.fixture(scope="module")
def hand_relative(dataset_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("hand-relative")
    train([str(dataset_dir)], out, SETTINGS)
    return out


def test_it_trains_records_its_kinematics_and_reads_observations(hand_relative, tmp_path):
    final = EstimatorCheckpoint.load(hand_relative / ESTIMATOR_FILE)
    assert final.config.hand_relative and final.config.kinematics == KINEMATICS
    assert "position_mean" in final.weights  # the fusion's normalisation travels with it
    for row in final.report["objects"].values():
        assert row["approach_frames"] >= 0 and "approach_rmse_cm" in row
    poses = PoseReader(final)(observation(load_config(["scene=workstation1"])))
    assert set(poses) == {"lemon", "plate"}
    assert all(np.all(np.isfinite(p)) for p in poses.values())
    card = estimator_card(final, tmp_path / "p" / "policy.pt", tmp_path / "c")
    assert "--hand-relative" in card and "the exact kinematics" in card


def test_score_reproduces_the_training_report_on_the_same_frames(dataset_dir, hand_relative):
    final = EstimatorCheckpoint.load(hand_relative / ESTIMATOR_FILE)
    again = score(hand_relative / ESTIMATOR_FILE, [str(dataset_dir)], hand_relative / "cache")
    assert again["held_out_frames"] == final.report["held_out_frames"]
    for name, row in final.report["objects"].items():
        assert again["objects"][name]["position_rmse_cm"] == pytest.approx(
            row["position_rmse_cm"], rel=1e-4
        )


def test_the_variance_likelihood_weight_reaches_the_loss(dataset_dir, tmp_path):
    from switchvla.policies.switchvla.configuration_switchvla import CAMERAS
    from switchvla.training.estimator import PoseFrames, estimator_loss

    data = PoseFrames([str(dataset_dir)], tmp_path / "cache", CAMERAS, 64, SETTINGS)
    config = PoseEstimatorConfig(
        data.objects, 16, keypoint_channels=4, hidden=8, hand_relative=True, kinematics=KINEMATICS
    )
    torch.manual_seed(0)
    model = PoseEstimator(config)
    model.set_position_stats(data.pose_stats)
    inputs, targets = data.batch(data.train[:4])
    without = estimator_loss(model, inputs, targets, data, replace(SETTINGS, variance_weight=0.0))
    weighted = estimator_loss(model, inputs, targets, data, replace(SETTINGS, variance_weight=1.0))
    assert torch.isfinite(without) and not torch.isclose(without, weighted)


def test_the_cli_scores_an_estimator(dataset_dir, hand_relative, capsys):
    estimator = str(hand_relative / ESTIMATOR_FILE)
    cache = str(hand_relative / "cache")
    assert main(["score", estimator, "--dataset", str(dataset_dir), "--cache-dir", cache]) == 0
    assert '"approach_rmse_cm"' in capsys.readouterr().out


def test_wrist_heads_join_a_trained_estimator_without_moving_its_estimates(dataset_dir, tmp_path):
    plain = train([str(dataset_dir)], tmp_path / "plain", replace(SETTINGS, hand_relative=False))
    settings = replace(
        SETTINGS, steps=1, lr=1e-12, init_from=str(tmp_path / "plain" / ESTIMATOR_FILE)
    )
    joined = train([str(dataset_dir)], tmp_path / "joined", settings)
    assert joined.config.hand_relative and joined.pose_stats.to_dict() == plain.pose_stats.to_dict()
    for name, weight in plain.weights.items():
        if name.startswith("keypoints."):
            torch.testing.assert_close(joined.weights[name], weight, atol=1e-6, rtol=0)
    seen = observation(load_config(["scene=workstation1"]))
    before, after = PoseReader(plain)(seen), PoseReader(joined)(seen)
    for name in before:  # the fresh wrist heads, unsure, hardly weigh against the joint head
        np.testing.assert_allclose(after[name][:3], before[name][:3], atol=2e-3)
