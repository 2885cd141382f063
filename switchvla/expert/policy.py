"""The switching expert behind the common policy interface (the upper bound in evaluations)."""

from __future__ import annotations

import logging
import time

import numpy as np

from robots.description import RobotConfig
from switchvla.expert.motion import ArmSolver, UnreachableError
from switchvla.expert.oracle import ADVANCE, ROLLBACK, ScriptedExpert
from switchvla.policies.interface import PolicyOutput
from switchvla.sim.observation import Observation
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.spec import TaskSpec, find_task

log = logging.getLogger(__name__)


class ExpertPolicy:
    """Maps each instruction to its task (exact text, name, id, or a given alias) and lets the
    scripted expert start it, or switch to it with the expected behaviour."""

    def __init__(
        self,
        robot: RobotConfig,
        scene: SceneConfig,
        tasks: tuple[TaskSpec, ...],
        solver: ArmSolver,
        seed: int = 0,
        aliases: dict[str, str] | None = None,
    ) -> None:
        self.robot, self.scene, self.tasks, self.solver = robot, scene, tasks, solver
        self.seed, self.aliases = seed, dict(aliases or {})
        self.targets = {task.target for task in self.tasks}
        self.reset()

    def reset(self) -> None:
        self.expert = ScriptedExpert(
            self.robot, self.scene, self.solver, np.random.default_rng(self.seed)
        )
        self.instruction: str | None = None
        self.transition: int | None = None

    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        started = time.perf_counter()
        if instruction != self.instruction:
            task = find_task(self.tasks, self.aliases.get(instruction, instruction))
            try:
                if self.instruction is None:
                    self.expert.start(task, observation)
                else:
                    self.expert.switch(task, observation)
            except UnreachableError as error:
                # No plan: hold still (the judge will call it a halt) rather than crash a run.
                log.warning("expert cannot plan %s: %s", task.name, error)
                self.expert.hold()
            self.instruction = instruction
        action = self.expert.act(observation)
        # Contact of any gripper with any task's object: while it puts back what the previous
        # task had picked, the expert is in contact although not with the new task's target.
        touching = any(
            self.targets & set(contacts) for contacts in observation.gripper_contacts.values()
        )
        behavior = self.expert.behavior
        return PolicyOutput(
            action=action,
            behavior=behavior,
            contact_probability=float(touching),
            timing_ms={"step": (time.perf_counter() - started) * 1e3},
            info={"rollback": behavior == ROLLBACK, "advance": behavior == ADVANCE},
        )
