"""Running many trials of many scenarios, in parallel worker processes, resumably.

Each trial's verdict and step log is written atomically to `<out>/trials/<scenario>/<k>.json`;
a re-run skips the trials already there, so a killed evaluation resumes. A stored trial run
with another seed (another `seed_base` or layout rule) or by another policy (each record
holds the digest of the checkpoint's files, `policy_identity`) is an error, not a silent mix,
and so is a file there that is not its trial's record (`stored_trial`).

Layouts (the seed of trial k of the i-th of n scenarios): `distinct` gives every trial of a
suite its own seed, seed_base + k * n + i, so a pairwise suite with one trial per pair still
sees as many layouts as trials (and more trials keep the seeds already run); `shared` gives
trial k of every scenario seed_base + k, every scenario on the same few layouts (the rule of
the figures published before `distinct` existed). A scenario file's own `seed` s gives s + k.
"""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import re
import time
from collections import defaultdict
from collections.abc import Callable, Collection
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from switchvla.config import AppConfig, load_config
from switchvla.errors import ScenarioError, UserError
from switchvla.eval.scenario import Scenario
from switchvla.eval.stored_trial import read_trial
from switchvla.io_utils import write_json
from switchvla.parallel import exit_with_parent
from switchvla.policies.remote import is_remote

_WORKER: dict = {}


LAYOUTS = ("distinct", "shared")


class ResumeMismatch(UserError, ValueError):
    """The output folder holds trials of another evaluation."""


def trial_seed(
    scenario: Scenario, index: int, count: int, trial: int, seed_base: int, layouts: str
) -> int:
    """The seed (object layout) of trial `trial` of scenario `index` of `count`; see above."""
    if scenario.seed is not None:
        return int(scenario.seed) + trial
    if layouts == "shared":
        return seed_base + trial
    return seed_base + trial * count + index


def policy_identity(spec: str) -> str:
    """`scripted`, or a digest of the checkpoint's files and the pose estimator's beside
    them: what a stored trial was run with, whatever the folder is called now."""
    if spec == "scripted":
        return "scripted"
    if is_remote(spec):
        from switchvla.policies.remote.client import served_metadata

        return f"served {served_metadata(spec).identity}"
    from switchvla.policies.loading import policy_files

    digest = hashlib.sha256()
    for part in policy_files(spec):
        digest.update(Path(part).read_bytes())
    return f"sha256:{digest.hexdigest()[:16]}"


def make_policy(spec: str, env, config: AppConfig, seed: int):
    """`scripted` (the switching expert), a checkpoint path (a learned policy) or the address
    of a policy server (`ws://HOST:PORT`, checked against `config`)."""
    if is_remote(spec):
        from switchvla.policies.remote.client import RemotePolicy
        from switchvla.policies.remote.setup import check_served

        policy = RemotePolicy(spec, seed)
        check_served(policy.metadata, config, spec)
        return policy
    if spec == "scripted":
        from switchvla.expert.policy import ExpertPolicy
        from switchvla.expert.solver import PlacoArmSolver

        solver = PlacoArmSolver(env.kinematics)
        return ExpertPolicy(config.robot, config.scene, config.tasks, solver, seed)
    from switchvla.policies.loading import load_policy  # the learned policies

    return load_policy(spec, config)


def policy_overrides(spec: str, overrides: list[str], scene: str) -> list[str]:
    """Config overrides a policy brings along: a checkpoint's camera views on `scene` (less
    what the user's `overrides` set), a served policy's likewise, none for the scripted expert.
    Raises `CheckpointError` (or `RemotePolicyError`)."""
    if spec == "scripted":
        return []
    if is_remote(spec):
        from switchvla.policies.remote.setup import served_overrides

        return served_overrides(spec, overrides, scene)
    from switchvla.policies.loading import camera_overrides

    return camera_overrides(spec, overrides, scene)


def policy_reads_images(spec: str) -> bool:
    """Must the simulator render for this policy? Not for the expert, nor for a served policy
    that reads no camera."""
    if spec == "scripted":
        return False
    if is_remote(spec):
        from switchvla.policies.remote.client import served_metadata

        return bool(served_metadata(spec).cameras)
    return True


def policy_label(spec: str) -> str:
    """The policy's name in tables: `scripted`, the checkpoint folder, or `NAME@ADDRESS`."""
    if spec == "scripted":
        return spec
    if is_remote(spec):
        from switchvla.policies.remote.client import RemoteAddress, served_metadata

        return f"{served_metadata(spec).policy}@{RemoteAddress.parse(spec).url}"
    return Path(spec).name


