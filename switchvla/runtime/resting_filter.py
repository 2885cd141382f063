"""A resting object's estimate, averaged while no hand is near it: object permanence for the
pose estimator.

Per frame the estimator is off by about a centimetre, and worst where it decides a pick:
with a hand over the object the top view is occluded and the estimate follows the joints
(docs/experiments/open-limits.md). Closed loop on workstation2 one approach in
five closed with the estimate over 2 cm off. An object that rests does not move, so its
frames can be averaged; frames with a hand near it weigh less or nothing, since they are
the biased ones (an arm 20-30 cm away already pulls the estimate), and through them the
average holds (docs/experiments/19-resting-filter.md).

Each filtered object is in one of two states:
- resting: the output is the mean of its estimates, each weighed by how far the nearest TCP
  was (0 within `near_m`, 1 beyond `far_m`; the raw estimate until a frame has weight). A raw
  estimate over `moved_m` from the mean is left out of it; `moved_frames` of them in a row,
  with every hand away from both, mean the object moved, if something could have moved it
  since the mean began: a TCP came within `touch_m` (knocked over), or the object rests on a
  carrier (a pushed object, the plate) that has moved `moved_m / 2`. Then the mean starts
  again from there; else the estimator is what is off (a plate pushed beside the object, a
  view it never saw) and the mean holds.
- held: a TCP is within `grasp_m` and its gripper closes (opening under `open_fraction` of
  its range). Until that TCP has moved `lift_m` from where it closed, the object is still
  where it rested, between the fingers: the output stays the mean (the raw estimate, over
  the closing hand, is 2-4 cm off, and a policy shown its object beside its closed hand
  lets go again). Then the output is the raw estimate, which follows the object in the hand. A
  gripper that opens again released the object, which rests where it was put: the mean
  starts again. One that closes to under `empty_m` held nothing: the object still rests
  where the mean says.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from robots.pinocchio_model import RobotKinematics
from switchvla.fields import typed_fields
from switchvla.policies.interface import Policy, PolicyOutput
from switchvla.runtime.additions import Addition
from switchvla.sim.observation import Observation

#: `objects` value: the targets of the scene's pick-and-place tasks (what a hand picks up).
PICKED = "picked"


@dataclass(frozen=True)
class RestingFilterSettings:
    """`configs/perception/default.yaml`, `resting_filter:`
    (docs/experiments/19-resting-filter.md)."""

    enabled: bool = True
    objects: str | tuple[str, ...] = PICKED
    near_m: float = 0.15
    far_m: float = 0.35
    grasp_m: float = 0.06
    open_fraction: float = 0.85
    empty_m: float = 0.005
    moved_m: float = 0.06
    moved_frames: int = 5
    touch_m: float = 0.10
    lift_m: float = 0.02

    @staticmethod
    def from_dict(raw: dict[str, Any] | None) -> RestingFilterSettings:
        raw = dict(raw or {})
        values = typed_fields(raw, RestingFilterSettings, "perception.resting_filter", ("objects",))
        objects = raw.get("objects", PICKED)
        if not isinstance(objects, str):
            objects = tuple(str(o) for o in objects)
        elif objects != PICKED:
            raise ValueError(
                f"perception.resting_filter.objects {objects!r}: {PICKED!r} or a list of objects"
            )
        settings = RestingFilterSettings(objects=objects, **values)
        for name in (
            "near_m",
            "grasp_m",
            "empty_m",
            "moved_m",
            "moved_frames",
            "touch_m",
            "lift_m",
        ):
            if not getattr(settings, name) > 0:
                raise ValueError(f"perception.resting_filter.{name} must be > 0")
        if not settings.far_m > settings.near_m:
            raise ValueError("perception.resting_filter.far_m must be > near_m")
        if not 0.0 < settings.open_fraction < 1.0:
            raise ValueError("perception.resting_filter.open_fraction must be in (0, 1)")
        return settings


class _Track:
    """One object's state: the resting mean and whether a hand holds it."""

    def __init__(self) -> None:
        self.total = np.zeros(7)
        self.weight = 0.0
        self.moved = 0
        self.held_by: int | None = None
        self.closed_at: np.ndarray | None = None  # where the holding TCP was when it closed
        self.touched = False  # a TCP came within touch_m since the mean began
        self.carriers: dict[str, np.ndarray] = {}  # where each carrier was when it began

    def restart(self) -> None:
        self.total[:] = 0.0
        self.weight = 0.0
        self.moved = 0
        self.touched = False
        self.carriers = {}

    def mean(self) -> np.ndarray:
        pose = self.total / self.weight
        pose[3:] /= max(np.linalg.norm(pose[3:]), 1e-9)
        return pose

    def add(self, pose: np.ndarray, weight: float) -> None:
        q = pose[3:]
        if self.weight and float(np.dot(q, self.total[3:])) < 0:  # q and -q: one rotation
            pose = np.concatenate([pose[:3], -q])
        self.total += weight * pose
        self.weight += weight


