"""A policy or pose estimator knows the robot it learnt on: loading it on another robot, training
it on another robot's data or attaching an estimator of another robot's data fails, naming what
differs; checkpoints made before identities were (the shipped ones) are judged on what they
record and keep loading on their own robot."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import yaml

from switchvla.config import compose_config, load_config
from switchvla.policies.checkpoint import (
    CheckpointError,
    read_checkpoint,
    save_checkpoint,
    trained_robot,
)
from switchvla.policies.loading import load_policy
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import ESTIMATOR_CONFIG
from switchvla.training.estimator import train as train_estimator
from switchvla.training.estimator_card import attach
from switchvla.training.trainer import main as train_policy
from tests.policy.helpers import make_dataset
from tests.policy.test_checkpoint import make_checkpoint
from tests.policy.test_pose_estimation import SETTINGS
from tests.policy.test_train import command

ROOT = Path(__file__).resolve().parents[2]
OTHER_ROBOT = r"robot\.name 'dual_panda' {where}, 'dual_xarm7' now; robot\.joint_names \(16 vs 16\)"


@pytest.fixture(scope="module")
def panda():
    return load_config(["scene=workstation1"])


@pytest.fixture(scope="module")
def xarm():
    return load_config(["scene=workstation1", "robot=dual_xarm7"])


@pytest.fixture(scope="module")
def state_policy(dataset_dir, tmp_path_factory) -> Path:
    """A state-observation run trained on the synthetic (dual Panda) demonstrations."""
    run = tmp_path_factory.mktemp("identity") / "state"
    train_policy(command(dataset_dir, run, 2, "policy.observation=state"))
    return run


@pytest.fixture(scope="module")
def estimator(dataset_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("identity-pose")
    train_estimator([str(dataset_dir)], out, SETTINGS)
    return out


def test_a_checkpoint_records_its_robot_and_loads_on_no_other(tmp_path, tiny_config, panda, xarm):
    checkpoint, _ = make_checkpoint(tiny_config, panda)
    checkpoint.robot = panda.robot.identity.to_dict()
    save_checkpoint(tmp_path, checkpoint)
    assert read_checkpoint(tmp_path).robot == panda.robot.identity.to_dict()
    load_policy(tmp_path, panda, device="cpu")
    with pytest.raises(CheckpointError) as caught:
        load_policy(tmp_path, xarm, device="cpu")
    message = str(caught.value)
    assert "\n" not in message
    assert "does not match the config: trained on another robot: " in message
    assert "'left/panda_joint1' in the checkpoint, 'left/joint1' now" in message
    moved = load_config(["scene=workstation1", "robot.arms.left.base_xyz=[0.0,0.35,0.0]"])
    with pytest.raises(
        CheckpointError,
        match=r"robot\.mounts\.left\.base_xyz \[0\.0, 0\.3, 0\.0\] in the checkpoint, "
        r"\[0\.0, 0\.35, 0\.0\] now",
    ):
        load_policy(tmp_path, moved, device="cpu")


def test_a_checkpoint_from_before_identities_is_judged_on_what_it_records(
    tmp_path, tiny_config, panda, xarm
):
    checkpoint, _ = make_checkpoint(tiny_config, panda)
    bare = save_checkpoint(tmp_path / "bare", checkpoint)
    assert trained_robot(bare, read_checkpoint(bare)) == (None, "")
    load_policy(bare, xarm, device="cpu")  # only the command size is recorded, and it fits
    folder = tmp_path / "shipped"
    save_checkpoint(folder, checkpoint)
    # A shipped folder: the training config beside it names the robot.
    config = {"robot": compose_config(["scene=workstation1"])["robot"]}
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    load_policy(folder, panda, device="cpu")
    with pytest.raises(
        CheckpointError, match=OTHER_ROBOT.format(where="in its training config.yaml")
    ):
        load_policy(folder, xarm, device="cpu")


def test_the_shipped_checkpoint_loads_on_the_dual_panda_only(panda, xarm):
    shipped = ROOT / "checkpoints" / "workstation1"
    before = {p.name: p.read_bytes() for p in shipped.iterdir()}
    assert trained_robot(shipped / "config.json", read_checkpoint(shipped))[0] == (
        panda.robot.identity
    )
    load_policy(shipped, panda, device="cpu")
    with pytest.raises(CheckpointError) as caught:
        load_policy(shipped, xarm, device="cpu")
    message = str(caught.value)
    assert "trained on another robot: robot.name 'dual_panda' in its training config.yaml, " in (
        message
    )
    assert (
        "its pose estimator learnt from another robot's data: robot.name 'dual_panda' in "
        "the estimator, 'dual_xarm7' now" in message
    )
    assert {p.name: p.read_bytes() for p in shipped.iterdir()} == before  # nothing rewritten


def test_training_records_the_robot_and_refuses_another_robots_data(
    state_policy, tmp_path, xarm, capsys
):
    assert read_checkpoint(state_policy).robot == load_config([]).robot.identity.to_dict()
    identity = xarm.robot.identity
    recorded = make_dataset(tmp_path / "xarm-data", episodes_per_task=1)
    sidecar = recorded / "meta" / "switchvla.json"
    raw = json.loads(sidecar.read_text())
    raw["spec"].update(  # the same demonstrations, as if recorded on the xArm7 pair
        robot_type=identity.name, joint_names=list(identity.joint_names), robot=identity.to_dict()
    )
    sidecar.write_text(json.dumps(raw))
    assert train_policy(command(recorded, tmp_path / "run", 2, "policy.observation=state")) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"error: dataset {recorded} was recorded on another robot than ")
    assert "\n" not in error
    assert error.endswith(
        "robot=dual_panda: robot.name 'dual_xarm7' in the dataset, 'dual_panda' in the config; "
        "robot.joint_names (16 vs 16) differ from #0: 'left/joint1' in the dataset, "
        "'left/panda_joint1' in the config; train with robot=dual_xarm7"
    )
    assert not (tmp_path / "run").exists()  # refused before the run folder is made


def test_an_estimator_of_another_robots_data_is_refused_by_attach_and_load(
    state_policy, estimator, tmp_path, panda, xarm
):
    assert "robot" in json.loads((estimator / ESTIMATOR_CONFIG).read_text())["provenance"]
    dest = attach(estimator / "pose_estimator.safetensors", state_policy, tmp_path / "camera")
    load_policy(dest, panda, device="cpu")  # the synthetic data record no robot: nothing differs

    other = tmp_path / "other-estimator"
    shutil.copytree(estimator, other)
    raw = json.loads((other / ESTIMATOR_CONFIG).read_text())
    raw["provenance"]["robot"] = dataclasses.replace(
        xarm.robot.identity, joint_names=panda.robot.identity.joint_names
    ).to_dict()  # recorded: compared field by field
    (other / ESTIMATOR_CONFIG).write_text(json.dumps(raw))
    with pytest.raises(
        ValueError,
        match=r"learnt from another robot's data than .*config\.json: robot\.name "
        r"'dual_xarm7' in the estimator, 'dual_panda' in the policy$",
    ):
        attach(other / "pose_estimator.safetensors", state_policy, tmp_path / "refused")
    assert not (tmp_path / "refused").exists()
    # Put beside the policy by hand, it is refused when the pair loads.
    shutil.copy(other / ESTIMATOR_CONFIG, dest / ESTIMATOR_CONFIG)
    with pytest.raises(
        CheckpointError,
        match=r"config\.json: does not match the config: its pose estimator learnt from another "
        r"robot's data: robot\.name 'dual_xarm7' in the estimator, 'dual_panda' now$",
    ):
        load_policy(dest, panda, device="cpu")

    raw["provenance"].pop("robot")  # an estimator from before identities: its kinematics
    raw["config"]["kinematics"] = ["robot=dual_xarm7", "scene=workstation1"]
    (other / ESTIMATOR_CONFIG).write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=r"robot\.name 'dual_xarm7' in the estimator"):
        attach(other / "pose_estimator.safetensors", state_policy, tmp_path / "refused")


def test_init_from_a_checkpoint_of_another_robot_is_refused(state_policy, tmp_path, xarm, capsys):
    """Fine-tuning starts from weights that mean the same commands: a dual-Panda policy is no
    start for the xArm7 pair, though both take 16 commands and the model configs agree."""
    identity = xarm.robot.identity
    recorded = make_dataset(tmp_path / "xarm-data", episodes_per_task=1)
    sidecar = recorded / "meta" / "switchvla.json"
    raw = json.loads(sidecar.read_text())
    raw["spec"].update(
        robot_type=identity.name, joint_names=list(identity.joint_names), robot=identity.to_dict()
    )
    sidecar.write_text(json.dumps(raw))
    run = tmp_path / "run"
    args = command(recorded, run, 2, "policy.observation=state", "robot=dual_xarm7")
    assert train_policy([*args, f"train.init_from={state_policy}"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"error: train.init_from={state_policy} was trained on another robot:")
    assert "robot.name 'dual_panda' in the checkpoint, 'dual_xarm7' robot=dual_xarm7" in error


def test_a_served_policy_for_another_robot_is_refused(panda, xarm):
    from switchvla.policies.remote.protocol import RemotePolicyError, ServedMetadata
    from switchvla.policies.remote.setup import check_served

    served = ServedMetadata.for_config(panda, policy="p", identity="x", cameras=[])
    assert served.robot == panda.robot.identity.to_dict()
    check_served(served, panda, "ws://h:1")
    with pytest.raises(
        RemotePolicyError, match=r"it acts for another robot: robot\.name 'dual_panda' served"
    ):
        check_served(served, xarm, "ws://h:1")
    older = dataclasses.replace(served, robot=None)  # a server from before robot identities
    with pytest.raises(RemotePolicyError, match="it commands"):
        check_served(older, xarm, "ws://h:1")  # still caught by the command names