def evaluation_setup(
    scene: str,
    policy: str,
    overrides: list[str],
    render: bool,
    suite: str,
    scenario_file: Path | None,
) -> tuple[list[str], AppConfig, list[Scenario]]:
    """The overrides, config and scenarios of a run of `policy` on `scene`: the checkpoint's
    camera views, then the user's overrides; a scenario file, else the built-in `suite`.
    Raises a `UserError` (checkpoint, config, scenario) with a message for the user."""
    from switchvla.eval.scenario import builtin_suite
    from switchvla.tasks.phrasing import Phrasebook

    brought = policy_overrides(policy, overrides, scene)
    flag = "true" if render else "false"
    composed = [f"scene={scene}", f"sim.render={flag}", *brought, *overrides]
    config = load_config(composed)
    if scenario_file is not None:
        scenarios = [read_scenario(scenario_file, config)]
    else:
        try:
            book = Phrasebook.from_dict(config.raw["phrasing"]) if suite == "paraphrase" else None
            scenarios = builtin_suite(suite, scene, config.tasks, book)
        except ValueError as error:
            raise ScenarioError(f"--suite {suite}: {error}") from error
    return composed, config, scenarios


def read_scenario(path: Path, config: AppConfig) -> Scenario:
    """A scenario file of `config`'s scene, checked against that scene (`eval/scenario.py`);
    every error, a missing file included, a `ScenarioError` raised before any simulator starts."""
    from switchvla.eval.scenario import load_scenario_file

    if not Path(path).is_file():
        raise ScenarioError(f"--scenario {path}: no such file")
    return load_scenario_file(path, config.tasks, config.scene)  # raises only ScenarioError


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def trial_path(out: Path, scenario: Scenario, index: int) -> Path:
    return out / "trials" / _slug(scenario.name) / f"{index:03d}.json"


def _init(overrides: list[str], policy_spec: str) -> None:
    exit_with_parent()
    from switchvla.sim.env import WorkstationEnv

    config = load_config(overrides)
    env = WorkstationEnv.from_config(config)
    _WORKER.update(config=config, env=env, policy_spec=policy_spec, policies={})


def _run(job: tuple[Scenario, int, int, bool]) -> dict:
    from switchvla.eval.runner import run_trial

    scenario, index, seed, keep_frames = job
    config, env = _WORKER["config"], _WORKER["env"]
    started = time.perf_counter()
    policy = make_policy(_WORKER["policy_spec"], env, config, seed)
    trial = run_trial(env, policy, scenario, config, seed, record_frames=keep_frames)
    wall_s = time.perf_counter() - started
    result = trial.result
    record = {
        "scenario": scenario.name,
        "case": result.case,
        "tasks": list(scenario.tasks),
        "trial": index,
        "seed": seed,
        "success": result.success,
        "accumulated": result.accumulated,
        "failure": result.failure,
        "stages": [asdict(s) | {"success": s.success} for s in result.stages],
        "steps": result.steps,
        "unsafe_commands_executed": trial.unsafe_commands_executed,
        "collisions": trial.collisions,
        "wall_s": round(wall_s, 3),  # policy built and trial run, in its worker
        "log": [asdict(step) for step in trial.log],
    }
    if keep_frames and trial.frames:
        record["_frames"] = np.stack(trial.frames)
    return record


def check_cases(scenarios: list[Scenario], cases: Collection[str] | None) -> None:
    """`cases` (None: all) must be cases the scenarios hold; a ValueError names those."""
    if cases is None:
        return
    held = sorted({s.case for s in scenarios})
    if not cases or set(cases) - set(held):
        raise ValueError(f"cases {sorted(cases)} invalid here; this suite holds {held}")


def run_trials(
    overrides: list[str],
    policy_spec: str,
    scenarios: list[Scenario],
    trials: int,
    out: Path,
    workers: int = 1,
    seed_base: int = 1000,
    on_frames: Callable[[dict, np.ndarray], None] | None = None,
    video_trials: int = 0,
    layouts: str = "distinct",
    cases: Collection[str] | None = None,
    throughput: dict | None = None,
) -> list[dict]:
    """Every (scenario, trial) verdict, from disk where already done, else by running it.
    `cases` (e.g. `{"late"}`) runs only the scenarios of those cases, each trial on the layout
    it has in the whole suite, so a subset's trials are the same trials as the full run's.
    `throughput`, if given, receives this call's trials run, workers, wall time and trials
    per minute (the trials read back from disk not counted)."""
    if layouts not in LAYOUTS:
        raise ValueError(f"layouts {layouts!r} invalid; valid: {list(LAYOUTS)}")
    check_cases(scenarios, cases)
    records: list[dict] = []
    jobs = []
    identity = policy_identity(policy_spec)
    for i, scenario in enumerate(scenarios):
        if cases is not None and scenario.case not in cases:
            continue
        for k in range(trials):
            seed = trial_seed(scenario, i, len(scenarios), k, seed_base, layouts)
            path = trial_path(out, scenario, k)
            if path.is_file():
                record = read_trial(path, scenario.name, k)
                if record is not None:
                    if record["seed"] != seed:
                        raise ResumeMismatch(
                            f"{path} was run with seed {record['seed']}, this evaluation "
                            f"gives that trial seed {seed} (another seed base or layouts): "
                            "use another output folder"
                        )
                    if record.setdefault("policy", identity) != identity:
                        raise ResumeMismatch(
                            f"{path} was run by policy {record['policy']}, not by "
                            f"{policy_spec} ({identity}): use another output folder"
                        )
                    records.append(record)
                    continue
            jobs.append((scenario, k, seed, k < video_trials))
    executor = None
    if workers > 1 and len(jobs) > 1:
        executor = ProcessPoolExecutor(
            workers,
            mp_context=mp.get_context("spawn"),
            initializer=_init,
            initargs=(overrides, policy_spec),
        )
    elif jobs:
        _init(overrides, policy_spec)
    progress = tqdm(total=len(jobs), unit="trial", disable=None)
    started = time.perf_counter()

    def store(record: dict) -> None:
        frames = record.pop("_frames", None)
        if frames is not None and on_frames is not None:
            on_frames(record, frames)
        scenario = next(s for s in scenarios if s.name == record["scenario"])
        record["policy"] = identity
        write_json(trial_path(out, scenario, record["trial"]), record)
        records.append(record)
        progress.update(1)

    try:
        if executor is None:
            for job in jobs:
                store(_run(job))
        else:
            pending = set()
            queue = list(jobs)
            while queue or pending:
                while queue and len(pending) < 2 * workers:
                    pending.add(executor.submit(_run, queue.pop(0)))
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    store(future.result())
    finally:
        progress.close()
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    if throughput is not None:
        wall = time.perf_counter() - started
        throughput.update(
            trials_run=len(jobs),
            workers=workers,
            wall_s=round(wall, 1),
            trials_per_minute=round(60.0 * len(jobs) / wall, 2) if jobs and wall > 0 else None,
        )
    return records


