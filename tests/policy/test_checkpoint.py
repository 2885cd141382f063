"""Checkpoints: a save/load round trip reproduces outputs exactly; a corrupt or mismatched
checkpoint fails with an error naming the file and what is wrong."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from switchvla.config import load_config
from switchvla.policies.checkpoint import (
    CheckpointError,
    PolicyCheckpoint,
    read_checkpoint,
    save_checkpoint,
    save_resume,
)
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.loading import build_model, camera_overrides, load_policy
from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
from switchvla.policies.task_table import TaskTable
from switchvla.sim.observation import Observation
from tests.policy.helpers import TASKS, TOP_CAMERA, WRIST_CAMERA
from tests.policy.test_model import inputs_for


@pytest.fixture(scope="module")
def app_config():
    return load_config(["scene=workstation1"])


def make_checkpoint(config, app_config) -> tuple[PolicyCheckpoint, SwitchVLAModel]:
    torch.manual_seed(3)
    model = SwitchVLAModel(config).eval()
    rng = np.random.default_rng(0)
    stats = {
        "state": NormStats.fit(rng.normal(size=(50, 16))),
        "action": NormStats.fit(rng.normal(size=(50, 16))),
    }
    tasks = TaskTable([t[0] for t in TASKS], [t[1] for t in TASKS])
    home = {t[0]: app_config.robot.home_command.tolist() for t in TASKS}
    checkpoint = PolicyCheckpoint(
        config,
        model.state_dict(),
        stats,
        tasks,
        home,
        scene="workstation1",
        step=7,
        inference={"replan_every": 2},
    )
    return checkpoint, model


def observation(app_config, seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    return Observation(
        step=0,
        time_s=0.0,
        images={
            c: rng.integers(0, 256, (128, 128, 3), dtype=np.uint8) for c in app_config.sim.cameras
        },
        joint_positions=app_config.robot.home_command.copy(),
        object_poses={},
        articulations={},
        gripper_contacts={},
    )


def test_round_trip_gives_identical_outputs(tmp_path, tiny_config, encoder, app_config):
    checkpoint, model = make_checkpoint(tiny_config, app_config)
    path = save_checkpoint(tmp_path, checkpoint)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json", "model.safetensors"]
    loaded = read_checkpoint(path)
    assert loaded.step == 7 and loaded.tasks == checkpoint.tasks
    np.testing.assert_allclose(loaded.stats["action"].std, checkpoint.stats["action"].std)
    rebuilt = build_model(loaded, path)
    inputs, _ = inputs_for(tiny_config, encoder)
    noise = torch.randn(3, tiny_config.chunk_size, 16)
    first, second = model.sample(inputs, noise=noise), rebuilt.sample(inputs, noise=noise)
    assert torch.equal(first.actions, second.actions)
    assert torch.equal(first.contact_probability, second.contact_probability)

    # The policies loaded by the evaluation's entry point act identically too.
    policy_a = load_policy(tmp_path, app_config, device="cpu")
    policy_b = load_policy(tmp_path / "model.safetensors", app_config, device="cpu")
    assert policy_a.policy.settings.replan_every == 2
    obs = observation(app_config)
    for _ in range(3):
        out_a = policy_a.step(obs, "pick up lemon place on plate")
        out_b = policy_b.step(obs, "pick up lemon place on plate")
        np.testing.assert_array_equal(out_a.action, out_b.action)
    assert out_a.action.shape == (16,) and np.all(np.isfinite(out_a.action))


def test_corrupt_file_names_the_file(tmp_path, tiny_config, app_config):
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    config = save_checkpoint(tmp_path, checkpoint)
    weights = tmp_path / "model.safetensors"
    whole = weights.read_bytes()
    weights.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(CheckpointError, match=r"model\.safetensors: unreadable or corrupt"):
        load_policy(tmp_path, app_config)
    weights.unlink()
    with pytest.raises(CheckpointError, match=r"model\.safetensors: missing"):
        read_checkpoint(tmp_path)
    weights.write_bytes(whole)
    text = config.read_text()
    config.write_text(text[: len(text) // 2])
    with pytest.raises(CheckpointError, match=r"config\.json: unreadable or corrupt"):
        read_checkpoint(tmp_path)
    config.write_text(json.dumps({"format": "switchvla-policy"}))
    with pytest.raises(CheckpointError, match=r"config\.json: not a SwitchVLA checkpoint: lacks"):
        read_checkpoint(tmp_path)
    (tmp_path / "other.pt").write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match=r"other\.pt: unreadable or corrupt"):
        read_checkpoint(tmp_path / "other.pt", allow_pickle=True)
    torch.save({"weights": {}}, tmp_path / "dict.pt")
    with pytest.raises(CheckpointError, match=r"dict\.pt: not a SwitchVLA checkpoint: lacks"):
        read_checkpoint(tmp_path / "dict.pt", allow_pickle=True)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        read_checkpoint(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match=r"empty: no config\.json \+ model\.safetensors"):
        read_checkpoint(tmp_path / "empty")


def test_weights_of_another_config_name_the_mismatched_parameters(
    tmp_path, tiny_config, app_config
):
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    checkpoint.model_config = tiny_config.with_overrides(use_contact=False, use_behavior=False)
    path = save_checkpoint(tmp_path, checkpoint)
    with pytest.raises(CheckpointError) as error:
        load_policy(tmp_path, app_config)
    message = str(error.value)
    assert message.startswith(f"{path}: weights do not fit the model config")
    assert "unexpected [condition_head" in message and "contact_embed" in message
    assert "shape mismatch [condition_compress.weight (5, 41) vs model (5, 40)" in message


def test_checkpoint_of_another_scene_or_task_list(tmp_path, tiny_config, app_config):
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    checkpoint.scene = "workstation2"
    checkpoint.tasks = TaskTable(["lemon_to_plate"], ["pick up lemon place on plate"])
    save_checkpoint(tmp_path, checkpoint)
    with pytest.raises(CheckpointError, match=r"scene 'workstation2'.*tasks"):
        load_policy(tmp_path, app_config)


def test_the_wrist_mount_travels_with_the_checkpoint_into_the_config(
    tmp_path, tiny_config, app_config, caplog
):
    """The sim renders the wrist cameras as the policy was trained on, unless the user says
    otherwise for a field; a checkpoint that records no mount brings no override."""
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    file = save_checkpoint(tmp_path / "unrecorded", checkpoint)
    assert read_checkpoint(file).wrist_camera is None
    assert camera_overrides(file) == []

    checkpoint.wrist_camera = WRIST_CAMERA
    file = save_checkpoint(tmp_path / "recorded", checkpoint)
    assert read_checkpoint(file).wrist_camera == WRIST_CAMERA
    brought = load_config(["scene=workstation1", *camera_overrides(file)])
    assert brought.robot.wrist_camera.to_dict() == WRIST_CAMERA
    assert brought.robot.wrist_camera != app_config.robot.wrist_camera

    mine = ["robot.wrist_camera.fovy=60.0"]
    with caplog.at_level("WARNING"):
        overrides = camera_overrides(file, mine)
    assert "rendering with your ['robot.wrist_camera.fovy']" in caplog.text
    config = load_config(["scene=workstation1", *overrides, *mine])
    assert config.robot.wrist_camera.fovy == 60.0
    assert list(config.robot.wrist_camera.rpy) == WRIST_CAMERA["rpy"]
    with caplog.at_level("WARNING"):
        load_policy(file, app_config)  # loads, and says that the views differ
    assert "the config renders" in caplog.text

    payload = json.loads(file.read_text())
    payload["wrist_camera"] = {"body": "panda_hand", "xyz": [0.0, 0.0]}
    file.write_text(json.dumps(payload))
    with pytest.raises(CheckpointError, match=r"config\.json: bad wrist_camera .*'rpy'"):
        read_checkpoint(file)
    checkpoint.wrist_camera = payload["wrist_camera"]
    save_resume(tmp_path / "policy.pt", checkpoint)  # the old file format holds it the same
    with pytest.raises(CheckpointError, match=r"policy\.pt: bad wrist_camera .*'rpy'"):
        read_checkpoint(tmp_path / "policy.pt", allow_pickle=True)


def test_the_top_camera_of_the_evaluated_scene_travels_with_the_checkpoint(
    tmp_path, tiny_config, app_config, caplog
):
    """A checkpoint records each training scene's top camera; the overrides bring the one of
    the scene asked for (the only one's by default) and nothing for a scene it lacks."""
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    checkpoint.top_cameras = {"workstation1": TOP_CAMERA}
    file = save_checkpoint(tmp_path, checkpoint)
    assert read_checkpoint(file).top_cameras == {"workstation1": TOP_CAMERA}
    for scene in ("workstation1", None):
        config = load_config(["scene=workstation1", *camera_overrides(file, scene=scene)])
        assert config.scene.top_camera.to_dict() == TOP_CAMERA
    assert camera_overrides(file, scene="workstation2") == []
    with caplog.at_level("WARNING"):
        overrides = camera_overrides(file, ["scene.top_camera.fovy=50.0"])
    assert "rendering with your ['scene.top_camera.fovy']" in caplog.text
    assert "scene.top_camera.fovy=42.0" not in overrides
    with caplog.at_level("WARNING"):
        load_policy(file, app_config)  # the default view: loads, and says so
    assert "scene.top_camera" in caplog.text and "the config renders" in caplog.text

    payload = json.loads(file.read_text())
    payload["top_cameras"] = {"workstation1": {"xyz": [0, 0, 1], "lookat": [1, 0, 0], "fovy": 0}}
    file.write_text(json.dumps(payload))
    with pytest.raises(CheckpointError, match=r"bad top_cameras .*fovy 0.0 must lie in"):
        read_checkpoint(file)
