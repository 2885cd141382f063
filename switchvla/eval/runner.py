"""Closed-loop trials: a policy drives the environment at 15 Hz through the safety filter while
the judge watches and sends each new instruction when its trigger fires."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from robots.transforms import quaternion_yaw, wrap_angle
from switchvla.config import AppConfig
from switchvla.eval.judge import ScenarioJudge, TrialResult
from switchvla.eval.scenario import Scenario
from switchvla.policies.interface import Policy, PolicyOutput
from switchvla.sim.env import WorkstationEnv
from switchvla.sim.observation import Observation


@dataclass
class StepLog:
    step: int
    instruction: str
    behavior: int
    contact_probability: float
    filter_active: list[str]
    filter_moved: float
    policy_ms: float
    # Where the current task stands, to read a failure off the log (a grasp that closed 2 cm
    # from the object; an object that never rose): acting TCP to target, and how far the
    # target has moved since the task began.
    target_distance_m: float | None = None
    target_displacement_m: float | None = None
    # ... and on which side of the target the TCP is (x, y, z), how far the acting gripper was
    # commanded to open and how far it is open (finger joint, m): a finger landing on an
    # object, or a gripper closing before the hand arrived, reads off these.
    target_offset_m: list[float] | None = None
    gripper_command_m: float | None = None
    gripper_opening_m: float | None = None
    # A policy that estimates the object poses from its images (pose_estimation): its estimate
    # of the target's position minus the true one, in the frame it was made from (x, y, z).
    target_estimate_error_m: list[float] | None = None
    # ... and of its yaw (rad, wrapped to (-pi, pi]): across the fingers a box 6 cm wide and
    # 11 cm long takes 8 cm at 0.2 rad off, the whole opening.
    target_estimate_yaw_error_rad: float | None = None
    # ... and the estimator's own before the resting filter (perception.resting_filter), when
    # one is on: what the filter took out.
    target_raw_estimate_error_m: list[float] | None = None
    # The arms whose empty grasp recovery.regrasp was reopening this step (runtime.regrasp).
    regrasp_arms: list[int] | None = None
    # Why the policy held its last target this step (a served policy's late reply), or None.
    policy_hold: str | None = None


@dataclass
class Trial:
    result: TrialResult
    seed: int
    log: list[StepLog] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    unsafe_commands_executed: int = 0
    collisions: int = 0


def _estimate_error(
    info: dict, obs, target: str, key: str = "estimated_poses"
) -> tuple[list[float] | None, float | None]:
    """The estimated target pose (`info[key]`) minus the true one: position (m), yaw (rad)."""
    estimated = (info.get(key) or {}).get(target)
    if estimated is None or target not in obs.object_poses:
        return None, None
    true = obs.object_poses[target]
    position = [float(e - t) for e, t in zip(estimated[:3], true[:3], strict=True)]
    turn = quaternion_yaw(np.asarray(estimated[3:7])) - quaternion_yaw(np.asarray(true[3:7]))
    return position, float(wrap_angle(turn))


def tcp_locator(env: WorkstationEnv):
    """TCP positions from the controller's kinematics at the measured joints."""
    kinematics = env.kinematics

    def locate(obs, arm: str) -> np.ndarray:
        return kinematics.tcp_pose(obs.joint_positions, env.robot.arm_index(arm))[:3, 3]

    return locate


def run_trial(
    env: WorkstationEnv,
    policy: Policy,
    scenario: Scenario,
    config: AppConfig,
    seed: int,
    record_frames: bool = False,
    on_step: Callable[[StepLog, PolicyOutput], None] | None = None,
    on_frame: Callable[[Observation, np.ndarray], None] | None = None,
) -> Trial:
    """One trial; `on_step` sees every step's log entry and the policy's output as it happens,
    `on_frame` every observation with the command executed after it (a dataset frame)."""
    obs = env.reset(seed, object_xy_yaw=scenario.object_poses or None)
    policy.reset()
    judge = ScenarioJudge(
        scenario, config.tasks, config.scene, config.criteria, tcp_locator(env), env.sim.control_hz
    )
    trial = Trial(result=judge.result, seed=seed)
    lower, upper = env.robot.command_lower, env.robot.command_upper
    while not judge.done:
        instruction = judge.instruction
        out = policy.step(obs, instruction)
        target = judge.current_task.target
        estimate_error, yaw_error = _estimate_error(out.info, obs, target)
        raw_error, _ = _estimate_error(out.info, obs, target, "raw_estimated_poses")
        seen, obs = obs, env.step(out.action)
        executed = env.target
        if on_frame is not None:
            on_frame(seen, executed.copy())
        if (
            not np.all(np.isfinite(executed))
            or np.any(executed < lower - 1e-9)
            or np.any(executed > upper + 1e-9)
        ):
            trial.unsafe_commands_executed += 1
        trial.collisions += len(env.robot_contacts())
        report = env.last_filter_report
        gripper = env.robot.gripper_index(env.robot.arm_index(judge.current_task.arm))
        offset = judge.offset_to_target(obs)  # one kinematics pass for distance and offset
        entry = StepLog(
            step=judge.step,
            instruction=instruction,
            behavior=int(out.behavior),
            contact_probability=float(out.contact_probability),
            filter_active=list(getattr(report, "active", []) or []),
            filter_moved=float(getattr(report, "moved", 0.0) or 0.0),
            policy_ms=float(out.timing_ms.get("step", 0.0)),
            target_distance_m=float(np.linalg.norm(offset)),
            target_displacement_m=judge.target_displacement(obs),
            target_offset_m=[float(v) for v in offset],
            gripper_command_m=float(executed[gripper]),
            gripper_opening_m=float(obs.joint_positions[gripper]),
            target_estimate_error_m=estimate_error,
            target_estimate_yaw_error_rad=yaw_error,
            target_raw_estimate_error_m=raw_error,
            regrasp_arms=out.info.get("regrasp_arms"),
            policy_hold=out.info.get("policy_hold"),
        )
        trial.log.append(entry)
        if on_step is not None:
            on_step(entry, out)
        if record_frames and obs.images:
            trial.frames.append(np.concatenate([obs.images[c] for c in env.camera_names], axis=1))
        judge.update(obs)
    return trial