def median_wall(records: list[dict]) -> float | None:
    """The median of the trials' `wall_s` (trials written before it was recorded: left out)."""
    walls = [float(r["wall_s"]) for r in records if r.get("wall_s") is not None]
    return round(float(np.median(walls)), 2) if walls else None


def switch_reached(records: list[dict]) -> tuple[dict[str, float], dict[str, float]]:
    """Per switch phase: how often A got to the switch, and success among those trials.

    The paper's rate multiplies both; apart they tell a policy that cannot do A (a single-task
    weakness) from one that does A and then fails the switch.
    """
    reached: dict[str, list[bool]] = defaultdict(list)
    given: dict[str, list[bool]] = defaultdict(list)
    for record in records:
        if record["case"] in ("none", "long") or not record.get("stages"):
            continue
        got_there = bool(record["stages"][0]["reached"])
        reached[record["case"]].append(got_there)
        if got_there:
            given[record["case"]].append(bool(record["success"]))
    return (
        {case: float(np.mean(v)) for case, v in reached.items()},
        {case: float(np.mean(v)) for case, v in given.items()},
    )


def filter_steps(records: list[dict]) -> dict[str, int]:
    """Control steps at which the safety filter changed the command, per kind of binding
    constraint ("collision", "acceleration", "gripper", ...), with "steps" the steps in all.

    How hard the filter worked to keep a policy inside the limits: the expert's plans need no
    correction but gripper clipping, a learned policy's approach can lean on the table margin."""
    counts: dict[str, int] = defaultdict(int)
    for record in records:
        counts["steps"] += int(record.get("steps", 0))
        for step in record.get("log", ()):
            for kind in {name.split(":", 1)[0] for name in step["filter_active"]}:
                counts[kind] += 1
    return dict(sorted(counts.items()))


def summarize(records: list[dict]) -> dict:
    """Rates in [0, 1]: per case (none/early/mid/late/time), per scenario, long per length."""
    by_case: dict[str, list[bool]] = defaultdict(list)
    by_scenario: dict[str, list[bool]] = defaultdict(list)
    failures: dict[str, int] = defaultdict(int)
    long: dict[str, list[list[bool]]] = defaultdict(list)
    for record in records:
        case = record["case"]
        by_scenario[record["scenario"]].append(bool(record["success"]))
        if case == "long":
            # A trial that failed early has no verdicts for the later lengths: failed too.
            transitions = len(record["tasks"]) - 1
            accumulated = list(record["accumulated"])[:transitions]
            long[record["scenario"]].append(
                accumulated + [False] * (transitions - len(accumulated))
            )
        else:
            by_case[case].append(bool(record["success"]))
        if not record["success"] and record["failure"]:
            failures[record["failure"]] += 1
    reached, given = switch_reached(records)
    long_rates = {}
    for name, rows in long.items():
        matrix = np.array(rows, dtype=float)
        long_rates[name] = {f"length_{k + 2}": float(v) for k, v in enumerate(matrix.mean(axis=0))}
    return {
        "success": {case: float(np.mean(v)) for case, v in by_case.items()},
        "long": long_rates,
        "reached_switch": reached,
        "success_given_reached": given,
        "per_scenario": {name: float(np.mean(v)) for name, v in by_scenario.items()},
        "failures": dict(failures),
        "trials": len(records),
        "unsafe_commands_executed": int(sum(r["unsafe_commands_executed"] for r in records)),
        "collisions": int(sum(r["collisions"] for r in records)),
        "filter_steps": filter_steps(records),
        # steps at which a served policy replied too late and the robot held its target
        "policy_holds": int(
            sum(bool(step.get("policy_hold")) for r in records for step in r.get("log", ()))
        ),
    }
