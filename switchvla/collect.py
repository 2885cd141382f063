"""`python -m switchvla.collect --scene workstation1 --episodes-per-task 50 --out DIR`

Records scripted demonstrations of every task of a scene into a LeRobot v3 dataset. Each
episode is written atomically; re-running the same command skips the episodes already there,
so a killed collection resumes without duplicates. Seeds are `--seed-base + k`; a seed the
expert fails on is logged and skipped. `--noise-sigma` perturbs the executed commands and
records the plan (DART; `switchvla/expert/noise.py`). `--prelude-fraction p` starts a fraction p
of the demonstrations where another task left the scene (the expert performs that task first,
unrecorded; `choose_prelude` in `switchvla/expert/recorder.py`). `--miss-fraction p` starts a
fraction p of the pick demonstrations after a missed grasp of their own object (the gripper
closed beside it, unrecorded; `choose_miss`), so that they show the retry and that a gripper
closed on nothing is not in contact. `--region-scale s` widens every
object's placement region s times (evaluations keep the scene's), so that objects at the edge
of the evaluated region lie inside the data. Per-task home poses (the mean first
action of each task's demonstrations) are stored with the dataset.

A resume must record what the dataset records: the robot, scene, cameras and their mounts,
render size, control rate and every option above but the seed base and counts are stored in
`meta/switchvla.json` and compared (`switchvla/expert/collection_spec.py`); a mismatch is
refused before anything is recorded, naming each differing field with both values.
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing as mp
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np
from tqdm import tqdm

from switchvla import cli
from switchvla.config import group_choices, load_config
from switchvla.errors import ConfigError
from switchvla.parallel import exit_with_parent

log = logging.getLogger("switchvla.collect")

_WORKER: dict = {}


def _init_worker(
    overrides: list[str],
    noise=None,
    prelude_fraction: float = 0.0,
    region_scale: float = 1.0,
    miss_fraction: float = 0.0,
) -> None:
    exit_with_parent()
    from switchvla.expert.solver import PlacoArmSolver
    from switchvla.sim.env import WorkstationEnv

    config = load_config(overrides)
    env = WorkstationEnv.from_config(config)
    _WORKER.update(
        config=config,
        env=env,
        solver=PlacoArmSolver(env.kinematics),
        noise=noise,
        prelude_fraction=prelude_fraction,
        region_scale=region_scale,
        miss_fraction=miss_fraction,
    )


def _record(job: tuple[str, int]):
    from switchvla.expert.motion import UnreachableError
    from switchvla.expert.recorder import (
        DemonstrationFailed,
        choose_miss,
        choose_prelude,
        record_demonstration,
    )
    from switchvla.tasks.spec import find_task

    task_name, seed = job
    config = _WORKER["config"]
    task = find_task(config.tasks, task_name)
    try:
        episode = record_demonstration(
            _WORKER["env"],
            config,
            task,
            seed,
            _WORKER["solver"],
            noise=_WORKER["noise"],
            prelude=choose_prelude(task, config.tasks, seed, _WORKER["prelude_fraction"]),
            miss=choose_miss(task, seed, _WORKER["miss_fraction"]),
        )
        # How the dataset was collected, for its model cards (`switchvla.training.ship`).
        if _WORKER["prelude_fraction"]:
            episode.extras["prelude_fraction"] = _WORKER["prelude_fraction"]
        if _WORKER["miss_fraction"]:
            episode.extras["miss_fraction"] = _WORKER["miss_fraction"]
        if _WORKER["region_scale"] != 1.0:
            episode.extras["region_scale"] = _WORKER["region_scale"]
        return job, episode, None
    except (DemonstrationFailed, UnreachableError) as error:
        return job, None, str(error)


def dataset_spec(episode, config):
    """The spec of a dataset whose first episode is `episode`, recorded with `config`'s robot
    (its identity too), wrist camera and top camera (what `ship` and the frame caches read
    back)."""
    from switchvla.data.spec import DatasetSpec

    return DatasetSpec.for_episode(
        episode,
        config.robot.command_names,
        robot_type=config.robot.name,
        robot=config.robot.identity.to_dict(),
        arm_names=tuple(a.name for a in config.robot.arms),
        wrist_camera=config.robot.wrist_camera.to_dict(),
        top_camera=config.scene.top_camera.to_dict(),
    )


def region_overrides(config, scale: float) -> list[str]:
    """Hydra overrides that widen every object's placement region `scale` times."""
    return [
        f"scene.objects.{obj.name}.region.half_extent="
        f"[{obj.region.half_extent[0] * scale:.5f},{obj.region.half_extent[1] * scale:.5f}]"
        for obj in config.scene.objects
    ]


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The checked command line (a `UsageError` names a bad flag); builds nothing."""
    parser = cli.ArgumentParser(
        prog="python -m switchvla.collect",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", default="workstation1", help=f"one of {group_choices('scene')}")
    parser.add_argument("--episodes-per-task", type=cli.integer(1), default=50)
    parser.add_argument("--tasks", nargs="*", default=None, help="task names or ids (default: all)")
    parser.add_argument(
        "--out", type=cli.folder, required=True, help="dataset (created or resumed)"
    )
    parser.add_argument(
        "--seed-base",
        type=int,
        default=None,
        help="first seed of each task (default 0); needed to resume a dataset LeRobot edited",
    )
    parser.add_argument(
        "--max-failures", type=cli.integer(0), default=20, help="per task, before giving up"
    )
    parser.add_argument(
        "--workers", type=cli.integer(1), default=1, help="parallel simulator processes"
    )
    parser.add_argument(
        "--noise-sigma",
        type=float,
        default=0.0,
        help="rad: perturb executed arm commands by this much (0: off; DART)",
    )
    parser.add_argument("--noise-tau", type=float, default=0.7, help="s: noise correlation time")
    parser.add_argument(
        "--noise-fade",
        type=float,
        default=2.0,
        help="s: noise fades to 0 this long around each gripper change",
    )
    parser.add_argument(
        "--prelude-fraction",
        type=float,
        default=0.0,
        help="start this fraction of demonstrations after another task, done unrecorded",
    )
    parser.add_argument(
        "--miss-fraction",
        type=float,
        default=0.0,
        help="start this fraction of pick demonstrations after a missed grasp, done unrecorded",
    )
    parser.add_argument(
        "--region-scale",
        type=cli.number(0, open_low=True),
        default=1.0,
        help="widen every object's placement region this many times (1: the scene's)",
    )
    parser.add_argument("overrides", nargs="*", help="hydra overrides, e.g. sim.image_height=96")
    args = parser.parse_args(argv)
    if args.scene not in group_choices("scene"):
        parser.error(f"unknown scene {args.scene!r}; valid: {group_choices('scene')}")
    if not 0.0 <= args.prelude_fraction <= 1.0:
        parser.error(f"--prelude-fraction must be in [0, 1], got {args.prelude_fraction}")
    if not 0.0 <= args.miss_fraction <= 1.0:
        parser.error(f"--miss-fraction must be in [0, 1], got {args.miss_fraction}")
    return args


@cli.entry_point
def main(argv: list[str]) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from switchvla.expert.noise import NoiseSettings

    try:
        noise = NoiseSettings(args.noise_sigma, args.noise_tau, args.noise_fade)
    except ValueError as error:
        raise ConfigError(str(error)) from error
    noise = noise if noise.sigma > 0 else None

    from switchvla.data.lerobot_writer import DatasetWriter
    from switchvla.expert.collection_spec import CollectOptions, collection_spec
    from switchvla.tasks.spec import find_task

    overrides = [f"scene={args.scene}", *args.overrides]
    config = load_config(overrides)
    if args.region_scale != 1.0:
        overrides += region_overrides(config, args.region_scale)
        config = load_config(overrides)
    try:
        tasks = [find_task(config.tasks, t) for t in args.tasks or ()] or list(config.tasks)
    except ValueError as error:
        raise ConfigError(f"--tasks: {error}") from error
    options = CollectOptions(noise, args.prelude_fraction, args.miss_fraction, args.region_scale)
    spec = collection_spec(config, options)
    started = time.perf_counter()
    writer = None
    if (args.out / "meta").is_dir():
        writer = DatasetWriter(args.out, spec)  # refuses a dataset recorded otherwise
    have: dict[str, int] = {}
    if writer is not None:
        from switchvla.data.lerobot_reader import DatasetReader

        episodes = DatasetReader(args.out).episodes
        _check_legacy_recording(writer, episodes, options)
        _check_identified(args, episodes)
        name_of = {t.instruction: t.name for t in tasks}  # rows LeRobot edited keep only this
        for info in episodes:
            name = name_of.get(info.task, info.task)
            have[name] = have.get(name, 0) + 1
    needed = {task.name: args.episodes_per_task - have.get(task.name, 0) for task in tasks}
    total = sum(max(n, 0) for n in needed.values())
    if total <= 0:
        if writer is not None:
            writer.close()
        print("nothing to collect: the dataset is complete")
        return 0
    print(f"collecting {total} episodes into {args.out} ({args.workers} worker(s))", flush=True)
    failures = {t.name: 0 for t in tasks}
    collected: dict[str, int] = dict.fromkeys(needed, 0)
    next_seed = {t.name: args.seed_base or 0 for t in tasks}
    in_flight: dict[str, int] = dict.fromkeys(needed, 0)

    def next_job(task_name: str) -> tuple[str, int] | None:
        """The next seed of a task still short of episodes (counting those being recorded)."""
        if collected[task_name] + in_flight[task_name] >= needed[task_name]:
            return None
        seed = next_seed[task_name]
        while writer is not None and writer.has_episode((task_name, seed)):
            seed += 1
        next_seed[task_name] = seed + 1
        in_flight[task_name] += 1
        return task_name, seed

    def refill(submit) -> None:
        for task in tasks:
            while (job := next_job(task.name)) is not None:
                submit(job)
                if pending_limit():
                    return

    context = mp.get_context("spawn")
    executor = None
    worker_args = (overrides, noise, args.prelude_fraction, args.region_scale, args.miss_fraction)
    if args.workers > 1:
        executor = ProcessPoolExecutor(
            args.workers, mp_context=context, initializer=_init_worker, initargs=worker_args
        )
    else:
        _init_worker(*worker_args)
    futures: set = set()
    ready: list = []

    def submit(job) -> None:
        if executor is None:
            ready.append(_record(job))
        else:
            futures.add(executor.submit(_record, job))

    def pending_limit() -> bool:
        return executor is None or len(futures) >= 2 * args.workers

    progress = tqdm(total=total, unit="episode", disable=None)
    gave_up = None
    try:
        refill(submit)
        while ready or futures:
            if executor is not None and not ready:
                finished, _ = wait(futures, return_when=FIRST_COMPLETED)
                futures.difference_update(finished)
                ready.extend(f.result() for f in finished)
            (task_name, _), episode, error = ready.pop(0)
            in_flight[task_name] -= 1
            if error is not None:
                failures[task_name] += 1
                log.info("skipped: %s", error)
                if failures[task_name] > args.max_failures:
                    limit = args.max_failures
                    gave_up = f"{task_name}: more than {limit} failed seeds (last: {error})"
                    break
            else:
                if writer is None:
                    writer = DatasetWriter(args.out, spec)
                writer.write_episode(episode)
                collected[task_name] += 1
                progress.update(1)
            refill(submit)
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    if gave_up is not None:  # the run's verdict, not a mistake in its input: exit 1
        kept = sum(collected.values())
        if writer is not None:
            writer.close()
        print(f"error: {gave_up}; the {kept} episode(s) recorded are kept", file=sys.stderr)
        return cli.EXIT_FAILED
    if writer is None:
        print("nothing to collect: the dataset is complete")
        return 0
    _store_home_poses(writer, args.out, tasks)
    writer.close()
    elapsed = time.perf_counter() - started
    print(f"done in {elapsed:.0f} s; failed seeds per task: {failures}")
    return 0


def _check_identified(args: argparse.Namespace, episodes: list) -> None:
    """Resuming skips stored (task, seed) pairs; LeRobot's edits drop the seeds, so without an
    explicit `--seed-base` past them a resumed collection would record those episodes again."""
    unknown = sum(e.seed is None for e in episodes)
    if unknown and args.seed_base is None:
        raise ConfigError(
            f"--seed-base: {unknown} episodes in {args.out} have no recorded seed (a LeRobot "
            "edit drops the project's episode columns), so resuming cannot tell which seeds "
            "are stored; pass --seed-base past the seeds used, or collect into a new folder"
        )


def _check_legacy_recording(writer, episodes, options) -> None:
    """A dataset created before its recording was stored: compare the options its episodes
    noted (the writer compared its layout); refuse, releasing the dataset, on a mismatch."""
    from switchvla.data.errors import SpecMismatchError
    from switchvla.data.layout import SWITCHVLA_PATH
    from switchvla.expert.collection_spec import legacy_mismatches

    if writer.spec.recording is not None or not episodes:
        return
    differences = legacy_mismatches(episodes[0].extras, options)
    if differences:
        writer.close()
        raise SpecMismatchError(writer.root / SWITCHVLA_PATH, differences)


def _store_home_poses(writer, root: Path, tasks) -> None:
    """Home pose of a task = the mean first action of its demonstrations (paper, sec. 3.4)."""
    from switchvla.data.lerobot_reader import DatasetReader, first_actions

    reader = DatasetReader(root)
    firsts = first_actions(reader.episodes, reader.arrays.action)
    writer.write_home_poses({task: np.mean(rows, axis=0).tolist() for task, rows in firsts.items()})


if __name__ == "__main__":
    sys.exit(main())
