"""The 15 Hz workstation environment: absolute joint targets in, observations out.

Each `step` executes one control period (1/15 s) of physics at the configured 2 ms step.
The commanded target is linearly interpolated across the period so the servos see a smooth
reference, and (unless disabled for a test) it first passes `control.SafetyFilter`.
Nothing non-finite ever reaches `mj_step`.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from robots.description import RobotConfig
from robots.mujoco_model import RobotIndex, wrist_camera_name
from robots.pinocchio_model import RobotKinematics
from switchvla.config import AppConfig, SimConfig, load_config
from switchvla.errors import ScenarioError
from switchvla.sim.observation import Observation
from switchvla.sim.placement import PLACEMENT_CLEARANCE
from switchvla.sim.rendering import MultiCameraRenderer
from switchvla.sim.scene import TOP_CAMERA, build_scene_spec
from switchvla.sim.scene_config import SceneConfig

#: Seconds of physics after a reset so objects come to rest before the first observation.
SETTLE_S = 0.3


class WorkstationEnv:
    def __init__(
        self,
        robot: RobotConfig,
        scene: SceneConfig,
        sim: SimConfig,
        controller: dict[str, Any] | None = None,
    ) -> None:
        self.robot, self.scene, self.sim = robot, scene, sim
        self.spec = build_scene_spec(scene, robot, sim)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.index = RobotIndex(self.model, robot)
        self.kinematics = RobotKinematics(robot, scene.world_from_table, scene.obstacles())
        self.camera_names = self._check_cameras(sim.cameras)
        self._renderer: MultiCameraRenderer | None = None
        self.safety_filter = self._make_filter(controller) if sim.safety_filter else None
        self.last_filter_report: Any = None
        self._object_bodies = {o.name: self.model.body(o.name).id for o in scene.objects}
        self._object_qpos = {
            o.name: self.model.jnt_qposadr[self.model.joint(o.name).id] for o in scene.objects
        }
        self._articulations = {
            d.name: self.model.jnt_qposadr[self.model.joint(d.name).id] for d in scene.sliding_doors
        }
        # Bodies a gripper can touch for a task: the objects and the door panels (via handles).
        self._touchable = dict(self._object_bodies)
        self._touchable.update({d.name: self.model.body(d.name).id for d in scene.sliding_doors})
        self._body_to_touchable = {b: n for n, b in self._touchable.items()}
        self._table_geoms = {self.model.geom("table").id}
        self._fixture_geoms = {self.model.geom(f.name).id for f in scene.fixtures}
        self.step_count = 0
        self.target = robot.home_command.copy()

    @staticmethod
    def from_config(config: AppConfig) -> WorkstationEnv:
        return WorkstationEnv(config.robot, config.scene, config.sim, config.controller)

    @staticmethod
    def from_overrides(overrides: list[str] | None = None) -> WorkstationEnv:
        return WorkstationEnv.from_config(load_config(overrides))

    # --- set-up ------------------------------------------------------------------------------
    def _check_cameras(self, names: tuple[str, ...]) -> tuple[str, ...]:
        valid = [TOP_CAMERA, *(wrist_camera_name(a) for a in self.robot.arms)]
        for name in names:
            if name not in valid:
                raise ValueError(f"unknown camera {name!r} in sim.cameras; valid: {valid}")
        return tuple(names)

    def _make_filter(self, controller: dict[str, Any] | None) -> Any:
        from control.safety_filter import SafetyFilter, SafetyFilterConfig

        config = SafetyFilterConfig.from_dict(controller or {})
        return SafetyFilter(self.kinematics, config)

    @property
    def renderer(self) -> MultiCameraRenderer:
        if self._renderer is None:
            self._renderer = MultiCameraRenderer(
                self.model, self.camera_names, self.sim.image_height, self.sim.image_width
            )
        return self._renderer

    @property
    def control_dt(self) -> float:
        return 1.0 / self.sim.control_hz

    # --- episode -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None, object_xy_yaw: dict | None = None) -> Observation:
        """Home the arms, draw object poses from the scene's regions with `seed`, settle.

        `object_xy_yaw` overrides the draw for named objects with (x, y, yaw) in the table frame;
        a pose that is not three finite numbers raises `ScenarioError` before anything is written.
        """
        self._check_fixed_poses(object_xy_yaw or {})
        rng = np.random.default_rng(seed)
        mujoco.mj_resetData(self.model, self.data)
        home = self.robot.home_command
        self._write_joints(home)
        self.data.ctrl[self.index.actuators] = home
        placements = self._sample_placements(rng, object_xy_yaw or {})
        h = self.scene.table.height
        for obj in self.scene.objects:
            x, y, yaw = placements[obj.name]
            adr = self._object_qpos[obj.name]
            self.data.qpos[adr : adr + 3] = [x, y, h + obj.half_height + 0.001]
            self.data.qpos[adr + 3 : adr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_step(self.model, self.data, int(round(SETTLE_S / self.sim.physics_dt)))
        self.data.time = 0.0
        self.step_count = 0
        self.target = home.copy()
        if self.safety_filter is not None:
            self.safety_filter.reset(self.joint_positions())
        self.last_filter_report = None
        return self.observe()

    def _write_joints(self, command: np.ndarray) -> None:
        self.data.qpos[self.index.qpos] = command
        for mimic in self.robot.gripper.mimic_joints:
            for arm_index, arm in enumerate(self.robot.arms):
                adr = self.model.jnt_qposadr[self.model.joint(arm.prefix + mimic).id]
                self.data.qpos[adr] = command[self.robot.gripper_index(arm_index)]

    def _check_fixed_poses(self, fixed: dict) -> None:
        """Defence in depth behind the scenario parser: MuJoCo given a NaN pose resets its
        state and piles the objects up at the origin, a layout no trial should be judged on."""
        for name, pose in fixed.items():
            try:
                values = np.asarray(pose, dtype=float)
            except (TypeError, ValueError):
                values = np.full(0, np.nan)
            if values.shape != (3,) or not np.all(np.isfinite(values)):
                raise ScenarioError(
                    f"object pose of {name!r} must be three finite numbers [x, y, yaw], "
                    f"got {pose!r}"
                )

    def _sample_placements(self, rng: np.random.Generator, fixed: dict) -> dict:
        """Rejection-sample non-overlapping object placements (footprints as circles)."""
        for name in fixed:
            self.scene.object(name)  # names the valid objects on a typo
        for _ in range(200):
            placed: dict[str, tuple[float, float, float]] = {}
            ok = True
            for obj in self.scene.objects:
                pose = tuple(fixed[obj.name]) if obj.name in fixed else obj.region.sample(rng)
                radius = float(np.hypot(*obj.size[:2])) if obj.shape == "box" else obj.size[0]
                for other, (ox, oy, _) in placed.items():
                    o = self.scene.object(other)
                    other_r = float(np.hypot(*o.size[:2])) if o.shape == "box" else o.size[0]
                    if (
                        np.hypot(pose[0] - ox, pose[1] - oy)
                        < radius + other_r + PLACEMENT_CLEARANCE
                    ):
                        ok = obj.name in fixed and other in fixed  # user's choice stands
                if not ok:
                    break
                placed[obj.name] = pose
            if ok:
                return placed
        raise RuntimeError(f"scene {self.scene.name!r}: object regions too crowded to place")

    def step(self, action: np.ndarray) -> Observation:
        """Execute one control period towards absolute joint targets (command order)."""
        proposal = np.asarray(action, dtype=float)
        if proposal.shape != (self.robot.command_dim,):
            raise ValueError(
                f"action has shape {proposal.shape}; expected ({self.robot.command_dim},) in order "
                f"{list(self.robot.command_names)}"
            )
        current = self.joint_positions()
        if self.safety_filter is not None:
            target, self.last_filter_report = self.safety_filter.filter(current, proposal)
        else:
            if not np.all(np.isfinite(proposal)):
                bad = [self.robot.command_names[i] for i in np.flatnonzero(~np.isfinite(proposal))]
                raise ValueError(f"action has non-finite values at {bad}")
            target = proposal
        target = np.clip(target, self.robot.command_lower, self.robot.command_upper)
        if not np.all(np.isfinite(target)):  # defence in depth: never reaches mj_step
            raise RuntimeError("internal error: a non-finite target was about to be executed")
        self._run_period(self.target, target)
        self.target = target
        self.step_count += 1
        return self.observe()

    def _run_period(self, start: np.ndarray, end: np.ndarray) -> None:
        """Physics until the next control tick, the servo reference ramping start -> end in
        `ramp_segments` equal steps (a staircase, so the physics runs in C between updates).

        The tick is at (step + 1) / control_hz of simulated time, so the 2 ms physics step and
        the 15 Hz clock never drift apart (periods alternate between 33 and 34 physics steps).
        """
        dt = self.sim.physics_dt
        t_end = (self.step_count + 1) * self.control_dt
        n_steps = max(int(round((t_end - self.data.time) / dt)), 1)
        segments = min(self.sim.ramp_segments, n_steps)
        bounds = np.linspace(0, n_steps, segments + 1).round().astype(int)
        actuators = self.index.actuators
        for k in range(segments):
            alpha = (k + 1) / segments
            self.data.ctrl[actuators] = start + alpha * (end - start)
            mujoco.mj_step(self.model, self.data, int(bounds[k + 1] - bounds[k]))

    # --- observation -------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self.index.qpos].copy()

    def render(self) -> dict[str, np.ndarray]:
        """The configured cameras' images of the current state."""
        return self.renderer.render(self.data)

    def object_poses(self) -> dict[str, np.ndarray]:
        return {n: self.data.qpos[a : a + 7].copy() for n, a in self._object_qpos.items()}

    def gripper_contacts(self) -> dict[str, frozenset[str]]:
        touching: list[set[str]] = [set() for _ in self.robot.arms]
        body_of = self.model.geom_bodyid
        for contact in self.data.contact[: self.data.ncon]:
            b1, b2 = body_of[contact.geom1], body_of[contact.geom2]
            for a, b in ((b1, b2), (b2, b1)):
                for arm_index, fingers in enumerate(self.index.finger_bodies):
                    if a in fingers and b in self._body_to_touchable:
                        touching[arm_index].add(self._body_to_touchable[b])
        return {arm.name: frozenset(t) for arm, t in zip(self.robot.arms, touching, strict=True)}

    def robot_contacts(self) -> list[tuple[str, str, str]]:
        """Contacts the safety layer must prevent: robot-robot, robot-table, robot-fixture."""
        found = []
        robot = self.index.robot_bodies
        for contact in self.data.contact[: self.data.ncon]:
            g1, g2 = contact.geom1, contact.geom2
            b1, b2 = self.model.geom_bodyid[g1], self.model.geom_bodyid[g2]
            if b1 in robot and b2 in robot:
                kind = "robot-robot"
            elif (b1 in robot and g2 in self._table_geoms) or (
                b2 in robot and g1 in self._table_geoms
            ):
                kind = "robot-table"
            elif (b1 in robot and g2 in self._fixture_geoms) or (
                b2 in robot and g1 in self._fixture_geoms
            ):
                kind = "robot-fixture"
            else:
                continue
            found.append((self._geom_label(g1), self._geom_label(g2), kind))
        return found

    def _geom_label(self, geom: int) -> str:
        name = self.model.geom(geom).name
        return name or self.model.body(self.model.geom_bodyid[geom]).name

    def observe(self) -> Observation:
        images = self.render() if self.sim.render else {}
        return Observation(
            step=self.step_count,
            time_s=float(self.data.time),
            images=images,
            joint_positions=self.joint_positions(),
            object_poses=self.object_poses(),
            articulations={n: float(self.data.qpos[a]) for n, a in self._articulations.items()},
            gripper_contacts=self.gripper_contacts(),
            info={"filter": self.last_filter_report},
        )

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (name -> count); empty when all is well."""
        return {
            mujoco.mjtWarning(i).name: int(w.number)
            for i, w in enumerate(self.data.warning)
            if w.number > 0
        }

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
