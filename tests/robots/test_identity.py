"""The robot identity: made from every robot config, read back from its JSON form, and from the
`robot:` section a run's training config holds (what checkpoints made before identities were
record); differences name each field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from robots.identity import RobotIdentity, describe
from switchvla.config import group_choices, load_config

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def identities() -> dict[str, RobotIdentity]:
    return {name: load_config([f"robot={name}"]).robot.identity for name in group_choices("robot")}


def test_every_robot_has_an_identity_that_round_trips(identities):
    for name, identity in identities.items():
        robot = load_config([f"robot={name}"]).robot
        assert identity.name == name
        assert identity.joint_names == robot.command_names
        assert [m.arm for m in identity.mounts] == [a.name for a in robot.arms]
        assert RobotIdentity.from_dict(identity.to_dict()) == identity
        assert RobotIdentity.from_section(load_config([f"robot={name}"]).raw["robot"]) == identity


def test_differences_name_each_field_and_describe_keeps_one_line(identities):
    panda, xarm = identities["dual_panda"], identities["dual_xarm7"]
    assert panda.differences(panda) == []
    assert [name for name, _, _ in panda.differences(xarm)] == ["name", "joint_names"]
    moved = load_config(["robot.arms.left.base_rpy=[0.0,0.0,0.1]"]).robot.identity
    assert panda.differences(moved) == [("mounts.left.base_rpy", [0.0, 0.0, 0.0], [0.0, 0.0, 0.1])]
    line = describe(panda.differences(xarm), "in the checkpoint", "now")
    assert line == (
        "robot.name 'dual_panda' in the checkpoint, 'dual_xarm7' now; robot.joint_names "
        "(16 vs 16) differ from #0: 'left/panda_joint1' in the checkpoint, 'left/joint1' now"
    )


def test_the_shipped_training_configs_name_the_dual_panda(identities):
    for config in sorted((ROOT / "checkpoints").glob("*/config.yaml")):
        section = yaml.safe_load(config.read_text())["robot"]
        assert RobotIdentity.from_section(section) == identities["dual_panda"], config


def test_a_bad_record_is_refused():
    with pytest.raises(ValueError, match=r"lacks \['joint_names', 'mounts', 'gripper'\]"):
        RobotIdentity.from_dict({"name": "dual_panda"})
    with pytest.raises(ValueError, match="needs 3 values"):
        RobotIdentity.from_dict(
            {
                "name": "r",
                "joint_names": ["a"],
                "mounts": {"left": {"base_xyz": [0, 0], "base_rpy": [0, 0, 0]}},
                "gripper": {"joint": "g", "command_units": "m"},
            }
        )
