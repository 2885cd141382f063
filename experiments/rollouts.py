"""`python -m experiments.rollouts --scene S --policy P --suite pairwise --trials 2 --out DIR`

Closed-loop trials of a policy recorded as a dataset, for the pose estimator (DAgger applied to
perception). The demonstrations show only the expert's states: near a grasp the hand is always
aligned with its object, and a hand never closes on nothing. A camera policy's own trials
reach states they never show (a hand arriving 2 cm or 0.2 rad off after a late switch, a
gripper lifted empty), and there an estimator trained on the demonstrations reads the object
where the hand is. Every frame of a rollout pairs what the cameras and joints saw with the
poses the simulator recorded, whatever the policy did, so the estimator can be trained on the
states its policy visits: `pose_estimation train --dataset DEMOS... ROLLOUTS`.

The switches are injected as in `switchvla.eval` (same scenarios, triggers and judge); seeds
start at `--seed-base` (5000: away from the evaluated layouts, 1000+). Each episode is written
atomically under (first task, seed); re-running the command skips the episodes already there.
The episodes are marked `extras["source"] = "rollout"` and their actions are the policy's, so
the policy trainer refuses them.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np
from tqdm import tqdm

from switchvla.config import AppConfig, group_choices
from switchvla.data.episode import PHASE_PRE_CONTACT, EpisodeRecord
from switchvla.eval.scenario import Scenario
from switchvla.sim.observation import Observation

#: `extras["source"]` of a recorded rollout: not a demonstration.
ROLLOUT_SOURCE = "rollout"
DEFAULT_SEED_BASE = 5000


class FrameRecorder:
    """The frames of one trial, as `run_trial`'s `on_frame` hands them over."""

    def __init__(self, arms: list[str]) -> None:
        self.arms = arms
        self.images: dict[str, list[np.ndarray]] = {}
        self.poses: dict[str, list[np.ndarray]] = {}
        self.state: list[np.ndarray] = []
        self.action: list[np.ndarray] = []
        self.grip: list[list[bool]] = []

    def __call__(self, obs: Observation, executed: np.ndarray) -> None:
        if not obs.images:
            raise ValueError("the observation has no images: rollouts need sim.render=true")
        for name, image in obs.images.items():
            self.images.setdefault(name, []).append(image)
        for name, pose in obs.object_poses.items():
            self.poses.setdefault(name, []).append(np.asarray(pose, dtype=np.float32))
        self.state.append(np.asarray(obs.joint_positions, dtype=np.float32))
        self.action.append(np.asarray(executed, dtype=np.float32))
        self.grip.append([bool(obs.gripper_contacts[a]) for a in self.arms])

    def episode(
        self, config: AppConfig, scenario: Scenario, seed: int, success: bool, policy: str
    ) -> EpisodeRecord:
        first = scenario.resolve(config.tasks)[0]
        n = len(self.state)
        contact = np.array(
            [g[self.arms.index(first.arm)] for g in self.grip], dtype=np.int8
        )  # the acting gripper touches something: the estimator does not read it
        return EpisodeRecord(
            scene=config.scene.name,
            task=first.name,
            instruction=first.instruction,
            seed=seed,
            fps=config.sim.control_hz,
            images={name: np.stack(stack) for name, stack in self.images.items()},
            state=np.stack(self.state),
            action=np.stack(self.action),
            contact_state=contact,
            object_poses={name: np.stack(stack) for name, stack in self.poses.items()},
            gripper_contact=np.asarray(self.grip, dtype=np.int8),
            phase=np.full(n, PHASE_PRE_CONTACT, dtype=np.int8),
            success=bool(success),
            extras={
                "source": ROLLOUT_SOURCE,
                "policy": policy,
                "scenario": scenario.name,
                "tasks": list(scenario.tasks),
                "arm": first.arm,
                "target": first.target,
                "task_id": first.id,
            },
        )


