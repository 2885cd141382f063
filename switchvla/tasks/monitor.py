"""Following a task through a run: its phase, whether it succeeded, and why it failed.

The phase of a task is read from the simulator's contacts between the acting gripper and the
task's target: pre-contact until the first (debounced) contact, in-contact while it lasts,
post-contact after release. Failure causes are named as in the paper's Figure 6.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum, StrEnum
from typing import Any

import numpy as np

from switchvla.fields import reject_unknown_fields
from switchvla.sim.observation import Observation
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.spec import TaskSpec


class Phase(IntEnum):
    PRE_CONTACT = 0
    IN_CONTACT = 1
    POST_CONTACT = 2


class FailureCause(StrEnum):
    DROPPED = "drop"
    NEGLECTED = "instruction neglect"
    WRONG_PLACE = "advance to a wrong place"
    HALTED = "halt"
    MISPLACED = "misplacement"


@dataclass(frozen=True)
class Criteria:
    contact_enter_frames: int = 2
    contact_exit_frames: int = 3
    place_margin: float = 0.015
    rest_speed: float = 0.03
    lift_height: float = 0.02
    drop_height: float = 0.03
    open_fraction: float = 0.75
    halt_s: float = 4.0
    halt_joint_eps: float = 0.002
    neglect_s: float = 25.0
    early_progress: float = 0.5
    mid_displacement: float = 0.02
    late_hold_frames: int = 8
    put_back_tolerance: float = 0.05
    stage_timeout_s: float = 45.0

    @staticmethod
    def from_dict(raw: dict[str, Any] | None) -> Criteria:
        raw = dict(raw or {})
        reject_unknown_fields(raw, Criteria, "criteria")
        return Criteria(**raw)


class PhaseTracker:
    """Debounced contact of one gripper with one target -> pre / in / post contact."""

    def __init__(self, arm: str, target: str, criteria: Criteria) -> None:
        self.arm, self.target, self.criteria = arm, target, criteria
        self.phase = Phase.PRE_CONTACT
        self._on = self._off = 0

    def update(self, gripper_contacts: dict[str, frozenset[str]]) -> Phase:
        touching = self.target in gripper_contacts.get(self.arm, frozenset())
        self._on, self._off = (self._on + 1, 0) if touching else (0, self._off + 1)
        if self.phase != Phase.IN_CONTACT and self._on >= self.criteria.contact_enter_frames:
            self.phase = Phase.IN_CONTACT
        elif self.phase == Phase.IN_CONTACT and self._off >= self.criteria.contact_exit_frames:
            self.phase = Phase.POST_CONTACT
        return self.phase


# --- goal predicates on a single state -------------------------------------------------------
def on_plate(
    object_pose: np.ndarray, plate_pose: np.ndarray, plate_radius: float, margin: float
) -> bool:
    """The object's centre lies over the plate, inside its rim by `margin`, above its base."""
    horizontal = float(np.hypot(*(object_pose[:2] - plate_pose[:2])))
    return horizontal <= plate_radius - margin and object_pose[2] > plate_pose[2]


def in_zone(
    object_pose: np.ndarray, centre: tuple[float, float], size: tuple[float, float]
) -> bool:
    offset = np.abs(object_pose[:2] - np.asarray(centre))
    return bool(np.all(offset <= 0.5 * np.asarray(size)))


