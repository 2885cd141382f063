"""Loading a checkpoint never unpickles: a pickle that would run code is refused by every
loader, with and without the opt-in (which still uses `weights_only=True`); old checkpoints
load only with the opt-in and convert bit for bit; the shipped folders hold no pickle."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from switchvla.config import load_config
from switchvla.policies.checkpoint import (
    CheckpointError,
    read_checkpoint,
    save_checkpoint,
    save_resume,
)
from switchvla.policies.convert import main as convert_main
from switchvla.policies.loading import camera_overrides, load_policy
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import EstimatorCheckpoint
from switchvla.training.estimator_card import attach
from tests.policy.test_checkpoint import make_checkpoint, observation

ROOT = Path(__file__).resolve().parents[2]
REFUSED = r"policy\.pt: a pickle file .*switchvla\.policies\.convert .*allow_legacy_pickle"
BLOCKED = r"unreadable or corrupt \(UnpicklingError: Weights only load failed"


def _plant(marker: str) -> None:
    """What the malicious pickle runs on load: it leaves a marker file."""
    Path(marker).write_text("code from a checkpoint ran")


class Payload:
    """An object whose unpickling calls `_plant` (any function could stand in)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (_plant, (str(self.marker),))


@pytest.fixture(scope="module")
def app_config():
    return load_config(["scene=workstation1"])


def plant_pickle(file: Path, marker: Path) -> None:
    """A checkpoint-shaped dict whose weights entry runs code when unpickled."""
    file.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": "switchvla-policy", "version": 1, "weights": Payload(marker)}, file)


def test_a_malicious_policy_pt_is_refused_and_runs_nothing(tmp_path, app_config):
    marker, folder = tmp_path / "ran", tmp_path / "ckpt"
    plant_pickle(folder / "policy.pt", marker)
    opt_in = load_config(["scene=workstation1", "allow_legacy_pickle=true"])
    for refuse, message in (
        (lambda: load_policy(folder, app_config, device="cpu"), REFUSED),
        (lambda: load_policy(folder / "policy.pt", app_config, device="cpu"), REFUSED),
        (lambda: read_checkpoint(folder), REFUSED),
        (lambda: camera_overrides(folder), REFUSED),
        # Opted in, `weights_only=True` still refuses the code it holds.
        (lambda: load_policy(folder, opt_in, device="cpu"), BLOCKED),
        (lambda: load_policy(folder, app_config, device="cpu", allow_pickle=True), BLOCKED),
        (lambda: read_checkpoint(folder, allow_pickle=True), BLOCKED),
        (lambda: camera_overrides(folder, ["allow_legacy_pickle=true"]), BLOCKED),
    ):
        with pytest.raises(CheckpointError, match=message):
            refuse()
        assert not marker.exists()
    # The file is what it claims: an unrestricted unpickling runs its code.
    torch.load(folder / "policy.pt", weights_only=False)
    assert marker.read_text() == "code from a checkpoint ran"


def test_a_malicious_pose_estimator_pt_is_refused_by_load_and_attach(
    tmp_path, tiny_config, app_config
):
    checkpoint, _ = make_checkpoint(
        tiny_config.with_overrides(observation="state", object_names=["lemon", "plate"]), app_config
    )
    folder, marker = tmp_path / "camera", tmp_path / "ran"
    save_checkpoint(folder, checkpoint)
    bad = {"format": "switchvla-pose-estimator", "weights": Payload(marker)}
    torch.save(bad, tmp_path / "e.pt")
    shutil.copy(tmp_path / "e.pt", folder / "pose_estimator.pt")
    estimator_refused = r"pose_estimator\.pt: a pickle file .*allow_legacy_pickle"
    with pytest.raises(CheckpointError, match=estimator_refused):
        load_policy(folder, app_config, device="cpu")
    with pytest.raises(CheckpointError, match=BLOCKED):
        load_policy(folder, app_config, device="cpu", allow_pickle=True)
    with pytest.raises(CheckpointError, match=r"e\.pt: a pickle file"):
        attach(tmp_path / "e.pt", folder, tmp_path / "dest")
    with pytest.raises(CheckpointError, match=BLOCKED):
        EstimatorCheckpoint.load(tmp_path / "e.pt", allow_pickle=True)
    assert not marker.exists()


def test_an_old_policy_pt_loads_only_opted_in_and_converts_bit_for_bit(
    tmp_path, tiny_config, app_config, capsys
):
    checkpoint, _ = make_checkpoint(tiny_config, app_config)
    folder = tmp_path / "old"
    save_resume(folder / "policy.pt", checkpoint)  # the single-file format of before
    with pytest.raises(CheckpointError, match=REFUSED):
        load_policy(folder, app_config, device="cpu")
    old = load_policy(folder, app_config, device="cpu", allow_pickle=True)

    assert convert_main([str(folder), "--remove-legacy"]) == 0
    assert "config.json" in capsys.readouterr().out
    assert sorted(p.name for p in folder.iterdir()) == ["config.json", "model.safetensors"]
    new = load_policy(folder, app_config, device="cpu")  # no opt-in needed now
    for name, value in checkpoint.weights.items():
        assert torch.equal(new.policy.model.state_dict()[name], value), name
    obs = observation(app_config)
    for step in range(3):
        torch.manual_seed(step)
        a = old.step(obs, "pick up lemon place on plate")
        torch.manual_seed(step)
        b = new.step(obs, "pick up lemon place on plate")
        np.testing.assert_array_equal(a.action, b.action)
        np.testing.assert_array_equal(a.contact_probability, b.contact_probability)


def test_the_shipped_folders_hold_no_pickle_and_load():
    folders = sorted(p for p in (ROOT / "checkpoints").iterdir() if p.is_dir())
    shipped = {
        f"workstation{w}{v}"
        for w in (1, 2)
        for v in ("", "-vla_base-camera", "-vla_base_contact-camera")
    }
    assert shipped <= {f.name for f in folders}
    for folder in folders:
        names = {p.name for p in folder.iterdir()}
        assert not [n for n in names if n.endswith((".pt", ".pth", ".pkl", ".pickle", ".bin"))]
        assert {"config.json", "model.safetensors", "MODEL_CARD.md"} <= names, folder
        checkpoint = read_checkpoint(folder)
        assert checkpoint.scenes == [folder.name.split("-")[0]]
        if checkpoint.model_config.observation == "state":  # a camera policy: its estimator
            estimator = EstimatorCheckpoint.load(folder)
            assert set(checkpoint.model_config.object_names) <= set(estimator.config.object_names)
        card = (folder / "MODEL_CARD.md").read_text()
        assert ".pt " not in card and ".pt`" not in card and ".pt\n" not in card
