"""Reopening a gripper that closed on nothing beside its object (real Pinocchio TCPs; the
wrapped policy is a recorder that always commands the grippers closed)."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.policies.interface import PolicyOutput
from switchvla.policies.loading import regrasp
from switchvla.runtime.additions import ComposedPolicy
from switchvla.runtime.regrasp import Regrasp, RegraspSettings
from switchvla.sim.observation import Observation

PICK = "pick up tissue place on plate"


class ClosingPolicy:
    """Commands every gripper closed; counts the drops of its queued chunks (`Replanning`)."""

    def __init__(self, command: np.ndarray) -> None:
        self.command = command
        self.c_pre = 1.0
        self.drops = 0

    def reset(self) -> None:
        pass

    def interrupt(self, *, drop_queued: bool, contact: float | None) -> None:
        self.drops += int(drop_queued)
        if contact is not None:
            self.c_pre = contact

    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        return PolicyOutput(action=self.command.copy(), behavior=0, contact_probability=1.0)


@pytest.fixture(scope="module")
def config():
    return load_config(["scene=workstation2"])


@pytest.fixture()
def rig(config):
    robot = config.robot
    closed = robot.home_command.astype(float)
    closed[robot.gripper_indices] = 0.0
    addition = regrasp(config)
    assert isinstance(addition, Regrasp)
    return ComposedPolicy(ClosingPolicy(closed), [addition]), closed


def observation(config, joints: np.ndarray, tissue_xyz: np.ndarray) -> Observation:
    poses = {o.name: np.array([0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0]) for o in config.scene.objects}
    poses["tissue"] = np.array([*tissue_xyz, 1.0, 0.0, 0.0, 0.0])
    return Observation(
        step=0,
        time_s=0.0,
        images={},
        joint_positions=joints,
        object_poses=poses,
        articulations={},
        gripper_contacts={},
    )


def right_tcp(policy, joints) -> np.ndarray:
    return policy.addition(Regrasp).kinematics.tcp_positions(joints)[1]


def test_an_empty_grasp_beside_the_object_is_reopened_then_handed_back(config, rig):
    policy, closed = rig
    g = config.robot.gripper_indices[1]  # the right arm's
    opened = float(config.robot.command_upper[g])
    near = right_tcp(policy, closed) + [0.0, 0.02, -0.03]  # the tissue 3.6 cm from the TCP
    actions = [policy.step(observation(config, closed, near), PICK).action for _ in range(3)]
    assert [a[g] for a in actions] == [0.0, 0.0, opened]  # the third step confirms
    assert policy.policy.drops == 1  # the chunks planned for carrying are dropped
    assert policy.policy.c_pre == 0.0
    opening = closed.copy()
    opening[g] = opened
    outputs = [policy.step(observation(config, opening, near), PICK) for _ in range(5)]
    assert all(o.action[g] == opened for o in outputs)
    assert outputs[-1].info["regrasp_arms"] == [1]
    assert policy.policy.drops == 2  # handed back: the chunks planned while reopening go too
    assert policy.step(observation(config, opening, near), PICK).action[g] == 0.0  # policy's


def test_a_grasp_that_holds_something_or_far_from_the_objects_is_left_alone(config, rig):
    policy, closed = rig
    g = config.robot.gripper_indices[1]
    holding = closed.copy()
    holding[g] = 0.02  # the narrowest object keeps the fingers 2.2 cm apart
    near = right_tcp(policy, closed) + [0.0, 0.0, -0.03]
    far = right_tcp(policy, closed) + [0.0, 0.0, -0.3]
    for joints, tissue in ((holding, near), (closed, far)):
        policy.reset()
        for _ in range(10):
            assert policy.step(observation(config, joints, tissue), PICK).action[g] == 0.0


def test_retries_are_bounded_per_instruction(config, rig):
    policy, closed = rig
    g = config.robot.gripper_indices[1]
    near = right_tcp(policy, closed) + [0.0, 0.0, -0.03]
    recovery = policy.addition(Regrasp)
    limit = recovery.settings.max_retries
    tries = 0
    for _ in range(limit + 2):
        commands = [
            policy.step(observation(config, closed, near), PICK).action[g] for _ in range(3)
        ]
        if commands[-1] > 0:
            tries += 1
            recovery.arms[1].reopening = False  # as if it had opened and closed again
    assert tries == limit
    other = policy.step(observation(config, closed, near), "pick up red gum place on plate")
    assert other.action[g] > 0 and recovery.retries == 1  # a new instruction: its own count


@pytest.mark.parametrize(
    "raw, message",
    [
        ({"radius": 1.0}, r"unknown fields \['radius'\]"),
        ({"near_m": 0.0}, "near_m must be > 0"),
        ({"max_retries": -1}, "max_retries must be >= 0"),
        ({"open_fraction": 1.0}, r"open_fraction must be in \(0, 1\)"),
    ],
)
def test_bad_settings_name_the_field(raw, message):
    with pytest.raises(ValueError, match=message):
        RegraspSettings.from_dict(raw)


def test_off_in_the_config_there_is_no_regrasp():
    off = load_config(["scene=workstation2", "recovery.regrasp.enabled=false"])
    assert regrasp(off) is None
