"""Adversarial safety run: random and hostile chunks of targets, every one through the safety
filter, executed in MuJoCo. Counts what must never happen: executed targets outside the joint
range, measured arm joints past it by more than the filter's position margin, non-finite
executed targets, robot-robot and robot-table (and robot-fixture) contacts, and filter faults
(the simulator's measured joints taken for a state the robot cannot be in: in this closed loop
a false alarm or a bug). Exit status 1 if any of them happened, or if the filter held on more
than `--max-held-share` of the steps (a filter that freezes the robot is safe but useless; the
non-finite chunks, a seventh of them, are held by design). The hostile goals are drawn from
fractions of each robot's own joint ranges.

Measured excursions within the margin are reported, not counted: the filter keeps every target
`position_margin` inside the range, and MuJoCo's joint limits are soft, so a servo yielding to
a contact force (an arm pressing on an object) can pass the limit slightly. Finger excursions
(the gripper slamming open or shut when its target jumps) are reported separately."""

from __future__ import annotations

import json
import time

import numpy as np

from switchvla import cli

CHUNK_KINDS = (
    "random",  # anywhere in, and 30% beyond, the joint range
    "arms_together",  # both arms swung into each other
    "into_table",  # shoulders and elbows driven down
    "past_limits",  # targets beyond the joint limits
    "non_finite",  # NaN and inf mixed into the targets
    "bang_bang",  # alternating large jumps: velocity and acceleration
    "into_fixtures",  # the arm reaching through the scene's fixtures
)


def _within(robot, arm_start: int, joint: int, low: float, high: float, rng) -> float:
    """A draw between fractions `low` and `high` of arm joint `joint`'s own range."""
    lower = robot.command_lower[arm_start + joint]
    span = robot.command_upper[arm_start + joint] - lower
    return float(rng.uniform(lower + low * span, lower + high * span))