class RestingFilter(Addition):
    """Raw estimates, the TCPs and the grippers of each frame -> the poses a policy sees.

    As an addition it comes after the estimator's (`EstimatedPoses`): it filters the poses
    the policy is about to see and logs the raw ones as `raw_estimated_poses`.

    `objects`: the filtered objects (the rest pass through); `kinematics`: the robot's model,
    for its TCPs; `gripper_indices` / `gripper_open`: each arm's gripper entry of the joints
    and its fully open value; `carriers`: objects that others can rest on and ride with (the
    targets of push tasks), each with the radius it carries within."""

    def __init__(
        self,
        settings: RestingFilterSettings,
        objects: tuple[str, ...],
        kinematics: RobotKinematics,
        gripper_indices: list[int],
        gripper_open: np.ndarray,
        carriers: dict[str, float] | None = None,
    ) -> None:
        self.settings = settings
        self.objects = tuple(objects)
        self.carriers = {n: float(r) for n, r in (carriers or {}).items() if n not in objects}
        self.kinematics = kinematics
        self.gripper_indices = list(gripper_indices)
        self.gripper_open = np.asarray(gripper_open, dtype=float)
        self.tracks: dict[str, _Track] = {}
        self.raw: dict[str, np.ndarray] = {}  # this frame's poses before the filter
        self.reset()

    name = "resting_filter"

    def reset(self) -> None:
        """A new episode: nothing is known about where anything rests."""
        self.tracks = {name: _Track() for name in self.objects}

    def tcp_positions(self, joints: np.ndarray) -> np.ndarray:
        return self.kinematics.tcp_positions(joints)

    def observe(self, observation: Observation, recorded: Observation) -> Observation:
        self.raw = observation.object_poses
        filtered = self(self.raw, observation.joint_positions)
        return replace(observation, object_poses=filtered)

    def act(
        self, observation: Observation, instruction: str, output: PolicyOutput, policy: Policy
    ) -> PolicyOutput:
        output.info["raw_estimated_poses"] = {n: p.tolist() for n, p in self.raw.items()}
        return output

    def __call__(self, raw: dict[str, np.ndarray], joints: np.ndarray) -> dict[str, np.ndarray]:
        joints = np.asarray(joints, dtype=float)
        tcps = self.tcp_positions(joints)
        openings = joints[self.gripper_indices]
        carriers = {n: np.asarray(raw[n][:2], float) for n in self.carriers if n in raw}
        out = dict(raw)
        for name in self.objects:
            out[name] = self._update(
                self.tracks[name], np.asarray(raw[name], float), tcps, openings, carriers
            )
        return out

    def _carried(self, track: _Track, carriers: dict[str, np.ndarray]) -> bool:
        """The object rested on a carrier (within its radius of where the carrier was when the
        mean began) that has moved since: it may have ridden along."""
        if not track.weight:
            return False
        here = track.mean()[:2]
        return any(
            np.linalg.norm(here - start) < self.carriers[name]
            and np.linalg.norm(carriers[name] - start) > self.settings.moved_m / 2
            for name, start in track.carriers.items()
            if name in carriers
        )

    def _update(
        self,
        track: _Track,
        raw: np.ndarray,
        tcps: np.ndarray,
        openings: np.ndarray,
        carriers: dict[str, np.ndarray],
    ) -> np.ndarray:
        s = self.settings
        closing = openings < s.open_fraction * self.gripper_open
        if track.held_by is not None:
            arm = track.held_by
            if not closing[arm]:  # released: it rests where it was put
                track.held_by = None
                track.restart()
            elif openings[arm] < s.empty_m:  # closed on nothing: it still rests
                track.held_by = None
            elif track.weight and np.linalg.norm(tcps[arm] - track.closed_at) < s.lift_m:
                return track.mean()  # closed on it, not yet lifted: where it rested
            else:
                return raw
        estimate = track.mean() if track.weight else raw
        distances = np.linalg.norm(tcps - estimate[:3], axis=1)
        grasping = np.flatnonzero((distances < s.grasp_m) & closing & (openings >= s.empty_m))
        if len(grasping):
            track.held_by = int(grasping[np.argmin(distances[grasping])])
            track.closed_at = tcps[track.held_by].copy()
            return estimate
        track.touched = track.touched or bool(distances.min() < s.touch_m)
        if track.weight and np.linalg.norm(raw[:3] - estimate[:3]) > s.moved_m:
            # An outlier is not averaged in. Away from every hand, enough of them in a row are
            # a move; one that follows a hand (rising with a gripper that missed) is not, nor
            # are they where nothing could have moved the object.
            hands_far = min(distances.min(), np.linalg.norm(tcps - raw[:3], axis=1).min())
            track.moved = track.moved + 1 if hands_far > s.near_m else 0
            movable = track.touched or self._carried(track, carriers)
            if track.moved < s.moved_frames or not movable:
                return estimate
            track.restart()
        track.moved = 0
        weight = self.frame_weight(distances.min())
        if weight > 0:
            if not track.weight:
                track.carriers = dict(carriers)
            track.add(raw, weight)
        return track.mean() if track.weight else raw

    def frame_weight(self, distance: float) -> float:
        """0 with a TCP within `near_m`, 1 with every TCP beyond `far_m`, quadratic between:
        the estimate follows an arm even 20-30 cm away (docs/experiments/19-resting-filter.md)."""
        s = self.settings
        return float(np.clip((distance - s.near_m) / (s.far_m - s.near_m), 0.0, 1.0) ** 2)


def picked_objects(tasks: tuple[Any, ...]) -> tuple[str, ...]:
    """The targets of the pick-and-place tasks, in task order: what a hand picks up."""
    return tuple(dict.fromkeys(t.target for t in tasks if t.kind == "pick_place"))


def filtered_objects(
    settings: RestingFilterSettings, tasks: tuple[Any, ...], estimated: tuple[str, ...]
) -> tuple[str, ...]:
    """The objects `settings.objects` names (`picked`: those of the pick-and-place targets of
    `tasks` that the estimator estimates), checked against what the estimator estimates."""
    if settings.objects == PICKED:
        return tuple(n for n in picked_objects(tasks) if n in estimated)
    names = tuple(settings.objects)
    unknown = [n for n in names if n not in estimated]
    if unknown:
        raise ValueError(
            f"perception.resting_filter.objects {unknown}: not estimated; valid: {list(estimated)}"
        )
    return names
