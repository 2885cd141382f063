"""Running many trials of many scenarios, in parallel worker processes, resumably.

Each trial's verdict and step log is written atomically to `<out>/trials/<scenario>/<k>.json`;
a re-run skips the trials already there, so a killed evaluation resumes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import re
from collections import defaultdict
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from switchvla.config import AppConfig, load_config
from switchvla.eval.scenario import Scenario
from switchvla.io_utils import write_json
from switchvla.parallel import exit_with_parent

_WORKER: dict = {}


def make_policy(spec: str, env, config: AppConfig, seed: int):
    """`scripted` (the switching expert) or a checkpoint path (a learned policy)."""
    if spec == "scripted":
        from switchvla.expert.policy import ExpertPolicy
        from switchvla.expert.solver import PlacoArmSolver

        solver = PlacoArmSolver(env.kinematics)
        return ExpertPolicy(config.robot, config.scene, config.tasks, solver, seed)
    from switchvla.policy.loading import load_policy  # the learned policies

    return load_policy(spec, config)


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
    policy = make_policy(_WORKER["policy_spec"], env, config, seed)
    trial = run_trial(env, policy, scenario, config, seed, record_frames=keep_frames)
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
        "log": [asdict(step) for step in trial.log],
    }
    if keep_frames and trial.frames:
        record["_frames"] = np.stack(trial.frames)
    return record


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
) -> list[dict]:
    """Every (scenario, trial) verdict, from disk where already done, else by running it."""
    records: list[dict] = []
    jobs = []
    for scenario in scenarios:
        for k in range(trials):
            path = trial_path(out, scenario, k)
            if path.is_file():
                try:
                    records.append(json.loads(path.read_text()))
                    continue
                except json.JSONDecodeError:
                    path.unlink()  # a torn file from a kill: run the trial again
            seed = (seed_base if scenario.seed is None else int(scenario.seed)) + k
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

    def store(record: dict) -> None:
        frames = record.pop("_frames", None)
        if frames is not None and on_frames is not None:
            on_frames(record, frames)
        scenario = next(s for s in scenarios if s.name == record["scenario"])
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
    return records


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
    long_rates = {}
    for name, rows in long.items():
        matrix = np.array(rows, dtype=float)
        long_rates[name] = {f"length_{k + 2}": float(v) for k, v in enumerate(matrix.mean(axis=0))}
    return {
        "success": {case: float(np.mean(v)) for case, v in by_case.items()},
        "long": long_rates,
        "per_scenario": {name: float(np.mean(v)) for name, v in by_scenario.items()},
        "failures": dict(failures),
        "trials": len(records),
        "unsafe_commands_executed": int(sum(r["unsafe_commands_executed"] for r in records)),
        "collisions": int(sum(r["collisions"] for r in records)),
    }
