"""Inverse kinematics for one arm of the robot with placo, the other arm held fixed.

placo loads the single prefixed arm URDF (`RobotConfig.arm_urdf_text`) with collisions ignored,
its floating base pinned at the arm's mount (`world_from_table @ base`) and masked, and the
fingers masked; a soft frame task pulls the hand or TCP frame to the target; joint limits
(shrunk by `position_margin`) are hard constraints.

Collision avoidance: placo's own self-collision constraint works on the URDF collision meshes
(2-30 ms per distance pass, and a single-arm model cannot see the other arm). Instead, every
iteration the controller's capsule model (`control.proximity`, the same distances the safety
filter enforces) is evaluated at the current iterate, with the other arm where it is, and each
pair involving the moving arm (self, cross and table) within `detection_distance` becomes a
placo joint-space half-space:

    d + J (q' - q) >= d_min + margin     <=>     -J q' <= d - d_min - margin - J q.

A pair already inside that distance may not get closer (b = -J q), so the current iterate is
always feasible. A trust region |q' - q| <= `max_step` per iteration (also half-spaces) keeps
the linear model valid and lets far pairs come within `detection_distance` before they matter.
So IK results keep the filter's distances with a small margin and pass it unchanged.

Success means the frame reached the target within `position_tolerance` (m) and
`orientation_tolerance` (rad). Otherwise the best iterate found (always inside the joint limits)
is returned with success False.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import placo

from control.proximity import Proximity
from robots.pinocchio_model import RobotKinematics
from robots.transforms import rotation_angle


@dataclass(frozen=True)
class IKConfig:
    """Tolerances and constraints of `ArmIK`."""

    max_iterations: int = 150
    #: Success thresholds on the final frame error.
    position_tolerance: float = 1e-3
    orientation_tolerance: float = 1e-2
    #: Stop iterating once both errors are below these (well inside the success thresholds).
    position_converged: float = 1e-5
    orientation_converged: float = 1e-4
    #: Weight of the orientation part of the frame task (position weight is 1).
    orientation_weight: float = 1.0
    #: Distance (rad) kept from each joint limit (the safety filter's `position_margin`).
    position_margin: float = 0.02
    collision: bool = True
    min_distance: Mapping[str, float] = field(
        default_factory=lambda: {"self": 0.01, "cross": 0.03, "environment": 0.005}
    )
    #: Extra distance (m) on top of `min_distance`, for the linearisation error.
    collision_margin: float = 0.005
    detection_distance: float = 0.20
    #: Largest joint change (rad) per iteration: keeps the linearised distances valid.
    max_step: float = 0.05


@dataclass(frozen=True)
class IKResult:
    """`arm_command` are the arm's joint values; `command` the full vector with them set."""

    arm_command: np.ndarray
    command: np.ndarray
    success: bool
    position_error: float
    orientation_error: float
    iterations: int
    min_distance: float
    reason: str | None = None


class _ArmSolver:
    """The placo robot, solver and tasks of one arm, built once and reused."""

    def __init__(self, kinematics: RobotKinematics, arm_index: int, config: IKConfig) -> None:
        robot = kinematics.config
        arm = robot.arms[arm_index]
        self.robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, robot.arm_urdf_text(arm))
        self.robot.set_T_world_fbase(kinematics.world_from_table @ arm.base_matrix)
        self.joints = [arm.prefix + joint for joint in robot.arm_joints]
        self.offsets = np.array([self.robot.get_joint_offset(j) for j in self.joints])
        for joint, lower, upper in zip(
            self.joints,
            robot.command_lower[robot.arm_slice(arm_index)],
            robot.command_upper[robot.arm_slice(arm_index)],
            strict=True,
        ):
            margin = min(config.position_margin, 0.49 * (upper - lower))
            self.robot.set_joint_limits(joint, lower + margin, upper - margin)
        self.lower = robot.command_lower[robot.arm_slice(arm_index)] + config.position_margin
        self.upper = robot.command_upper[robot.arm_slice(arm_index)] - config.position_margin
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(False)
        for name in [
            arm.prefix + robot.gripper.joint,
            *[arm.prefix + m for m in robot.gripper.mimic_joints],
        ]:
            self.solver.mask_dof(name)
        self.frames = {"hand": arm.prefix + robot.hand_frame, "tcp": arm.prefix + robot.tcp_frame}
        self.tasks = {}
        for key, frame in self.frames.items():
            task = self.solver.add_frame_task(frame, np.eye(4))
            task.configure(f"{key}_task", "soft", 1.0, config.orientation_weight)
            self.tasks[key] = task
        self.nq = self.robot.model.nq
        self.half_spaces = self.solver.add_joint_space_half_spaces_constraint(
            np.zeros((1, self.nq)), np.ones(1)
        )
        self.half_spaces.configure("collisions", "hard", 1.0)
        self.active_task: str | None = None

    def use_frame(self, key: str, target: np.ndarray) -> None:
        """Only the task of `key` counts (the other gets weight 0)."""
        for name, task in self.tasks.items():
            weight = 1.0 if name == key else 0.0
            task.position().configure(f"{name}_position", "soft", weight)
            task.orientation().configure(f"{name}_orientation", "soft", weight)
        self.tasks[key].T_world_frame = target
        self.active_task = key