def _roll(job: tuple[Scenario, int]) -> EpisodeRecord:
    from switchvla.eval.evaluate import _WORKER, make_policy
    from switchvla.eval.runner import run_trial

    scenario, seed = job
    config, env = _WORKER["config"], _WORKER["env"]
    policy = make_policy(_WORKER["policy_spec"], env, config, seed)
    recorder = FrameRecorder([arm.name for arm in config.robot.arms])
    trial = run_trial(env, policy, scenario, config, seed, on_frame=recorder)
    spec = _WORKER["policy_spec"]
    return recorder.episode(config, scenario, seed, trial.result.success, spec)


def jobs_of(scenarios: list[Scenario], trials: int, seed_base: int) -> list[tuple[Scenario, int]]:
    """(scenario, seed) of every trial: every trial its own layout, as `--layouts distinct`."""
    from switchvla.eval.evaluate import trial_seed

    return [
        (scenario, trial_seed(scenario, i, len(scenarios), k, seed_base, "distinct"))
        for k in range(trials)
        for i, scenario in enumerate(scenarios)
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.rollouts",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", default="workstation1", help=f"one of {group_choices('scene')}")
    parser.add_argument("--policy", required=True, help="a checkpoint path (or 'scripted')")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--suite", default="pairwise", help="single, pairwise or long")
    source.add_argument("--scenario", type=Path, help="a scenario YAML file")
    parser.add_argument("--trials", type=int, default=2, help="trials per scenario")
    parser.add_argument("--seed-base", type=int, default=DEFAULT_SEED_BASE)
    parser.add_argument("--out", type=Path, required=True, help="dataset (created or resumed)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("overrides", nargs="*", help="hydra overrides")
    args = parser.parse_args(argv)
    if args.scene not in group_choices("scene"):
        parser.error(f"unknown scene {args.scene!r}; valid: {group_choices('scene')}")
    if args.policy != "scripted" and not Path(args.policy).exists():
        parser.error(f"--policy {args.policy!r}: no such checkpoint (or use 'scripted')")
    if args.trials < 1 or args.workers < 1:
        parser.error("--trials and --workers must be at least 1")

    from switchvla.collect import dataset_spec
    from switchvla.data.lerobot_writer import DatasetWriter
    from switchvla.eval.evaluate import _init, evaluation_setup
    from switchvla.policies.checkpoint import CheckpointError

    try:
        overrides, config, scenarios = evaluation_setup(
            args.scene, args.policy, args.overrides, True, args.suite, args.scenario
        )
    except (CheckpointError, ValueError, FileNotFoundError) as error:
        parser.error(str(error))
    writer = DatasetWriter(args.out) if (args.out / "meta").is_dir() else None
    jobs = [
        (s, seed)
        for s, seed in jobs_of(scenarios, args.trials, args.seed_base)
        if writer is None or not writer.has_episode((s.resolve(config.tasks)[0].name, seed))
    ]
    if not jobs:
        print("nothing to record: the dataset is complete")
        return 0
    print(f"recording {len(jobs)} rollouts into {args.out} ({args.workers} worker(s))", flush=True)
    started = time.perf_counter()
    executor = None
    if args.workers > 1 and len(jobs) > 1:
        executor = ProcessPoolExecutor(
            args.workers,
            mp_context=mp.get_context("spawn"),
            initializer=_init,
            initargs=(overrides, args.policy),
        )
    else:
        _init(overrides, args.policy)
    successes, frames = 0, 0
    progress = tqdm(total=len(jobs), unit="rollout", disable=None)
    try:
        pending = list(jobs)
        futures: set = set()
        while pending or futures:
            if executor is None:
                done = [_roll(pending.pop(0))]
            else:
                while pending and len(futures) < 2 * args.workers:
                    futures.add(executor.submit(_roll, pending.pop(0)))
                finished, futures = wait(futures, return_when=FIRST_COMPLETED)
                done = [f.result() for f in finished]
            for episode in done:
                if writer is None:
                    writer = DatasetWriter(args.out, dataset_spec(episode, config))
                writer.write_episode(episode)
                successes += episode.success
                frames += episode.length
                progress.update(1)
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    if writer is not None:
        writer.close()
    print(
        f"done in {time.perf_counter() - started:.0f} s: {len(jobs)} rollouts, {frames} frames, "
        f"{successes} succeeded"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