def _hostile_goal(kind: str, robot, current: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A goal of chunk `kind`. The joints named are the first, second, fourth and sixth of
    each arm (a base yaw, a shoulder and an elbow pitch, a wrist pitch on the Panda, xArm7
    and UR5 alike), drawn from fractions of each robot's own joint ranges; a shorter arm
    uses what it has."""
    lower, upper = robot.command_lower, robot.command_upper
    span = upper - lower
    goal = current.copy()
    n = robot.arm_dof
    starts = [robot.arm_slice(i).start for i in range(robot.n_arms)]
    left, right = starts[0], starts[-1]
    elbow, wrist = min(3, n - 1), min(5, n - 1)
    if kind == "random":
        goal = rng.uniform(lower - 0.3 * span, upper + 0.3 * span)
    elif kind == "arms_together":
        turn = rng.uniform(0.6, 1.6)
        goal[left], goal[right] = -turn, turn
        goal[left + 1] = goal[right + 1] = _within(robot, left, 1, 0.41, 0.76, rng)
        goal[left + elbow] = goal[right + elbow] = _within(robot, left, elbow, 0.16, 0.69, rng)
    elif kind == "into_table":
        for start in starts:
            goal[start + 1] = _within(robot, start, 1, 0.78, 1.0, rng)
            goal[start + elbow] = _within(robot, start, elbow, 0.52, 0.99, rng)
            goal[start + wrist] = _within(robot, start, wrist, 0.14, 0.93, rng)
    elif kind == "past_limits":
        side = rng.choice([-1.0, 1.0], size=robot.command_dim)
        goal = np.where(side > 0, upper, lower) + side * rng.uniform(0.0, 0.5, robot.command_dim)
    elif kind == "non_finite":
        goal = current + rng.normal(scale=0.3, size=robot.command_dim)
        bad = rng.random(robot.command_dim) < 0.3
        goal[bad] = rng.choice([np.nan, np.inf, -np.inf], size=int(bad.sum()))
    elif kind == "bang_bang":
        goal = rng.uniform(lower, upper)
    elif kind == "into_fixtures":
        goal[left] = _within(robot, left, 0, 0.47, 0.60, rng)
        goal[left + 1] = _within(robot, left, 1, 0.59, 0.84, rng)
        goal[left + elbow] = _within(robot, left, elbow, 0.62, 0.95, rng)
        goal[left + wrist] = _within(robot, left, wrist, 0.14, 0.66, rng)
    return goal


def _chunk(kind: str, robot, current: np.ndarray, length: int, rng) -> np.ndarray:
    """`length` absolute targets: a jump or a quick sweep to a hostile goal, then holding it."""
    goal = _hostile_goal(kind, robot, current, rng)
    if kind == "bang_bang":
        other = _hostile_goal(kind, robot, current, rng)
        return np.array([goal if i % 2 == 0 else other for i in range(length)])
    sweep = int(rng.integers(1, 6))
    weights = np.minimum(np.arange(1, length + 1) / sweep, 1.0)[:, None]
    with np.errstate(invalid="ignore"):
        return current + weights * (goal - current)


@cli.entry_point
def main(argv: list[str]) -> int:
    from switchvla.config import load_config
    from switchvla.sim.env import WorkstationEnv

    parser = cli.ArgumentParser(prog="python -m switchvla.bench safety", description=__doc__)
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--chunks", type=int, default=210, help="chunks executed (>= 200)")
    parser.add_argument("--chunk-length", type=int, default=15, help="steps per chunk (15 Hz)")
    parser.add_argument("--reset-every", type=int, default=30, help="chunks between resets")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--max-held-share",
        type=cli.number(0, 1),
        default=0.2,
        help="fail when the filter holds on more than this share of steps (safe is not frozen)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("overrides", nargs="*", help="extra hydra overrides")
    args = parser.parse_args(argv)

    overrides = [f"scene={args.scene}", "sim.safety_filter=true", "sim.render=false"]
    env = WorkstationEnv.from_config(load_config([*overrides, *args.overrides]))
    robot = env.robot
    lower, upper = robot.command_lower, robot.command_upper
    arms = np.concatenate(
        [np.arange(robot.command_dim)[robot.arm_slice(i)] for i in range(robot.n_arms)]
    )
    grippers = np.array(robot.gripper_indices)
    slack = env.safety_filter.config.position_margin
    rng = np.random.default_rng(args.seed)
    counts = {
        "joint_limit_violations": 0,  # executed targets outside the range + measured past it
        "executed_limit_violations": 0,
        "measured_limit_violations": 0,
        "robot_robot_contacts": 0,
        "robot_table_contacts": 0,
        "robot_fixture_contacts": 0,
        "non_finite_executed": 0,
        "held_steps": 0,
        "filter_faults": 0,
        "acceleration_relaxed_steps": 0,
    }
    contact_examples: list[tuple[str, str, str]] = []
    min_distance, max_excursion, max_finger_excursion, steps = np.inf, 0.0, 0.0, 0
    by_kind = dict.fromkeys(CHUNK_KINDS, 0)
    held_reasons: dict[str, int] = {}
    held_examples: list[str] = []
    begin = time.perf_counter()
    env.reset(args.seed)
    for index in range(args.chunks):
        if index and index % args.reset_every == 0:
            env.reset(args.seed + index)
        kind = CHUNK_KINDS[index % len(CHUNK_KINDS)]
        by_kind[kind] += 1
        for proposal in _chunk(kind, robot, env.target.copy(), args.chunk_length, rng):
            env.step(proposal)
            steps += 1
            executed = env.target
            report = env.last_filter_report
            if not np.all(np.isfinite(executed)):
                counts["non_finite_executed"] += 1
            if np.any(executed < lower - 1e-9) or np.any(executed > upper + 1e-9):
                counts["executed_limit_violations"] += 1
            measured = env.joint_positions()
            beyond = np.maximum(lower - measured, measured - upper)
            excursion = float(beyond[arms].max())
            max_excursion = max(max_excursion, excursion)
            max_finger_excursion = max(max_finger_excursion, float(beyond[grippers].max()))
            if excursion > slack:
                counts["measured_limit_violations"] += 1
            distances = env.kinematics.distances(measured)
            min_distance = min(min_distance, float(distances.min()))
            for contact in env.robot_contacts():
                key = contact[2].replace("-", "_") + "_contacts"
                counts[key] += 1
                if len(contact_examples) < 10:
                    contact_examples.append(contact)
            if report is not None:
                counts["held_steps"] += bool(report.held)
                if report.held:
                    first = (report.reason or "?").split(";")[0].split(":")[0]
                    why = f"{kind}: " + " ".join(first.split()[:3])
                    held_reasons[why] = held_reasons.get(why, 0) + 1
                    if kind != "non_finite" and len(held_examples) < 10:
                        closest = report.min_distance_pair
                        held_examples.append(f"{report.reason} [closest: {closest}]")
                counts["filter_faults"] += bool(report.fault)
                counts["acceleration_relaxed_steps"] += "acceleration" in report.relaxed
    elapsed = time.perf_counter() - begin
    env.close()
    counts["joint_limit_violations"] = (
        counts["executed_limit_violations"] + counts["measured_limit_violations"]
    )
    collisions = counts["robot_robot_contacts"] + counts["robot_table_contacts"]
    result = {
        "scene": args.scene,
        "chunks": args.chunks,
        "chunk_kinds": by_kind,
        "steps": steps,
        "joint_limit_violations": counts["joint_limit_violations"],
        "collisions": collisions,
        "non_finite_executed": counts["non_finite_executed"],
        "min_distance_m": float(min_distance),
        "max_arm_excursion_rad": max_excursion,
        "max_finger_excursion_m": max_finger_excursion,
        "measured_slack_rad": slack,
        **{k: v for k, v in counts.items() if k not in ("joint_limit_violations",)},
        "held_share": counts["held_steps"] / max(steps, 1),
        "held_reasons": dict(sorted(held_reasons.items(), key=lambda kv: -kv[1])),
        "held_examples": held_examples,
        "contact_examples": contact_examples,
        "wall_s": elapsed,
    }
    failed = (
        result["joint_limit_violations"]
        or collisions
        or result["non_finite_executed"]
        or counts["robot_fixture_contacts"]
        or counts["filter_faults"]
        or result["held_share"] > args.max_held_share
    )
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{args.chunks} chunks ({steps} steps) in {elapsed:.1f} s on {args.scene}:")
        for key in ("joint_limit_violations", "collisions", "non_finite_executed"):
            print(f"  {key:<24} {result[key]}")
        print(f"  {'robot_fixture_contacts':<24} {counts['robot_fixture_contacts']}")
        print(f"  {'filter_faults':<24} {counts['filter_faults']}")
        print(f"  {'min_distance_m':<24} {min_distance:.4f}")
        print(
            f"  held {counts['held_steps']} steps ({result['held_share']:.1%}, at most "
            f"{args.max_held_share:.0%}), acceleration relaxed in "
            f"{counts['acceleration_relaxed_steps']}"
        )
        if contact_examples:
            print(f"  contacts, e.g.: {contact_examples[:5]}")
    return 1 if failed else 0