@dataclass
class TaskMonitor:
    """Ingests observations of one task's execution and keeps its verdicts up to date.

    `tolerated` names objects the acting gripper may touch besides the target (e.g. the
    object of the previous task while putting it back); touching anything else is a
    `WRONG_PLACE` failure.
    """

    task: TaskSpec
    scene: SceneConfig
    criteria: Criteria
    fps: float = 15.0
    tolerated: frozenset[str] = frozenset()
    phase: Phase = Phase.PRE_CONTACT
    success: bool = False
    failures: list[tuple[int, FailureCause]] = field(default_factory=list)
    origin: np.ndarray | None = None  # the target's pose when monitoring started
    steps: int = 0
    _tracker: PhaseTracker | None = None
    _previous: Observation | None = None
    _still_steps: int = 0
    _lifted: bool = False
    _pre_contact_steps: int = 0

    def __post_init__(self) -> None:
        self._tracker = PhaseTracker(self.task.arm, self.task.target, self.criteria)

    # --- per step ----------------------------------------------------------------------------
    def update(self, obs: Observation) -> None:
        if self.origin is None:
            self.origin = self._target_pose(obs)
        previous_phase = self.phase
        self.phase = self._tracker.update(obs.gripper_contacts)
        self._check_wrong_place(obs)
        self._check_drop(obs, previous_phase)
        self.success = self._goal_reached(obs)
        self._check_halt(obs)
        self._check_neglect()
        self._previous = obs
        self.steps += 1

    def _target_pose(self, obs: Observation) -> np.ndarray:
        if self.task.kind == "slide_open":
            return np.array([obs.articulations[self.task.target]])
        return obs.object_poses[self.task.target].copy()

    def _fail(self, cause: FailureCause) -> None:
        if cause not in {c for _, c in self.failures}:
            self.failures.append((self.steps, cause))

    def _speed(self, obs: Observation, name: str) -> float:
        if self._previous is None:
            return 0.0
        moved = obs.object_poses[name][:3] - self._previous.object_poses[name][:3]
        return float(np.linalg.norm(moved)) * self.fps

    def _held(self, obs: Observation) -> bool:
        return any(self.task.target in touching for touching in obs.gripper_contacts.values())

    # --- success -----------------------------------------------------------------------------
    def _goal_reached(self, obs: Observation, settled: bool = True) -> bool:
        """The task's goal holds in `obs`; with `settled`, also released and at rest."""
        kind, criteria = self.task.kind, self.criteria
        if kind == "slide_open":
            door = self.scene.door(self.task.target)
            opening = obs.articulations[self.task.target] - door.travel[0]
            wide = opening >= criteria.open_fraction * (door.travel[1] - door.travel[0])
            return wide and not (settled and self._held(obs))
        pose = obs.object_poses[self.task.target]
        moving = self._held(obs) or self._speed(obs, self.task.target) > criteria.rest_speed
        if settled and moving:
            return False
        if kind == "pick_place":
            plate = self.scene.object(self.task.destination)
            return on_plate(
                pose, obs.object_poses[plate.name], plate.size[0], criteria.place_margin
            )
        zone = self.scene.zone(self.task.destination)
        return in_zone(pose, zone.xy, zone.size)

    # --- failures ----------------------------------------------------------------------------
    def _check_wrong_place(self, obs: Observation) -> None:
        allowed = {self.task.target, *self.tolerated}
        if self.task.kind == "pick_place":
            allowed.add(self.task.destination)  # resting the object on the plate may brush it
        touched = obs.gripper_contacts.get(self.task.arm, frozenset())
        if touched - allowed:
            self._fail(FailureCause.WRONG_PLACE)

    def _check_drop(self, obs: Observation, previous_phase: Phase) -> None:
        if self.task.kind == "slide_open" or self.origin is None:
            return
        pose = obs.object_poses[self.task.target]
        height = pose[2] - self.origin[2]
        if self.phase == Phase.IN_CONTACT and height > self.criteria.lift_height:
            self._lifted = True
        fell_off_table = pose[2] < self.scene.table.height - 0.05
        released = previous_phase == Phase.IN_CONTACT and self.phase == Phase.POST_CONTACT
        if fell_off_table:
            self._fail(FailureCause.DROPPED)
        elif released and self._lifted and self._previous is not None:
            # Judge the height at the last held frame: dropped from above the drop height and
            # not over the destination.
            held_pose = self._previous.object_poses[self.task.target]
            over_destination = False
            if self.task.kind == "pick_place":
                plate = self.scene.object(self.task.destination)
                centre = obs.object_poses[plate.name][:2]
                over_destination = float(np.hypot(*(held_pose[:2] - centre))) <= plate.size[0]
            if held_pose[2] - self.origin[2] > self.criteria.drop_height and not over_destination:
                self._fail(FailureCause.DROPPED)

    def _check_halt(self, obs: Observation) -> None:
        if self._previous is None or self.success:
            self._still_steps = 0
            return
        motion = np.abs(obs.joint_positions - self._previous.joint_positions).max()
        self._still_steps = self._still_steps + 1 if motion < self.criteria.halt_joint_eps else 0
        if self._still_steps >= self.criteria.halt_s * self.fps:
            self._fail(FailureCause.HALTED)

    def _check_neglect(self) -> None:
        self._pre_contact_steps += int(self.phase == Phase.PRE_CONTACT)
        if self._pre_contact_steps >= self.criteria.neglect_s * self.fps:
            self._fail(FailureCause.NEGLECTED)

    def goal_holds(self, obs: Observation) -> bool:
        """The goal state, whether or not the target is still settling (for a task that was
        done before a later task moved things around it)."""
        return self._goal_reached(obs, settled=False)

    def finish(self) -> None:
        """At the end of a run: released but not on the goal (and not dropped) is misplaced."""
        causes = {c for _, c in self.failures}
        if (
            not self.success
            and self.phase == Phase.POST_CONTACT
            and FailureCause.DROPPED not in causes
        ):
            self._fail(FailureCause.MISPLACED)

    @property
    def failed(self) -> bool:
        return bool(self.failures)
