"""Scripted plans for the three task kinds and for the behaviour expected at a switch.

Every plan starts from the current command and ends at rest; the other arm holds still.
Switch behaviours follow the paper's method: before contact or after the task, advance to the
next task's start; holding an object (or the door handle, or the pinched plate), put it back
where it was taken from, release, then advance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robots.description import RobotConfig
from robots.transforms import wrap_angle
from switchvla.expert.grasps import (
    closing_yaw,
    grasp_height,
    handle_pose,
    plate_rim_point,
    pose,
    top_down,
    yaw_of,
)
from switchvla.expert.motion import ArmSolver, MotionBuilder, MotionTiming, UnreachableError
from switchvla.sim.observation import Observation
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.spec import TaskSpec


@dataclass
class Variation:
    """What differs between two demonstrations of the same task."""

    timing: MotionTiming
    approach_height: float = 0.12  # m above the grasp point before descending
    lift_height: float = 0.14  # m the object is lifted before transport
    place_offset: tuple[float, float] = (0.0, 0.0)  # m, where on the plate
    settle_steps: int = 4  # pause after closing or opening the gripper
    open_steps: int = 2  # steps of the plan's first gripper opening (slow after a miss)

    @staticmethod
    def sample(rng: np.random.Generator) -> Variation:
        speed = float(rng.uniform(0.85, 1.15))
        return Variation(
            timing=MotionTiming(
                free_speed=0.25 * speed,
                approach_speed=0.08 * speed,
                gripper_steps=int(rng.integers(7, 10)),
            ),
            approach_height=float(rng.uniform(0.10, 0.14)),
            lift_height=float(rng.uniform(0.10, 0.13)),
            place_offset=tuple(rng.uniform(-0.015, 0.015, 2)),
            settle_steps=int(rng.integers(2, 6)),
        )


@dataclass(frozen=True)
class GraspMiss:
    """Where a missed top grasp closes: `clearance` m beyond the object's extent along the
    hand's x axis, on the `side` (+1 or -1) of it, then lifted `lift` m; the retry reopens
    the empty hand over `reopen_steps` steps, so a demonstration shows the closed empty hand
    for more than the one frame a 2-step opening leaves, with every action saying "open" (a
    recorded pause instead would teach standing still with a closed hand, the very halt it is
    meant to cure)."""

    clearance: float
    side: int
    lift: float
    reopen_steps: int = 2

    @staticmethod
    def sample(rng: np.random.Generator) -> GraspMiss:
        return GraspMiss(
            clearance=float(rng.uniform(0.012, 0.03)),
            side=1 if rng.random() < 0.5 else -1,
            lift=float(rng.uniform(0.0, 0.12)),
            reopen_steps=int(rng.integers(10, 17)),  # drawn last: the geometry is unchanged
        )


class TaskScripts:
    """Builds plans for the tasks of one scene."""

    def __init__(self, robot: RobotConfig, scene: SceneConfig, solver: ArmSolver) -> None:
        self.robot, self.scene, self.solver = robot, scene, solver
        self.closed_width, self.open_width = robot.gripper_range

    def _builder(self, start: np.ndarray, variation: Variation) -> MotionBuilder:
        return MotionBuilder(self.robot, self.solver, start, variation.timing)

    def _preferred_yaw(self, command: np.ndarray, arm: int) -> float:
        """The hand's current yaw about the vertical, folded so a top grasp needs least twist."""
        x_axis = self.solver.tcp_pose(command, arm)[:3, 0]
        return float(np.arctan2(x_axis[1], x_axis[0]))

    # --- forward plans -----------------------------------------------------------------------
    def forward(
        self, task: TaskSpec, obs: Observation, start: np.ndarray, variation: Variation
    ) -> np.ndarray:
        plan = {"pick_place": self._pick_place, "slide_open": self._slide_open, "push": self._push}
        return plan[task.kind](task, obs, start, variation)

    def _pick_place(self, task, obs, start, v: Variation) -> np.ndarray:
        """Top grasp, carry, place."""
        return self._with_top_grasp_yaw(
            task, obs, start, lambda yaw: self._pick_place_with(task, obs, start, v, yaw)
        )

    def _with_top_grasp_yaw(self, task, obs, start, build: Callable[[float], np.ndarray]):
        """`build(yaw)` for the top-grasp yaw nearest the hand's current one, or for the other
        equivalent yaws (yaw + pi, and +-pi/2 for round objects) when the IK cannot follow it
        (a wrist bent towards its own fingers, a joint at its limit)."""
        arm = self.robot.arm_index(task.arm)
        obj = self.scene.object(task.target)
        yaw = closing_yaw(
            obj, yaw_of(obs.object_poses[task.target][3:]), self._preferred_yaw(start, arm)
        )
        turns = (0.0, np.pi) if obj.shape == "box" else (0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi)
        for k, turn in enumerate(turns):
            try:
                return build(yaw + turn)
            except UnreachableError:
                if k == len(turns) - 1:
                    raise
        raise AssertionError("unreachable")

    def _descend_and_close(
        self, b: MotionBuilder, arm: int, rotation: np.ndarray, grasp: np.ndarray, v: Variation
    ) -> None:
        """Open, reach above the grasp point, descend straight onto it, close, settle."""
        b.gripper(arm, self.open_width, v.open_steps)
        b.reach(pose(rotation, grasp + [0.0, 0.0, v.approach_height]), arm)
        b.line(pose(rotation, grasp), arm)
        b.gripper(arm, self.closed_width)
        b.hold(v.settle_steps)

    def _pick_place_with(self, task, obs, start, v: Variation, yaw: float) -> np.ndarray:
        arm = self.robot.arm_index(task.arm)
        obj = self.scene.object(task.target)
        plate = self.scene.object(task.destination)
        object_pose = obs.object_poses[task.target]
        plate_pose = obs.object_poses[task.destination]
        rotation = top_down(yaw)
        grasp = object_pose[:3] + [0.0, 0.0, grasp_height(obj, self.robot.grasp.min_height)]
        spot, place_yaw = self._place_spot(task, obs, yaw)
        spot = spot + np.asarray(v.place_offset)
        place_rotation = top_down(place_yaw)
        place = np.array([*spot, plate_pose[2] + plate.size[1] + obj.half_height + 0.012])
        up = np.array([0.0, 0.0, 1.0])
        b = self._builder(start, v)
        self._descend_and_close(b, arm, rotation, grasp, v)
        # Carry high enough to clear everything standing on the table, on a straight line (a
        # joint-space move between two poses at one height can sag into what lies between).
        carry = max(grasp[2], place[2]) + v.lift_height
        carry = max(carry, self._clear_height(task, obs) + obj.half_height + 0.03)
        b.line(pose(rotation, [grasp[0], grasp[1], carry]), arm)
        b.line(pose(place_rotation, [place[0], place[1], carry]), arm, speed=v.timing.free_speed)
        b.line(pose(place_rotation, place), arm)
        b.gripper(arm, self._release_width(obj))
        b.hold(v.settle_steps)
        b.line(pose(place_rotation, place + 0.10 * up), arm)
        b.joints(self.robot.home_command, arm)
        return b.result()

    def missed_pick(
        self, task: TaskSpec, obs: Observation, start: np.ndarray, v: Variation, miss: GraspMiss
    ) -> np.ndarray:
        """A top grasp that closes on nothing beside the object, then lifts `miss.lift` m.

        The state a learned policy is in after a grasp point off by a few centimetres: what
        follows it in a demonstration (open, re-approach, grasp) is the retry no clean
        demonstration shows. The hand is shifted along its own x axis, the fingers' width
        direction, past the object's extent there, so the fingers come down beside it and
        not on it."""
        if task.kind != "pick_place":
            raise ValueError(f"a missed grasp needs a pick_place task, not {task.kind!r}")
        arm = self.robot.arm_index(task.arm)
        obj = self.scene.object(task.target)
        extent = obj.size[0]  # boxes lie along the hand's x axis; round objects: the radius
        height = grasp_height(obj, self.robot.grasp.min_height)
        centre = obs.object_poses[task.target][:3] + [0.0, 0.0, height]

        def build(yaw: float) -> np.ndarray:
            rotation = top_down(yaw)
            grasp = centre + (extent + miss.clearance) * miss.side * rotation[:3, 0]
            b = self._builder(start, v)
            self._descend_and_close(b, arm, rotation, grasp, v)
            if miss.lift > 0:
                b.line(pose(rotation, grasp + [0.0, 0.0, miss.lift]), arm)
            return b.result()

        return self._with_top_grasp_yaw(task, obs, start, build)

    def _slide_open(self, task, obs, start, v: Variation) -> np.ndarray:
        arm = self.robot.arm_index(task.arm)
        door = self.scene.door(task.target)
        opening = obs.articulations[task.target]
        h = self.scene.table.height
        at_handle = handle_pose(door, opening, h)
        pulled = handle_pose(door, door.travel[0] + 0.9 * (door.travel[1] - door.travel[0]), h)
        back = np.array([-v.approach_height, 0.0, 0.0])
        b = self._builder(start, v)
        b.gripper(arm, self.open_width, v.open_steps)
        # A straight approach keeps the IK on one branch (a free IK jump to this pose can land
        # on a twisted posture from which the pull runs into a joint limit).
        b.line(self._shifted(at_handle, back), arm, speed=v.timing.free_speed)
        b.line(at_handle, arm)
        b.gripper(arm, self.closed_width)
        b.hold(v.settle_steps)
        b.line(pulled, arm)
        b.gripper(arm, self.open_width)
        b.hold(v.settle_steps)
        b.line(self._shifted(pulled, 0.8 * back), arm)
        b.joints(self.robot.home_command, arm)
        return b.result()

    def _push(self, task, obs, start, v: Variation) -> np.ndarray:
        arm = self.robot.arm_index(task.arm)
        plate = self.scene.object(task.target)
        zone = self.scene.zone(task.destination)
        plate_pose = obs.object_poses[task.target]
        rim = plate_rim_point(plate, plate_pose[:2], plate_pose[:2] - [1.0, 0.0])
        rotation = top_down(np.pi / 2)  # fingers close along x, across the rim wall
        z = plate_pose[2] + grasp_height(plate, self.robot.grasp.min_height)
        grasp = np.array([rim[0], rim[1], z])
        shift = np.array([zone.xy[0] - plate_pose[0], zone.xy[1] - plate_pose[1], 0.0])
        up = np.array([0.0, 0.0, 1.0])
        straddle = self._rim_straddle(plate)
        b = self._builder(start, v)
        b.gripper(arm, straddle, v.open_steps)
        b.reach(pose(rotation, grasp + v.approach_height * up), arm)
        b.line(pose(rotation, grasp), arm)
        b.gripper(arm, self.closed_width)
        b.hold(v.settle_steps)
        b.line(pose(rotation, grasp + shift), arm)
        b.gripper(arm, straddle)
        b.hold(v.settle_steps)
        b.line(pose(rotation, grasp + shift + 0.10 * up), arm)
        b.joints(self.robot.home_command, arm)
        return b.result()

    def _place_spot(
        self, task: TaskSpec, obs: Observation, grasp_yaw: float
    ) -> tuple[np.ndarray, float]:
        """Where on the plate to put the object, and the hand yaw there.

        An empty plate: on the acting arm's half, the hand as it grasped. An occupied plate
        (a late switch): as far as possible from what lies on it, with the fingers closing
        across that direction so that neither they nor the object reach towards it.
        """
        plate = self.scene.object(task.destination)
        centre = obs.object_poses[task.destination][:2]
        obj = self.scene.object(task.target)
        inner = plate.size[0] - plate.size[3]
        occupants = [
            obs.object_poses[o.name][:2]
            for o in self.scene.objects
            if o.name not in (task.target, task.destination)
            and np.hypot(*(obs.object_poses[o.name][:2] - centre)) < inner
        ]
        if not occupants:
            arm = self.robot.arms[self.robot.arm_index(task.arm)]
            side = np.array([0.0, np.sign(arm.base_xyz[1]) or 1.0])
            reach = inner - obj.footprint_radius - 0.01
            return centre + 0.6 * reach * side, grasp_yaw
        away = centre - np.mean(occupants, axis=0)
        if np.linalg.norm(away) < 1e-3:  # something sits in the middle: use the arm's side
            arm = self.robot.arms[self.robot.arm_index(task.arm)]
            away = np.array([0.0, np.sign(arm.base_xyz[1]) or 1.0])
        away /= np.linalg.norm(away)
        # Closing axis across `away`: hand y = (sin yaw, -cos yaw) is perpendicular to `away`
        # when yaw is its heading; a box then lies with its long side along `away`.
        extent = obj.size[0] if obj.shape == "box" else obj.footprint_radius
        heading = float(np.arctan2(away[1], away[0]))
        place_yaw = min(
            (heading + k * np.pi for k in (-2, -1, 0, 1, 2)),
            key=lambda c: abs(wrap_angle(c - grasp_yaw)),
        )
        return centre + (inner - extent - 0.008) * away, float(place_yaw)

    # --- switch behaviours -------------------------------------------------------------------
    def advance(self, command: np.ndarray, arm: int, v: Variation) -> np.ndarray:
        """Release, clear the table if low, and return the arm to the start pose."""
        b = self._builder(command, v)
        tcp = self.solver.tcp_pose(command, arm)
        if command[self.robot.gripper_index(arm)] < self.open_width - 1e-3:
            b.gripper(arm, self.open_width)
        clearance = self.scene.table.height + 0.12
        if tcp[2, 3] < clearance:
            raised = tcp.copy()
            raised[2, 3] = clearance
            b.line(raised, arm)
        b.joints(self.robot.home_command, arm)
        return b.result()

    def put_back(
        self,
        task: TaskSpec,
        obs: Observation,
        command: np.ndarray,
        origin: np.ndarray,
        v: Variation,
    ) -> np.ndarray:
        """Holding the task's target: return it to `origin` (its pose or door opening at the
        start of the task), release it there, and retreat to the start pose."""
        arm = self.robot.arm_index(task.arm)
        tcp = self.solver.tcp_pose(command, arm)
        b = self._builder(command, v)
        if task.kind == "slide_open":
            door = self.scene.door(task.target)
            closed = handle_pose(door, float(origin[0]), self.scene.table.height)
            b.line(closed, arm)
            b.gripper(arm, self.open_width)
            b.hold(v.settle_steps)
            b.line(self._shifted(closed, [-0.08, 0.0, 0.0]), arm)
        else:
            current = obs.object_poses[task.target][:3]
            offset = tcp[:3, 3] - current  # the grasp, kept while moving the object back
            up = np.array([0.0, 0.0, 1.0])
            if task.kind == "pick_place":
                lift = max(v.lift_height, 0.08)
                above_here = tcp[:3, 3].copy()
                above_here[2] = max(above_here[2], origin[2] + offset[2] + lift)
                b.line(pose(tcp[:3, :3], above_here), arm)
                target = origin[:3] + offset + [0.0, 0.0, 0.006]
                b.reach(pose(tcp[:3, :3], target + lift * up), arm)
                b.line(pose(tcp[:3, :3], target), arm)
            else:  # push: slide the plate back along the table
                target = origin[:3] + offset
                b.line(pose(tcp[:3, :3], target), arm)
            target_config = self.scene.object(task.target)
            if task.kind == "push":
                b.gripper(arm, self._rim_straddle(target_config))
            else:
                b.gripper(arm, self._release_width(target_config))
            b.hold(v.settle_steps)
            b.line(pose(tcp[:3, :3], target + 0.10 * up), arm)
        b.joints(self.robot.home_command, arm)
        return b.result()

    # --- helpers -----------------------------------------------------------------------------
    def _clear_height(self, task: TaskSpec, obs: Observation) -> float:
        """World height of the highest top of the other objects (as if upright)."""
        tops = [
            obs.object_poses[o.name][2] + o.top_height
            for o in self.scene.objects
            if o.name != task.target
        ]
        return max(tops, default=self.scene.table.height)

    def _release_width(self, obj) -> float:
        """Open just enough to let go (the gripper's `grasp.release_margin` beyond the object's
        half-width per finger), so the fingers do not sweep into neighbours on the plate."""
        half_width = obj.size[1] if obj.shape in ("box", "ellipsoid") else obj.size[0]
        return min(self.open_width, half_width + self.robot.grasp.release_margin)

    def _rim_straddle(self, plate) -> float:
        """Finger opening that straddles the rim wall with the release margin to spare on each
        side, so the inner finger does not sweep into what lies on the plate."""
        return min(self.open_width, 0.5 * plate.size[3] + self.robot.grasp.release_margin)

    @staticmethod
    def _shifted(transform: np.ndarray, offset) -> np.ndarray:
        out = transform.copy()
        out[:3, 3] += np.asarray(offset, dtype=float)
        return out