class ArmIK:
    """IK for either arm: `solve(arm, target, seed_command, frame="tcp")`."""

    def __init__(self, kinematics: RobotKinematics, config: IKConfig | None = None) -> None:
        self.config = config = config or IKConfig()
        self.kinematics = kinematics
        self.robot_config = kinematics.config
        self.proximity = Proximity(kinematics)
        self._solvers: dict[int, _ArmSolver] = {}
        kinds = self.proximity.kinds
        self._min_distance = np.array(
            [config.min_distance[kind] + config.collision_margin for kind in kinds]
        )
        self._pairs_of_arm = []
        for arm in self.robot_config.arms:
            names = [(p.first, p.second) for p in kinematics.pairs]
            self._pairs_of_arm.append(
                np.array([a.startswith(arm.prefix) or b.startswith(arm.prefix) for a, b in names])
            )

    def _solver(self, arm_index: int) -> _ArmSolver:
        if arm_index not in self._solvers:
            self._solvers[arm_index] = _ArmSolver(self.kinematics, arm_index, self.config)
        return self._solvers[arm_index]

    def solve(
        self,
        arm: str | int,
        target: np.ndarray,
        seed_command: np.ndarray | None = None,
        frame: str = "tcp",
    ) -> IKResult:
        """Joint values putting `frame` ("tcp" or "hand") of `arm` at the 4x4 world `target`.

        `seed_command` (16 values) gives the start of the moving arm and the fixed pose of the
        other arm and the grippers (default: the robot's home command).
        """
        robot = self.robot_config
        index = robot.arm_index(arm) if isinstance(arm, str) else int(arm)
        if frame not in ("tcp", "hand"):
            raise ValueError(f"frame {frame!r} unknown; valid: ['hand', 'tcp']")
        target = np.asarray(target, dtype=float)
        if target.shape != (4, 4) or not np.all(np.isfinite(target)):
            raise ValueError("target must be a finite 4x4 homogeneous matrix")
        command = (
            robot.home_command.copy()
            if seed_command is None
            else np.array(seed_command, dtype=float)
        )
        if command.shape != (robot.command_dim,) or not np.all(np.isfinite(command)):
            raise ValueError(f"seed_command must be {robot.command_dim} finite values")
        arm_slice = robot.arm_slice(index)
        arm_solver = self._solver(index)
        arm_solver.use_frame(frame, target)
        wrapper = arm_solver.robot
        start = np.clip(command[arm_slice], arm_solver.lower, arm_solver.upper)
        for joint, value in zip(arm_solver.joints, start, strict=True):
            wrapper.set_joint(joint, float(value))
        wrapper.update_kinematics()
        frame_name = arm_solver.frames[frame]
        # Each iterate is checked exactly (the distances are computed for its half-spaces
        # anyway); the best clear iterate is the answer.

        best: tuple | None = None  # (score, q_arm, position error, orientation error, clear)
        iterations = 0
        failure = None
        involved = self._pairs_of_arm[index]
        for iteration in range(self.config.max_iterations + 1):
            q_arm = np.clip(wrapper.state.q[arm_solver.offsets], arm_solver.lower, arm_solver.upper)
            command[arm_slice] = q_arm
            distances = self.proximity.evaluate(
                command, self.config.detection_distance, jacobian=self.config.collision
            )
            clear = not self.config.collision or bool(
                np.all(
                    distances.distance[involved]
                    >= self._min_distance[involved] - self.config.collision_margin - 1e-6
                )
            )
            pose = wrapper.get_T_world_frame(frame_name)
            position_error = float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))
            orientation_error = rotation_angle(pose[:3, :3].T @ target[:3, :3])
            score = position_error + 0.1 * orientation_error
            # A clear iterate always beats one too close to something.
            if best is None or (clear, -score) > (best[4], -best[0]):
                best = (score, q_arm.copy(), position_error, orientation_error, clear)
            converged = (
                position_error < self.config.position_converged
                and orientation_error < self.config.orientation_converged
            )
            if (converged and clear) or iteration == self.config.max_iterations:
                break
            iterations = iteration + 1
            self._update_half_spaces(arm_solver, index, command, distances)
            try:
                arm_solver.solver.solve(True)
            except RuntimeError as error:  # placo's QPError: keep the best iterate so far
                failure = f"placo: {error}"
                break
            wrapper.update_kinematics()

        _, q_arm, position_error, orientation_error, clear = best
        command[arm_slice] = q_arm
        distances = self.proximity.evaluate(command, self.config.detection_distance)
        min_distance = float(distances.distance[involved].min())
        reached = (
            position_error <= self.config.position_tolerance
            and orientation_error <= self.config.orientation_tolerance
        )
        reason = failure
        if not reached and failure is None:
            reason = (
                f"target not reached: position error {position_error:.4f} m, "
                f"orientation error {orientation_error:.4f} rad"
            )
        elif not clear:
            reason = f"solution closer than the minimum distance ({min_distance:.4f} m)"
        return IKResult(
            arm_command=q_arm.copy(),
            command=command.copy(),
            success=reached and clear,
            position_error=position_error,
            orientation_error=orientation_error,
            iterations=iterations,
            min_distance=min_distance,
            reason=reason,
        )

    def _update_half_spaces(
        self, arm_solver: _ArmSolver, index: int, command: np.ndarray, distances
    ) -> None:
        """Trust region and linearised distance constraints at the current iterate."""
        arm_slice = self.robot_config.arm_slice(index)
        q_arm = command[arm_slice]
        n = q_arm.size
        rows = [np.eye(n), -np.eye(n)]
        bounds = [q_arm + self.config.max_step, -q_arm + self.config.max_step]
        if self.config.collision:
            keep = self._pairs_of_arm[index][distances.near]
            near = distances.near[keep]
            if near.size:
                jacobian = distances.rows[keep][:, arm_slice]
                room = np.maximum(distances.distance[near] - self._min_distance[near], 0.0)
                rows.append(-jacobian)
                bounds.append(room - jacobian @ q_arm)
        G = np.vstack(rows)
        A = np.zeros((G.shape[0], arm_solver.nq))
        A[:, arm_solver.offsets] = G
        arm_solver.half_spaces.A = A
        arm_solver.half_spaces.b = np.concatenate(bounds)
