"""Noise injected into the expert's executed commands (DART, Laskey et al. 2017).

Demonstrations that always sit exactly on the plan never show a policy what to do when it is
a few centimetres off, and a learned policy always is: measured on workstation1, the first
trained policy descended on the lemon 3.5 cm off to the side, bumped it and closed on air,
then stood still. With noise, the *executed* command is the plan plus a smooth random offset,
the robot (and every camera) sees the perturbed state, and the *recorded* action stays the
plan: each frame then pairs an off-plan observation with the command that leads back to the plan.

The offset is an Ornstein-Uhlenbeck process per joint of the task's arm (stationary standard
deviation `sigma` rad, correlation time `tau` s). It acts only while the plan holds the gripper
fully open, and fades to zero over `fade_s` before and after every gripper change, so grasps
and releases happen on the plan and the demonstration still succeeds. The fingers clear a
coke bottle by ~7 mm a side on the way down: with a 1 s fade 21 of 33 coke demonstrations
failed (the open fingers knocked the bottle over during the descent), with 2 s 10 of 10
succeeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseSettings:
    sigma: float = 0.02  # rad, stationary std of each joint's offset
    tau: float = 0.7  # s, correlation time
    fade_s: float = 2.0  # s, ramp to zero around gripper changes

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma) and self.sigma >= 0):
            raise ValueError(f"noise sigma must be >= 0 rad, got {self.sigma}")
        if not (self.tau > 0 and self.fade_s >= 0):
            raise ValueError(
                f"noise tau must be > 0 s and fade_s >= 0 s, got {self.tau}, {self.fade_s}"
            )


class ExecutionNoise:
    """One episode's noise: `perturb(command, upcoming)` once per control step."""

    def __init__(
        self,
        settings: NoiseSettings,
        joints: slice,
        gripper: int,
        gripper_open: float,
        dt: float,
        rng: np.random.Generator,
    ) -> None:
        """`joints`: the arm's slice of the command; `gripper`: its gripper's index, fully open
        at `gripper_open`."""
        self.settings, self.joints, self.gripper, self.rng = settings, joints, gripper, rng
        self.gripper_open = float(gripper_open)
        self.decay = float(np.exp(-dt / settings.tau))
        self.fade_steps = max(1, int(round(settings.fade_s / dt)))
        n = joints.stop - joints.start
        self.state = settings.sigma * rng.standard_normal(n)
        self.since_change = self.fade_steps  # the episode starts at rest: full noise allowed
        self.last_gripper: float | None = None

    def gate(self, current: float, upcoming: np.ndarray) -> float:
        """1 away from gripper changes, ramping linearly to 0 at one; 0 unless fully open."""
        if self.last_gripper is not None and abs(current - self.last_gripper) > 1e-4:
            self.since_change = 0
        else:
            self.since_change += 1
        self.last_gripper = current
        changes = np.flatnonzero(np.abs(np.asarray(upcoming) - current) > 1e-4)
        until = int(changes[0]) + 1 if len(changes) else self.fade_steps
        if current < self.gripper_open - 1e-3:
            return 0.0
        return float(min(self.since_change, until, self.fade_steps) / self.fade_steps)

    def perturb(self, command: np.ndarray, upcoming: np.ndarray) -> np.ndarray:
        """`command` plus the gated offset on the arm's joints; `upcoming` holds the full
        commands of the next steps of the plan (any number, the fade looks that far)."""
        s = self.settings
        self.state = self.decay * self.state + s.sigma * np.sqrt(
            1.0 - self.decay**2
        ) * self.rng.standard_normal(self.state.shape)
        upcoming = np.asarray(upcoming).reshape(-1, len(command))[: self.fade_steps]
        weight = self.gate(float(command[self.gripper]), upcoming[:, self.gripper])
        out = np.array(command, dtype=float)
        out[self.joints] += weight * self.state
        return out
