"""Recording one demonstration: the expert performs one task from reset to rest at home,
optionally after performing another task unrecorded (a prelude), so that the demonstration
starts where that task left the scene, and optionally after a missed grasp of its own target
(unrecorded), so that it shows the retry."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from switchvla.config import AppConfig
from switchvla.data.episode import EpisodeRecord
from switchvla.expert.noise import ExecutionNoise, NoiseSettings
from switchvla.expert.oracle import ScriptedExpert
from switchvla.expert.scripts import GraspMiss, TaskScripts, Variation
from switchvla.expert.solver import PlacoArmSolver
from switchvla.sim.env import WorkstationEnv
from switchvla.tasks.monitor import TaskMonitor
from switchvla.tasks.spec import TaskSpec

#: Frames recorded at rest after the plan ends, so every demonstration ends still at home.
REST_FRAMES = 5
#: Longest demonstration (control steps); longer means the expert is stuck.
MAX_STEPS = 900


class DemonstrationFailed(RuntimeError):
    """The expert did not complete the task for this seed (the collector moves on)."""


def choose_prelude(
    task: TaskSpec, tasks: tuple[TaskSpec, ...] | list[TaskSpec], seed: int, fraction: float
) -> TaskSpec | None:
    """The task performed unrecorded before the demonstration of `task` with seed `seed`, or
    None. With probability `fraction` (drawn from the seed, so a resumed collection makes the
    same choice) one of the other tasks on a different target: a late switch hands the policy
    exactly such a scene (an object already on the plate, the plate pushed to the customer),
    and demonstrations that all start from the initial layout never show one."""
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"prelude fraction must be in [0, 1], got {fraction}")
    rng = np.random.default_rng([seed, 2])
    if fraction == 0.0 or rng.random() >= fraction:
        return None
    others = [t for t in tasks if t.target != task.target]
    return others[int(rng.integers(len(others)))] if others else None


def choose_miss(task: TaskSpec, seed: int, fraction: float) -> GraspMiss | None:
    """The missed grasp performed unrecorded before the demonstration of `task` with seed
    `seed`, or None. With probability `fraction` (drawn from the seed: resumable) for pick
    tasks; the others have no top grasp to miss."""
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"miss fraction must be in [0, 1], got {fraction}")
    rng = np.random.default_rng([seed, 4])
    if task.kind != "pick_place" or fraction == 0.0 or rng.random() >= fraction:
        return None
    return GraspMiss.sample(rng)


def perform_miss(
    env: WorkstationEnv,
    config: AppConfig,
    task: TaskSpec,
    obs,
    solver: PlacoArmSolver,
    seed: int,
    miss: GraspMiss,
):
    """Close the gripper beside `task`'s target (`TaskScripts.missed_pick`); the last
    observation. Raises `DemonstrationFailed` if the fingers caught or tipped the object."""
    scripts = TaskScripts(config.robot, config.scene, solver)
    variation = Variation.sample(np.random.default_rng([seed, 5]))
    plan = scripts.missed_pick(task, obs, obs.joint_positions.copy(), variation, miss)
    before = obs.object_poses[task.target].copy()
    for target in plan:
        obs = env.step(target)
    for _ in range(REST_FRAMES):
        obs = env.step(plan[-1])
    moved = float(np.linalg.norm(obs.object_poses[task.target][:3] - before[:3]))
    if task.target in obs.gripper_contacts[task.arm] or moved > 0.01:
        raise DemonstrationFailed(
            f"missed grasp of {task.name} seed {seed}: the fingers met the object "
            f"(moved {moved * 100:.1f} cm)"
        )
    return obs


def perform_unrecorded(
    env: WorkstationEnv,
    config: AppConfig,
    task: TaskSpec,
    obs,
    solver: PlacoArmSolver,
    seed: int,
):
    """The expert performs `task` from `obs` to rest at home; the last observation."""
    expert = ScriptedExpert(config.robot, config.scene, solver, np.random.default_rng([seed, 3]))
    expert.start(task, obs)
    monitor = TaskMonitor(task, config.scene, config.criteria, env.sim.control_hz)
    rest = 0
    for _ in range(MAX_STEPS):
        monitor.update(obs)
        obs = env.step(expert.act(obs))
        rest = rest + 1 if expert.done else 0
        if rest >= REST_FRAMES:
            break
    _require_success(monitor, obs, f"prelude {task.name} seed {seed}")
    return obs


def _require_success(monitor: TaskMonitor, obs, label: str) -> None:
    """Judge the final observation; a task not done, or done with a failure, raises."""
    monitor.update(obs)
    monitor.finish()
    if not monitor.success or monitor.failed:
        causes = [cause.value for _, cause in monitor.failures]
        raise DemonstrationFailed(f"{label}: success={monitor.success} {causes}")


def record_demonstration(
    env: WorkstationEnv,
    config: AppConfig,
    task: TaskSpec,
    seed: int,
    solver: PlacoArmSolver,
    noise: NoiseSettings | None = None,
    prelude: TaskSpec | None = None,
    miss: GraspMiss | None = None,
) -> EpisodeRecord:
    """One episode. With `noise` the executed commands are perturbed and the recorded action
    is the expert's plan (`switchvla.expert.noise`); without, the executed command is recorded.
    With `prelude` the expert first performs that task, unrecorded and without noise; with
    `miss` it then closes the gripper beside the target, unrecorded, and the recording starts
    there (gripper closed on nothing, contact 0) and the expert reopens over
    `miss.reopen_steps` steps."""
    obs = env.reset(seed)
    if prelude is not None:
        if prelude.target == task.target:
            raise ValueError(f"prelude {prelude.name!r} acts on {task.name!r}'s target")
        obs = perform_unrecorded(env, config, prelude, obs, solver, seed)
    if miss is not None:
        obs = perform_miss(env, config, task, obs, solver, seed, miss)
    expert = ScriptedExpert(config.robot, config.scene, solver, np.random.default_rng(seed))
    expert.start(task, obs, open_steps=None if miss is None else miss.reopen_steps)
    perturb = None
    if noise is not None and noise.sigma > 0:
        arm = config.robot.arm_index(task.arm)
        perturb = ExecutionNoise(
            noise,
            config.robot.arm_slice(arm),
            config.robot.gripper_index(arm),
            config.robot.home_gripper,
            env.control_dt,
            np.random.default_rng([seed, 1]),
        )
    # As the judge after a switch: the prelude's object may be touched (it may sit on the
    # plate this task places on).
    tolerated = frozenset() if prelude is None else frozenset({prelude.target})
    monitor = TaskMonitor(
        task, config.scene, config.criteria, env.sim.control_hz, tolerated=tolerated
    )
    arms = [arm.name for arm in config.robot.arms]
    frames: dict[str, list] = {k: [] for k in ("state", "action", "contact", "grip", "phase")}
    images: dict[str, list] = {name: [] for name in env.camera_names}
    poses: dict[str, list] = {name: [] for name in obs.object_poses}
    rest = 0
    for _ in range(MAX_STEPS):
        monitor.update(obs)  # the phase of frame t describes observation t
        action = expert.act(obs)
        for name, image in obs.images.items():
            images[name].append(image)
        for name, pose in obs.object_poses.items():
            poses[name].append(pose)
        frames["state"].append(obs.joint_positions)
        frames["contact"].append(task.target in obs.gripper_contacts[task.arm])
        frames["grip"].append([bool(obs.gripper_contacts[a]) for a in arms])
        frames["phase"].append(int(monitor.phase))
        if perturb is None:
            obs = env.step(action)
            frames["action"].append(env.target.copy())  # what was executed, after the filter
        else:
            obs = env.step(perturb.perturb(action, expert.upcoming(perturb.fade_steps)))
            frames["action"].append(action)  # the plan: the way back from the perturbed state
        rest = rest + 1 if expert.done else 0
        if rest >= REST_FRAMES:
            break
    _require_success(monitor, obs, f"{task.name} seed {seed}")
    return EpisodeRecord(
        scene=config.scene.name,
        task=task.name,
        instruction=task.instruction,
        seed=seed,
        fps=env.sim.control_hz,
        images={name: np.stack(stack) for name, stack in images.items()},
        state=np.asarray(frames["state"], dtype=np.float32),
        action=np.asarray(frames["action"], dtype=np.float32),
        contact_state=np.asarray(frames["contact"], dtype=np.int8),
        object_poses={name: np.asarray(stack, dtype=np.float32) for name, stack in poses.items()},
        gripper_contact=np.asarray(frames["grip"], dtype=np.int8),
        phase=np.asarray(frames["phase"], dtype=np.int8),
        success=True,
        extras={
            "arm": task.arm,
            "target": task.target,
            "task_id": task.id,
            "kind": task.kind,
            **({} if noise is None else {"noise": asdict(noise)}),
            **({} if prelude is None else {"prelude": prelude.name}),
            **({} if miss is None else {"miss": asdict(miss)}),
        },
    )
