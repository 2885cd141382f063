"""Controller speed: ms per safety-filter step (with collision rows active: the arms work next
to each other), per `check_chunk` of 100 steps, per minimum-jerk path and per IK solve, with
every available QP solver. Offline: the scene's table and fixtures, no MuJoCo.

Filter scenarios (both start with the hands 3.8 cm apart): "near", a random walk of both arms
with every third target aimed into the other arm (`filter_step_ms_*`, the headline figures);
"push", every target aimed into the other arm, so the QP runs at nearly every step. Each
solver is also timed on the very QPs the default solver met, and compared with its answers.
`current_command` is the previous target here; the simulator passes measured joints, which
costs the same.

Latency (`filter_latency`, and the flat `filter_step_ms_*` / `filter_step_competing_ms_*`
keys): the "near" scenario with the default solver, timed first as the machine is (its load
average is reported: "idle" is only idle on an idle machine) and then with a CPU-bound process
the bench starts itself, pinned to the last CPU (`--compete-cpu`; `--control-cpu` pins the
timed filter too, as a control loop owning its core). Besides median, p99 and max of the wall
time per step it reports the thread's CPU time per step, the fraction of steps the thread was
preempted in (wall minus CPU time is time the filter was not running) and, on a virtual
machine, the host's steal time (`steal_fraction`), which the guest sees as neither."""

from __future__ import annotations

import json
import os
import platform
import resource
import time
from dataclasses import replace

import numpy as np

from switchvla import cli
from switchvla.bench.contention import competing_process, default_cpu, other_cpu, own_core
from switchvla.bench.timing import summary, time_calls

#: The latency targets: p99 (ms) of a filter step idle and with a competing process.
LATENCY_TARGETS_MS = {"idle": 2.0, "competing": 5.0}

#: Joint 1 of the first (last) arm turned by -(+) this: the Panda's hands 3.8 cm apart, rows
#: active.
NEAR_TURN = 0.4


def _near_command(robot) -> np.ndarray:
    """Home with the first and last arms (left and right of a pair) turned towards each other."""
    command = robot.home_command.copy()
    command[robot.arm_slice(0).start] = -NEAR_TURN
    command[robot.arm_slice(robot.n_arms - 1).start] = NEAR_TURN
    return command


def _proposals(
    robot, start: np.ndarray, count: int, seed: int, push_every: int
) -> list[np.ndarray]:
    """Targets a policy might send while both arms work in the middle: a smooth random walk of
    both arms around `start`, every `push_every`-th step aimed into the other arm."""
    rng = np.random.default_rng(seed)
    offsets = np.cumsum(rng.normal(scale=0.02, size=(count, robot.command_dim)), axis=0)
    offsets = 0.15 * np.tanh(offsets / 0.15)
    proposals = []
    for i in range(count):
        proposal = start + offsets[i]
        if i % push_every == 0:
            proposal[robot.arm_slice(0).start] -= 0.3
            proposal[robot.arm_slice(robot.n_arms - 1).start] += 0.3
        proposals.append(proposal)
    return proposals


SCENARIOS = {
    # Both arms working next to each other; one step in three aimed into the other arm.
    "near": 3,
    # Every step aimed into the other arm: the QP runs nearly every step.
    "push": 1,
}


def _filter_run(filt, robot, proposals: list[np.ndarray]) -> dict:
    start = _near_command(robot)
    filt.reset(start)
    current = start
    samples, rows, solved, held = [], [], 0, 0
    for i, proposal in enumerate(proposals):
        begin = time.perf_counter()
        current, report = filt.filter(current, proposal)
        elapsed = (time.perf_counter() - begin) * 1e3
        if i >= 10:  # warm-up: first full evaluations, solver imports
            samples.append(elapsed)
            rows.append(report.collision_rows)
            solved += report.solver not in ("clip", "hold")
            held += report.held
    samples = np.asarray(samples)
    return {
        **summary(samples),
        "mean_ms": float(samples.mean()),
        "collision_rows_mean": float(np.mean(rows)),
        "steps_with_rows": float(np.mean(np.asarray(rows) > 0)),
        "qp_fraction": solved / len(samples),
        "held_fraction": held / len(samples),
    }


