"""Turning waypoints into 15 Hz joint-target sequences for one arm.

Free moves are minimum-jerk paths in joint space; approach, lift and pull moves follow a straight
TCP line (IK every centimetre) timed by a minimum-jerk profile along the line. Durations take
the slower of a nominal TCP speed and the joints' velocity limits (scaled down for gentle
demonstrations); gripper changes ramp while the arm holds still.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from robots.description import RobotConfig


class ArmSolver(Protocol):
    def solve(
        self, command: np.ndarray, arm_index: int, tcp_pose: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """The command with `arm_index`'s joints moved so its TCP reaches `tcp_pose`."""
        ...

    def tcp_pose(self, command: np.ndarray, arm_index: int) -> np.ndarray: ...


class UnreachableError(RuntimeError):
    """A waypoint the IK cannot reach: the plan is abandoned (the collector skips the seed)."""


def min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _slerp_rotation(r0: np.ndarray, r1: np.ndarray, s: float) -> np.ndarray:
    relative = r0.T @ r1
    angle = np.arccos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0))
    if angle < 1e-9:
        return r0.copy()
    axis = np.array(
        [
            relative[2, 1] - relative[1, 2],
            relative[0, 2] - relative[2, 0],
            relative[1, 0] - relative[0, 1],
        ]
    ) / (2 * np.sin(angle))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    theta = s * angle
    return r0 @ (np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * k @ k)


@dataclass
class MotionTiming:
    """Speeds of the scripted motions (randomised a little per demonstration)."""

    free_speed: float = 0.25  # m/s of the TCP for free moves
    approach_speed: float = 0.08  # m/s for straight approach, lift and pull moves
    joint_speed_fraction: float = 0.35  # of the URDF velocity limits
    gripper_steps: int = 8  # control steps to open or close the gripper
    hz: float = 15.0


class MotionBuilder:
    """Accumulates the joint targets of a plan, segment by segment."""

    def __init__(
        self, robot: RobotConfig, solver: ArmSolver, start: np.ndarray, timing: MotionTiming
    ):
        self.robot, self.solver, self.timing = robot, solver, timing
        self.command = np.asarray(start, dtype=float).copy()
        self.targets: list[np.ndarray] = []

    def _duration_steps(self, joint_delta: np.ndarray, distance: float, speed: float) -> int:
        limits = self.robot.command_velocity_limit * self.timing.joint_speed_fraction
        joint_time = 1.875 * float(np.max(np.abs(joint_delta) / limits))  # min-jerk peak speed
        seconds = max(distance / speed, joint_time, 0.2)
        return max(int(np.ceil(seconds * self.timing.hz)), 2)

    def _emit(self, path: np.ndarray) -> None:
        for target in path:
            self.targets.append(target.copy())
        self.command = path[-1].copy()

    def joints(self, goal: np.ndarray, arm_index: int, speed: float | None = None) -> None:
        """Minimum-jerk joint-space move of one arm to `goal` (a full command)."""
        goal = np.asarray(goal, dtype=float)
        joints = self.robot.arm_slice(arm_index)
        end = self.command.copy()
        end[joints] = goal[joints]
        delta = end - self.command
        start_tcp = self.solver.tcp_pose(self.command, arm_index)[:3, 3]
        end_tcp = self.solver.tcp_pose(end, arm_index)[:3, 3]
        steps = self._duration_steps(
            delta, float(np.linalg.norm(end_tcp - start_tcp)), speed or self.timing.free_speed
        )
        s = min_jerk(np.arange(1, steps + 1) / steps)
        self._emit(self.command + s[:, None] * delta[None, :])

    def reach(self, tcp_pose: np.ndarray, arm_index: int, speed: float | None = None) -> None:
        """Free move to a TCP pose (joint-space minimum jerk to the IK solution).

        IK is seeded both from the current command and from the start pose, and the solution
        farthest from the joint limits wins: free moves start the straight-line moves that
        follow them, and a posture near a limit can make those fail halfway.
        """
        home = self.command.copy()
        joints = self.robot.arm_slice(arm_index)
        home[joints] = self.robot.home_command[joints]
        solutions = [self.solver.solve(seed, arm_index, tcp_pose) for seed in (self.command, home)]
        feasible = [goal for goal, ok in solutions if ok]
        if not feasible:
            raise UnreachableError(f"arm {arm_index} cannot reach {np.round(tcp_pose[:3, 3], 3)}")
        best = max(feasible, key=lambda goal: self._limit_margin(goal, arm_index))
        self.joints(best, arm_index, speed)

    def _limit_margin(self, command: np.ndarray, arm_index: int) -> float:
        """Smallest distance to a joint limit, as a fraction of each joint's range."""
        joints = self.robot.arm_slice(arm_index)
        lower, upper = self.robot.command_lower[joints], self.robot.command_upper[joints]
        q = command[joints]
        return float(np.min(np.minimum(q - lower, upper - q) / (upper - lower)))

    def line(self, tcp_pose: np.ndarray, arm_index: int, speed: float | None = None) -> None:
        """Straight TCP line to `tcp_pose`, timed by a minimum-jerk profile along it."""
        start = self.solver.tcp_pose(self.command, arm_index)
        distance = float(np.linalg.norm(tcp_pose[:3, 3] - start[:3, 3]))
        n = max(int(np.ceil(distance / 0.01)), 1)
        knots = [self.command.copy()]
        for k in range(1, n + 1):
            s = k / n
            target = np.eye(4)
            target[:3, :3] = _slerp_rotation(start[:3, :3], tcp_pose[:3, :3], s)
            target[:3, 3] = (1 - s) * start[:3, 3] + s * tcp_pose[:3, 3]
            solution, ok = self.solver.solve(knots[-1], arm_index, target)
            if not ok:
                raise UnreachableError(f"arm {arm_index} cannot follow the line to {target[:3, 3]}")
            knots.append(solution)
        knots_array = np.array(knots)
        steps = self._duration_steps(
            knots_array[-1] - knots_array[0], distance, speed or self.timing.approach_speed
        )
        # Joint-space spacing of the knots, so the profile is uniform in motion, not in index.
        gaps = np.linalg.norm(np.diff(knots_array, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(gaps)])
        if arc[-1] < 1e-12:
            self.hold(1)
            return
        s = min_jerk(np.arange(1, steps + 1) / steps) * arc[-1]
        path = np.stack(
            [np.interp(s, arc, knots_array[:, j]) for j in range(knots_array.shape[1])], 1
        )
        self._emit(path)

    def gripper(self, arm_index: int, value: float, steps: int | None = None) -> None:
        """Ramp one gripper to `value` while the arms hold still."""
        steps = steps or self.timing.gripper_steps
        index = self.robot.gripper_index(arm_index)
        start = self.command[index]
        path = np.repeat(self.command[None, :], steps, axis=0)
        path[:, index] = start + (value - start) * min_jerk(np.arange(1, steps + 1) / steps)
        self._emit(path)

    def hold(self, steps: int) -> None:
        if steps > 0:
            self._emit(np.repeat(self.command[None, :], steps, axis=0))

    def result(self) -> np.ndarray:
        return np.array(self.targets) if self.targets else np.zeros((0, self.robot.command_dim))
