"""Reopen a gripper that closed on nothing beside the object it was picking: a second try.

A pick fails most often at the grasp: the hand arrives 1-2 cm off a box whose sides leave
1-1.2 cm of finger clearance, a finger lands on it, the gripper closes beside it. The
demonstrations never show a closed, empty hand, so the contact head then reads 1.0, the
policy lifts as if carrying and hovers until the trial halts (docs/experiments/20-regrasp.md).
Demonstrations of such recoveries did not teach it: beside an object
a closed hand looks the same to the cameras whether it holds it or not. The finger width
tells: no object the robot picks holds its fingers under `empty_m` apart.

So around the policy, per arm: a gripper measured and commanded under `empty_m` for
`confirm_steps` steps with its TCP within `near_m` of a picked object (where the policy sees
it) closed on nothing. It is commanded open, the policy's queued chunks (planned for
carrying) are dropped and its previous contact set to 0, and once it has been open
`open_steps` steps the policy has the arm again: the scene now looks like an approach, and
the policy approaches. At most `max_retries` a step's instruction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robots.pinocchio_model import RobotKinematics
from switchvla.fields import typed_fields
from switchvla.policies.interface import PolicyOutput, Replanning
from switchvla.runtime.additions import Addition
from switchvla.sim.observation import Observation


@dataclass(frozen=True)
class RegraspSettings:
    """`configs/recovery/default.yaml`, `regrasp:`."""

    enabled: bool = True
    empty_m: float = 0.005
    near_m: float = 0.10
    confirm_steps: int = 3
    open_steps: int = 5
    open_fraction: float = 0.85
    max_retries: int = 3

    @staticmethod
    def from_dict(raw: dict[str, Any] | None) -> RegraspSettings:
        settings = RegraspSettings(**typed_fields(raw or {}, RegraspSettings, "recovery.regrasp"))
        for name in ("empty_m", "near_m", "confirm_steps", "open_steps"):
            if not getattr(settings, name) > 0:
                raise ValueError(f"recovery.regrasp.{name} must be > 0")
        if settings.max_retries < 0:
            raise ValueError("recovery.regrasp.max_retries must be >= 0")
        if not 0.0 < settings.open_fraction < 1.0:
            raise ValueError("recovery.regrasp.open_fraction must be in (0, 1)")
        return settings


class _Arm:
    """One arm's regrasp state."""

    def __init__(self) -> None:
        self.empty_steps = 0  # steps in a row closed on nothing near a picked object
        self.reopening = False
        self.open_steps = 0  # steps open since the reopening began


class Regrasp(Addition):
    """Empty grasps reopened, as an addition after the policy (`act`).

    `picked`: the objects a hand picks (pick-and-place targets); `kinematics`: the robot's
    model, for its TCPs; `gripper_indices` / `gripper_open`: each arm's gripper entry of the
    joints and the action, and its fully open command; `gripper_closed`: its closed command
    (the gripper config's, 0 for the Panda), from which `empty_m` and `open_fraction` count.
    The policy must be `Replanning`."""

    name = "regrasp"

    def __init__(
        self,
        settings: RegraspSettings,
        picked: tuple[str, ...],
        kinematics: RobotKinematics,
        gripper_indices: list[int],
        gripper_open: np.ndarray,
        gripper_closed: np.ndarray | None = None,
    ) -> None:
        self.settings = settings
        self.picked = tuple(picked)
        self.kinematics = kinematics
        self.gripper_indices = list(gripper_indices)
        self.gripper_open = np.asarray(gripper_open, dtype=float)
        closed = np.zeros_like(self.gripper_open) if gripper_closed is None else gripper_closed
        self.gripper_closed = np.asarray(closed, dtype=float)
        self.reset()

    def reset(self) -> None:
        self.arms = [_Arm() for _ in self.gripper_indices]
        self.retries = 0
        self.instruction: str | None = None

    def act(
        self,
        observation: Observation,
        instruction: str,
        output: PolicyOutput,
        policy: Replanning,
    ) -> PolicyOutput:
        """`observation` is what the policy saw: the objects are where it sees them."""
        if instruction != self.instruction:
            self.instruction, self.retries = instruction, 0
        seen = observation.object_poses
        objects = np.array([seen[n][:3] for n in self.picked if n in seen], dtype=float)
        joints = np.asarray(observation.joint_positions, dtype=float)
        tcps = self.kinematics.tcp_positions(joints)
        action = np.array(output.action, dtype=float)
        s = self.settings
        reopened = []
        for k, (arm, g) in enumerate(zip(self.arms, self.gripper_indices, strict=True)):
            if not arm.reopening:
                near = len(objects) and np.linalg.norm(objects - tcps[k], axis=1).min() < s.near_m
                closed = self.gripper_closed[k]
                empty = joints[g] - closed < s.empty_m and action[g] - closed < s.empty_m and near
                arm.empty_steps = arm.empty_steps + 1 if empty else 0
                if arm.empty_steps >= s.confirm_steps and self.retries < s.max_retries:
                    arm.reopening, arm.open_steps, arm.empty_steps = True, 0, 0
                    self.retries += 1
                    # The queued chunks were planned for carrying; the contact said held.
                    policy.interrupt(drop_queued=True, contact=0.0)
            if arm.reopening:
                action[g] = self.gripper_open[k]
                policy.interrupt(drop_queued=False, contact=0.0)
                span = self.gripper_open[k] - self.gripper_closed[k]
                if joints[g] >= self.gripper_closed[k] + s.open_fraction * span:
                    arm.open_steps += 1
                if arm.open_steps >= s.open_steps:  # open: the policy approaches anew
                    arm.reopening = False
                    policy.interrupt(drop_queued=True, contact=0.0)
                reopened.append(k)
        output.action = action
        output.info["regrasp_arms"] = reopened
        return output
