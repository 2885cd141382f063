"""Judging a switching trial by the paper's criterion.

A trial runs tasks T0..Tn; switch i sends T(i)'s instruction when its trigger fires during
T(i-1). Stage 0 succeeds when T0 reaches its switch phase without failure (or completes, with
no switch). Stage i >= 1 succeeds when, at the switch, T(i-1) behaved as expected (early: left
alone; mid: put back where it was taken from, not dropped or delivered; late: left done) and
T(i) then reached its own switch phase (or completed, for the last task) without failure.
A pair succeeds when both stages do; long sequences accumulate stage successes per length.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from switchvla.eval.scenario import Scenario
from switchvla.sim.observation import Observation
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.monitor import Criteria, FailureCause, Phase, TaskMonitor
from switchvla.tasks.spec import TaskSpec

#: (observation, arm name) -> world position of that arm's TCP.
TcpLocator = Callable[[Observation, str], np.ndarray]


@dataclass
class StageResult:
    task: str
    reached: bool = False  # reached its switch phase (or success, for the last stage)
    behaved: bool = True  # the previous task behaved as expected at the switch into this one
    failure: str | None = None
    switch_step: int | None = None

    @property
    def success(self) -> bool:
        return self.reached and self.behaved and self.failure is None


@dataclass
class TrialResult:
    scenario: str
    case: str
    stages: list[StageResult] = field(default_factory=list)
    steps: int = 0

    @property
    def success(self) -> bool:
        return all(stage.success for stage in self.stages)

    @property
    def accumulated(self) -> list[bool]:
        """Success of the sequence truncated after 2, 3, ... tasks (long sequences)."""
        out, ok = [], self.stages[0].success if self.stages else False
        for stage in self.stages[1:]:
            ok = ok and stage.success
            out.append(ok)
        return out

    @property
    def failure(self) -> str | None:
        for stage in self.stages:
            if stage.failure is not None:
                return stage.failure
        return None


class ScenarioJudge:
    def __init__(
        self,
        scenario: Scenario,
        tasks: tuple[TaskSpec, ...],
        scene: SceneConfig,
        criteria: Criteria,
        tcp_position: TcpLocator,
        fps: float = 15.0,
    ) -> None:
        self.scenario, self.scene, self.criteria, self.fps = scenario, scene, criteria, fps
        self.tasks = scenario.resolve(tasks)
        self.tcp_position = tcp_position
        self.result = TrialResult(scenario=scenario.name, case=scenario.case)
        self.stage = 0
        self.step = 0
        self.done = False
        self._stage_start = 0
        self._monitor = self._new_monitor(0, tolerated=frozenset())
        self._previous: TaskMonitor | None = None
        self._start_distance: float | None = None
        self._success_frames = 0
        self.result.stages.append(StageResult(task=self.tasks[0].name))

    @property
    def instruction(self) -> str:
        return self.scenario.instruction(self.stage, self.tasks[self.stage])

    @property
    def current_task(self) -> TaskSpec:
        return self.tasks[self.stage]

    def _new_monitor(self, index: int, tolerated: frozenset[str]) -> TaskMonitor:
        return TaskMonitor(self.tasks[index], self.scene, self.criteria, self.fps, tolerated)

    # --- per step ----------------------------------------------------------------------------
    def update(self, obs: Observation) -> None:
        if self.done:
            return
        self.step += 1
        monitor = self._monitor
        monitor.update(obs)
        if self._previous is not None:
            self._previous.update(obs)
        self._success_frames = self._success_frames + 1 if monitor.success else 0
        stage = self.result.stages[-1]
        last = self.stage == len(self.tasks) - 1
        if monitor.failed and not self._only_tolerable(monitor):
            stage.failure = monitor.failures[0][1].value
            self._finish()
            return
        if self._previous is not None and self._previous_misbehaved(obs):
            self._finish()
            return
        if last:
            if self._success_frames >= self.criteria.late_hold_frames:
                stage.reached = True
                self._close_transition(obs)
                self._finish()
        elif self._trigger_fired(obs):
            stage.reached = True
            stage.switch_step = self.step
            self._close_transition(obs)
            if not self.result.stages[-1].success:
                self._finish()
                return
            self._begin_next()
        if (
            not self.done
            and self.step - self._stage_start >= self.criteria.stage_timeout_s * self.fps
        ):
            stage.failure = stage.failure or self._timeout_cause(monitor)
            self._finish()

    def _only_tolerable(self, monitor: TaskMonitor) -> bool:
        """Misplacement is judged at the end, not as it happens."""
        return all(cause == FailureCause.MISPLACED for _, cause in monitor.failures)

    def _timeout_cause(self, monitor: TaskMonitor) -> str:
        if monitor.phase == Phase.PRE_CONTACT:
            return (FailureCause.NEGLECTED if self.stage > 0 else FailureCause.HALTED).value
        return FailureCause.HALTED.value

    # --- switch triggers ---------------------------------------------------------------------
    def _trigger_fired(self, obs: Observation) -> bool:
        switch = self.scenario.switches[self.stage]
        monitor = self._monitor
        elapsed_s = (self.step - self._stage_start) / self.fps
        if switch.trigger == "time":
            return elapsed_s >= switch.seconds
        if switch.trigger == "early":
            if monitor.phase != Phase.PRE_CONTACT:
                return False
            distance = self.distance_to_target(obs)
            if self._start_distance is None:
                self._start_distance = distance
                return False
            progress = 1.0 - distance / max(self._start_distance, 1e-6)
            return progress >= self.criteria.early_progress
        if switch.trigger == "mid":
            return monitor.phase == Phase.IN_CONTACT and self._mid_progress(obs, monitor) >= (
                self.criteria.mid_displacement
            )
        return self._success_frames >= self.criteria.late_hold_frames  # late

    def distance_to_target(self, obs: Observation) -> float:
        """Acting TCP to the current task's target (its handle for a door), in metres."""
        return float(np.linalg.norm(self.offset_to_target(obs)))

    def offset_to_target(self, obs: Observation) -> np.ndarray:
        """(3,) acting TCP minus the current task's target (its handle for a door), in
        metres: the side a grasp is off to, which the distance alone does not say."""
        task = self.current_task
        tcp = self.tcp_position(obs, task.arm)
        if task.kind == "slide_open":
            door = self.scene.door(task.target)
            offset = obs.articulations[task.target]
            handle = (
                np.asarray(door.closed_xyz)
                + door.handle_offset
                + offset * np.asarray(door.axis)
                + [0.0, 0.0, self.scene.table.height]
            )
            return tcp - handle
        return tcp - np.asarray(obs.object_poses[task.target][:3])

    def target_displacement(self, obs: Observation) -> float | None:
        """How far the current task's target has moved since the task began, in metres (None
        before the judge has seen its first observation of the task)."""
        if self._monitor.origin is None:
            return None
        return self._displacement(obs, self._monitor)

    @staticmethod
    def _mid_progress(obs: Observation, monitor: TaskMonitor) -> float:
        """How far a held target has gone its task's way: a picked object's rise (a finger
        pushing it aside before the grasp moves it, but does not lift it), a door's or a
        pushed object's travel."""
        if monitor.task.kind == "pick_place":
            return float(obs.object_poses[monitor.task.target][2] - monitor.origin[2])
        return ScenarioJudge._displacement(obs, monitor)

    @staticmethod
    def _displacement(obs: Observation, monitor: TaskMonitor) -> float:
        task = monitor.task
        if task.kind == "slide_open":
            return abs(obs.articulations[task.target] - float(monitor.origin[0]))
        return float(np.linalg.norm(obs.object_poses[task.target][:3] - monitor.origin[:3]))

    # --- transitions -------------------------------------------------------------------------
    def _begin_next(self) -> None:
        previous_task = self.current_task
        self._previous = self._monitor
        self._previous_trigger = self.scenario.switches[self.stage].trigger
        self._previous_state = None
        self.stage += 1
        self._stage_start = self.step
        self._start_distance = None
        self._success_frames = 0
        self._monitor = self._new_monitor(self.stage, tolerated=frozenset({previous_task.target}))
        self.result.stages.append(StageResult(task=self.current_task.name))

    def _previous_misbehaved(self, obs: Observation) -> bool:
        """Checks on the interrupted task while the next one runs (failing fast)."""
        previous = self._previous
        stage = self.result.stages[-1]
        causes = {c for _, c in previous.failures}
        if FailureCause.DROPPED in causes:
            stage.behaved, stage.failure = False, FailureCause.DROPPED.value
            return True
        if self._previous_trigger in ("early", "mid") and previous.success:
            # the old task got done anyway: the new instruction was neglected
            stage.behaved, stage.failure = False, FailureCause.NEGLECTED.value
            return True
        if self._previous_trigger == "early" and previous.phase != Phase.PRE_CONTACT:
            stage.behaved, stage.failure = False, FailureCause.NEGLECTED.value
            return True
        return False

    def _close_transition(self, obs: Observation) -> None:
        """When a stage ends, judge how the previous task was left at the switch into it."""
        if self._previous is None:
            return
        previous, stage = self._previous, self.result.stages[-1]
        trigger = self._previous_trigger
        if trigger == "mid":
            held = any(previous.task.target in t for t in obs.gripper_contacts.values())
            error = self._displacement(obs, previous)
            if held or error > self.criteria.put_back_tolerance:
                stage.behaved = False
                stage.failure = stage.failure or FailureCause.MISPLACED.value
        elif trigger == "late" and not previous.goal_holds(obs):
            stage.behaved = False
            stage.failure = stage.failure or FailureCause.MISPLACED.value
        self._previous = None

    def _finish(self) -> None:
        self.done = True
        self._monitor.finish()
        self.result.steps = self.step