def _involuntary_switches() -> int:
    """Times this thread was preempted so far (0 where the count is not available)."""
    who = getattr(resource, "RUSAGE_THREAD", None)
    return 0 if who is None else resource.getrusage(who).ru_nivcsw


def _cpu_or_auto(text: str) -> int | str:
    """An argparse type: a CPU number (>= 0) or 'auto'."""
    return "auto" if text == "auto" else cli.integer(0)(text)


def _steal_ticks() -> tuple[int, int]:
    """(steal, total) clock ticks of all CPUs from /proc/stat ((0, 0) where there is none):
    the time a virtual machine's host ran something else on its CPUs, which the guest sees
    as wall time without CPU time and no preemption of its own."""
    try:
        with open("/proc/stat") as stat:
            fields = [int(v) for v in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def _latency(filt, robot, proposals: list[np.ndarray]) -> dict:
    """Wall and thread CPU time (ms) of each filter step over `proposals` after 10 warm-up
    steps: median, p99 and max, and the fraction of steps the thread was preempted in."""
    start = _near_command(robot)
    filt.reset(start)
    current = start
    wall, cpu, preempted = [], [], 0
    steal_before, total_before = _steal_ticks()
    for i, proposal in enumerate(proposals):
        switches = _involuntary_switches()
        begin, begin_cpu = time.perf_counter(), time.thread_time()
        current, _ = filt.filter(current, proposal)
        end, end_cpu = time.perf_counter(), time.thread_time()
        if i >= 10:
            wall.append((end - begin) * 1e3)
            cpu.append((end_cpu - begin_cpu) * 1e3)
            preempted += _involuntary_switches() > switches
    steal_after, total_after = _steal_ticks()
    wall_ms, cpu_ms = np.asarray(wall), np.asarray(cpu)
    return {
        "median_ms": float(np.median(wall_ms)),
        "p99_ms": float(np.percentile(wall_ms, 99)),
        "max_ms": float(wall_ms.max()),
        "cpu_median_ms": float(np.median(cpu_ms)),
        "cpu_p99_ms": float(np.percentile(cpu_ms, 99)),
        "cpu_max_ms": float(cpu_ms.max()),
        "preempted_fraction": preempted / wall_ms.size,
        "steal_fraction": (steal_after - steal_before) / max(total_after - total_before, 1),
        "n": int(wall_ms.size),
    }


def filter_latency(
    filt, robot, steps: int, compete_cpu: int | None, control_cpu: int | None = None
) -> dict:
    """`_latency` idle, then with a competing CPU-bound process pinned to `compete_cpu`; the
    filter's thread pinned to `control_cpu` in both (None: wherever the scheduler puts it)."""
    affinity = getattr(os, "sched_getaffinity", None)
    proposals = _proposals(robot, _near_command(robot), steps + 10, 0, SCENARIOS["near"])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    with own_core(control_cpu) as pinned:
        idle = _latency(filt, robot, proposals)
        with competing_process(compete_cpu) as competitor:
            competing = _latency(filt, robot, proposals)
    return {
        "idle": {**idle, "load_average_1min": load},
        "competing": {**competing, "competitor_cpu": competitor["cpu"]},
        "control_cpu": pinned,
        "targets_p99_ms": LATENCY_TARGETS_MS,
        "within_targets": {
            "idle": idle["p99_ms"] <= LATENCY_TARGETS_MS["idle"],
            "competing": competing["p99_ms"] <= LATENCY_TARGETS_MS["competing"],
        },
        "cpus": len(affinity(0)) if affinity else os.cpu_count(),
    }


def _recorded_problems(filt, robot, proposals: list[np.ndarray]) -> list[tuple]:
    """The QPs the filter solves over `proposals` (arguments of `solve_closest`)."""
    import control.safety_filter as module

    problems = []
    original = module.solve_closest

    def record(*args, **kwargs):
        problems.append((args, kwargs))
        return original(*args, **kwargs)

    module.solve_closest = record
    try:
        _filter_run(filt, robot, proposals)
    finally:
        module.solve_closest = original
    return problems


def _solver_accuracy(problems: list[tuple], solver: str, default: str) -> dict:
    """Each solver on the very same QPs: its time and its distance to the default's answer."""
    from control.qp import solve_closest
    from control.safety_filter_config import SafetyFilterConfig

    errors, times, failures = [], [], 0
    for args, _ in problems:
        target, weights, bounds, rows, _, _, tolerance, hessian = args
        options = SafetyFilterConfig(solver=solver).options_for(solver)
        begin = time.perf_counter()
        answer = solve_closest(target, weights, bounds, rows, solver, options, tolerance, hessian)
        times.append((time.perf_counter() - begin) * 1e3)
        expected = solve_closest(
            target,
            weights,
            bounds,
            rows,
            default,
            SafetyFilterConfig().options_for(default),
            tolerance,
            hessian,
        )
        if answer.ok and expected.ok:
            errors.append(float(np.abs(answer.x - expected.x).max()))
        else:
            failures += answer.ok != expected.ok
    return {
        "qp_ms_median": float(np.median(times)) if times else float("nan"),
        "qp_max_difference_to_default": max(errors) if errors else float("nan"),
        "qp_disagreements": failures,
        "qps_compared": len(problems),
    }


@cli.entry_point
def main(argv: list[str]) -> int:
    import qpsolvers

    from control.ik import ArmIK
    from control.safety_filter import SafetyFilter
    from control.safety_filter_config import SafetyFilterConfig
    from control.trajectory import PathLimits, minimum_jerk_path
    from robots.pinocchio_model import RobotKinematics
    from switchvla.config import load_config

    parser = cli.ArgumentParser(prog="python -m switchvla.bench control", description=__doc__)
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--steps", type=int, default=600, help="filter steps timed per solver")
    parser.add_argument("--chunks", type=int, default=40, help="check_chunk calls (100 steps)")
    parser.add_argument("--ik", type=int, default=20, help="IK solves timed")
    parser.add_argument(
        "--latency-steps", type=int, default=2000, help="filter steps timed idle and competing"
    )
    parser.add_argument(
        "--compete-cpu",
        type=int,
        default=default_cpu(),
        help="CPU the competing process is pinned to (default: the last one; -1: not pinned)",
    )
    parser.add_argument(
        "--control-cpu",
        type=_cpu_or_auto,
        default=None,
        help="CPU the timed filter is pinned to (default: not pinned; 'auto': one the "
        "competitor does not use)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("overrides", nargs="*", help="hydra overrides, e.g. controller.solver=osqp")
    args = parser.parse_args(argv)

    config = load_config([f"scene={args.scene}", *args.overrides])
    robot = config.robot
    kinematics = RobotKinematics(robot, config.scene.world_from_table, config.scene.obstacles())
    controller = SafetyFilterConfig.from_dict(config.controller)
    solvers: dict[str, dict] = {}
    problems = []
    for scenario, push_every in SCENARIOS.items():
        proposals = _proposals(robot, _near_command(robot), args.steps + 10, 0, push_every)
        for name in sorted(qpsolvers.available_solvers):
            filt = SafetyFilter(kinematics, replace(controller, solver=name))
            run = _filter_run(filt, robot, proposals)
            solvers.setdefault(name, {})[scenario] = run
        problems += _recorded_problems(SafetyFilter(kinematics, controller), robot, proposals)
    for name in solvers:
        solvers[name]["qp"] = _solver_accuracy(problems, name, controller.solver)
    compete_cpu = None if args.compete_cpu is None or args.compete_cpu < 0 else args.compete_cpu
    control_cpu = other_cpu(compete_cpu) if args.control_cpu == "auto" else args.control_cpu
    latency = filter_latency(
        SafetyFilter(kinematics, controller), robot, args.latency_steps, compete_cpu, control_cpu
    )

    filt = SafetyFilter(kinematics, controller)
    limits = PathLimits.from_configs(robot, controller)
    rng = np.random.default_rng(1)
    near = _near_command(robot)
    filt.reset(near)
    chunk_starts = [near + rng.normal(scale=0.05, size=robot.command_dim) for _ in range(8)]

    def chunk_of(i: int) -> np.ndarray:
        goal = chunk_starts[i % len(chunk_starts)]
        path = minimum_jerk_path(near, goal, limits).targets
        pad = np.repeat(path[-1:], max(0, 100 - len(path)), axis=0)
        return np.vstack([path, pad])[:100]

    chunks = [chunk_of(i) for i in range(args.chunks)]
    counter = iter(range(10**9))
    chunk_ms = time_calls(
        lambda: filt.check_chunk(near, chunks[next(counter) % len(chunks)]), args.chunks
    )

    pairs = [
        rng.uniform(robot.command_lower, robot.command_upper, size=(2, robot.command_dim))
        for _ in range(64)
    ]
    counter = iter(range(10**9))
    path_ms = time_calls(lambda: minimum_jerk_path(*pairs[next(counter) % 64], limits), 300)

    ik = ArmIK(kinematics)
    targets = []
    while len(targets) < args.ik:
        command = robot.home_command.copy()
        command[robot.arm_slice(0)] += rng.normal(scale=0.3, size=robot.arm_dof)
        command = np.clip(command, robot.command_lower + 0.05, robot.command_upper - 0.05)
        if kinematics.distances(command).min() > 0.05:
            kinematics.forward(command)
            targets.append(kinematics.frame_pose(kinematics.tcp_frames[0]))
    successes = []
    counter = iter(range(10**9))

    def solve_one():
        result = ik.solve("left", targets[next(counter) % len(targets)], robot.home_command)
        successes.append(result.success)

    ik_ms = time_calls(solve_one, args.ik, warmup=1)

    default = solvers[controller.solver]
    result = {
        "scene": args.scene,
        "default_solver": controller.solver,
        "filter_step_ms_median": latency["idle"]["median_ms"],
        "filter_step_ms_p99": latency["idle"]["p99_ms"],
        "filter_step_ms_max": latency["idle"]["max_ms"],
        "filter_step_competing_ms_median": latency["competing"]["median_ms"],
        "filter_step_competing_ms_p99": latency["competing"]["p99_ms"],
        "filter_step_competing_ms_max": latency["competing"]["max_ms"],
        "filter_latency": latency,
        "filter_step_push_ms_median": default["push"]["median_ms"],
        "filter_step_push_ms_p99": default["push"]["p99_ms"],
        "solvers": solvers,
        "check_chunk_100_ms_median": float(np.median(chunk_ms)),
        "check_chunk_100_ms_p99": float(np.percentile(chunk_ms, 99)),
        "min_jerk_path_ms_median": float(np.median(path_ms)),
        "ik_solve_ms_median": float(np.median(ik_ms)),
        "ik_solve_ms_p99": float(np.percentile(ik_ms, 99)),
        "ik_success_rate": float(np.mean(successes)),
        "collision_pairs": len(kinematics.pairs),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"safety filter step ({args.steps} steps per scenario, arms next to each other):")
    for name, runs in solvers.items():
        mark = " (default)" if name == controller.solver else ""
        for scenario in SCENARIOS:
            run = runs[scenario]
            print(
                f"  {name:<8} {scenario:<5} median {run['median_ms']:.3f} ms  "
                f"p99 {run['p99_ms']:.3f} ms  QP in {100 * run['qp_fraction']:.0f}% of steps"
                f"{mark}"
            )
        qp = runs["qp"]
        print(
            f"  {name:<8} QP alone: median {qp['qp_ms_median']:.3f} ms, max |x - default| "
            f"{qp['qp_max_difference_to_default']:.1e} over {qp['qps_compared']} QPs"
        )
    for condition in ("idle", "competing"):
        run = latency[condition]
        print(
            f"filter step, {condition:<9}: median {run['median_ms']:.3f} ms  p99 "
            f"{run['p99_ms']:.3f} ms  max {run['max_ms']:.3f} ms  (CPU p99 "
            f"{run['cpu_p99_ms']:.3f} ms, preempted in {100 * run['preempted_fraction']:.1f}% "
            f"of steps; target p99 <= {LATENCY_TARGETS_MS[condition]:g} ms)"
        )
    print(f"check_chunk (100 steps): median {result['check_chunk_100_ms_median']:.2f} ms")
    print(f"minimum-jerk path:       median {result['min_jerk_path_ms_median']:.3f} ms")
    print(
        f"IK solve:                median {result['ik_solve_ms_median']:.2f} ms, "
        f"success {100 * result['ik_success_rate']:.0f}%"
    )
    return 0
