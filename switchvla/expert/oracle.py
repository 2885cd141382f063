"""The scripted expert as a policy: follows a plan step by step and re-plans at a switch.

It is both the demonstrator (no switch) and the switching oracle the learned policies are
compared with. Each emitted step carries the behaviour it belongs to (forward, rollback,
advance), the labels a perfect SwitchVLA policy would predict.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from itertools import islice

import numpy as np

from robots.description import RobotConfig
from switchvla.expert.motion import ArmSolver
from switchvla.expert.scripts import TaskScripts, Variation
from switchvla.sim.observation import Observation
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.spec import TaskSpec

FORWARD, ROLLBACK, ADVANCE = 0, 1, 2
BEHAVIOR_NAMES = ("forward", "rollback", "advance")


@dataclass
class _Segment:
    targets: np.ndarray
    behavior: int
    task: TaskSpec


class ScriptedExpert:
    def __init__(
        self,
        robot: RobotConfig,
        scene: SceneConfig,
        solver: ArmSolver,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.robot, self.scene = robot, scene
        self.scripts = TaskScripts(robot, scene, solver)
        self.rng = rng or np.random.default_rng(0)
        self.task: TaskSpec | None = None
        self.origin: np.ndarray | None = None
        self._queue: deque[tuple[np.ndarray, int]] = deque()
        self._last: np.ndarray | None = None
        self.behavior = FORWARD

    # --- commands ----------------------------------------------------------------------------
    def start(self, task: TaskSpec, obs: Observation, open_steps: int | None = None) -> None:
        """Plan `task` from the current state; `open_steps` sets how slowly the plan's first
        gripper opening runs (None: the variation's)."""
        self.task = task
        self.origin = self._target_state(task, obs)
        command = self._current_command(obs)
        variation = Variation.sample(self.rng)
        if open_steps is not None:
            variation = replace(variation, open_steps=open_steps)
        plan = self.scripts.forward(task, obs, command, variation)
        self._queue = deque((target, FORWARD) for target in plan)

    def switch(self, new_task: TaskSpec, obs: Observation) -> str:
        """A new instruction arrives: behave as the method prescribes, then do `new_task`.

        Returns the behaviour chosen for the transition ("advance" or "rollback").
        """
        if self.task is None:
            self.start(new_task, obs)
            return "advance"
        old = self.task
        command = self._current_command(obs)
        variation = Variation.sample(self.rng)
        arm = self.robot.arm_index(old.arm)
        holding = old.target in obs.gripper_contacts.get(old.arm, frozenset())
        if holding:
            transition = self.scripts.put_back(old, obs, command, self.origin, variation)
            behavior = ROLLBACK
        else:
            transition = self.scripts.advance(command, arm, variation)
            behavior = ADVANCE
        after = transition[-1] if len(transition) else command
        self.task = new_task
        self.origin = self._target_state(new_task, obs)
        plan = self.scripts.forward(new_task, obs, after, Variation.sample(self.rng))
        self._queue = deque([(t, behavior) for t in transition] + [(t, FORWARD) for t in plan])
        return BEHAVIOR_NAMES[behavior]

    def hold(self) -> None:
        """Drop the plan: keep the last target (used when no plan could be made)."""
        self._queue.clear()

    def act(self, obs: Observation) -> np.ndarray:
        """The next joint target; holds the last one when the plan is done."""
        if self._queue:
            target, self.behavior = self._queue.popleft()
            self._last = target
        elif self._last is None:
            self._last = obs.joint_positions.copy()
        return self._last.copy()

    def upcoming(self, n: int) -> np.ndarray:
        """The next `n` (or fewer) queued targets, without consuming them."""
        targets = [target for target, _ in islice(self._queue, n)]
        if targets:
            return np.stack(targets)
        return np.zeros((0, 0 if self._last is None else len(self._last)))

    @property
    def done(self) -> bool:
        return not self._queue

    @property
    def remaining_steps(self) -> int:
        return len(self._queue)

    # --- helpers -----------------------------------------------------------------------------
    def _current_command(self, obs: Observation) -> np.ndarray:
        """Plan from the last commanded target (what the servos track), not the measured
        state, so a re-plan continues the reference without a jump."""
        return self._last.copy() if self._last is not None else obs.joint_positions.copy()

    @staticmethod
    def _target_state(task: TaskSpec, obs: Observation) -> np.ndarray:
        if task.kind == "slide_open":
            return np.array([obs.articulations[task.target]])
        return obs.object_poses[task.target].copy()
