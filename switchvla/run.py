"""`python -m switchvla.run --scene workstation1`: the switching demo, the main job.

Loads the scene's shipped checkpoint (`checkpoints/<scene>/`), runs the scene's demo scenario
(`configs/scenarios/<scene>-demo.yaml`: a pick-and-place interrupted mid-grasp by another
instruction, then a late switch) closed loop at 15 Hz through the safety filter, prints per
step what the policy decided, and writes into the output folder it prints:

    demo.mp4       the three cameras with the behavior mode and contact state drawn under them
    summary.json   the judge's verdict per stage, switch steps, timing, filter and safety counts

`--policy scripted` runs the switching expert instead, `--policy PATH` another checkpoint,
`--scenario FILE` a scenario of your own (format in the README).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict
from datetime import datetime
from pathlib import Path

from switchvla import cli
from switchvla.config import CONFIG_DIR, group_choices, load_config
from switchvla.errors import ConfigError
from switchvla.io_utils import write_json
from switchvla.policies.remote import is_remote

REPO_ROOT = Path(__file__).resolve().parents[1]
CHECKPOINT_ROOT = REPO_ROOT / "checkpoints"
SCENARIO_DIR = CONFIG_DIR / "scenarios"


def default_checkpoint(scene: str) -> Path:
    return CHECKPOINT_ROOT / scene


def resolve_policy(spec: str | None, scene: str) -> str:
    """`scripted`, a checkpoint path, a policy server's address, or (None) the scene's
    shipped checkpoint."""
    if spec == "scripted" or is_remote(spec):
        return spec
    path = Path(spec) if spec else default_checkpoint(scene)
    if not path.exists():
        hint = (
            f"no shipped checkpoint for scene {scene!r} at {path}; train one "
            f"(python -m switchvla.train scene={scene} ...) or run --policy scripted"
            if spec is None
            else f"--policy {spec}: no such checkpoint file or folder"
        )
        raise ConfigError(hint)
    return str(path)


def demo_scenario_path(scene: str) -> Path:
    return SCENARIO_DIR / f"{scene}-demo.yaml"


def _step_printer(fps: float, quiet: bool):
    from switchvla.eval.overlay import behavior_name

    last: dict = {}

    def show(entry, out) -> None:
        decision = (entry.instruction, entry.behavior, entry.contact_probability >= 0.5)
        changed = decision != last.get("decision")
        last["decision"] = decision
        if quiet and not changed:
            return
        kinds = sorted({row.split(":")[0] for row in entry.filter_active})
        active = ",".join(kinds) or "-"
        print(
            f"t {entry.step / fps:6.2f} s  step {entry.step:4d}  "
            f"{behavior_name(entry.behavior):8s}  contact {entry.contact_probability:4.2f}  "
            f"policy {entry.policy_ms:6.1f} ms  filter {active:12s}  '{entry.instruction}'",
            flush=True,
        )

    return show


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The checked command line (a `UsageError` names a bad flag); builds nothing."""
    parser = cli.ArgumentParser(
        prog="python -m switchvla.run",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    scenes = group_choices("scene")
    parser.add_argument("--scene", default="workstation1", help=f"one of {scenes}")
    parser.add_argument(
        "--policy",
        default=None,
        help="'scripted', a checkpoint file or folder (default: checkpoints/<scene>/), or a "
        "policy server ws://HOST:PORT[?timeout_s=T]",
    )
    parser.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="a scenario YAML file (default: configs/scenarios/<scene>-demo.yaml)",
    )
    parser.add_argument("--seed", type=int, default=None, help="default: the scenario's, else 0")
    parser.add_argument("--out", type=cli.folder, default=None, help="output folder (default: new)")
    parser.add_argument(
        "--changes-only", action="store_true", help="print a step only when the decision changes"
    )
    parser.add_argument("--no-video", action="store_true", help="skip rendering the MP4")
    parser.add_argument(
        "--video-scale", type=cli.integer(1), default=2, help="enlarge the cameras n times"
    )
    parser.add_argument("overrides", nargs="*", help="hydra overrides, e.g. sim.image_height=224")
    args = parser.parse_args(argv)
    if args.scene not in scenes:
        parser.error(f"unknown scene {args.scene!r}; valid: {scenes}")
    return args


@cli.entry_point
def main(argv: list[str]) -> int:
    """0 when the demo succeeds, 1 when it fails, 2 for a bad argument, config or file."""
    args = parse_args(argv)

    from switchvla.eval.evaluate import make_policy, policy_overrides, read_scenario
    from switchvla.eval.overlay import annotate
    from switchvla.eval.runner import run_trial
    from switchvla.sim.env import WorkstationEnv
    from switchvla.sim.video import VideoRecorder

    policy_spec = resolve_policy(args.policy, args.scene)
    brought = policy_overrides(policy_spec, args.overrides, args.scene)
    config = load_config([f"scene={args.scene}", *brought, *args.overrides])
    scenario_file = args.scenario or demo_scenario_path(args.scene)
    scenario = read_scenario(scenario_file, config)
    seed = args.seed if args.seed is not None else int(scenario.seed or 0)
    out = args.out or Path(config.output_dir) / f"run-{args.scene}-{datetime.now():%Y%m%d-%H%M%S}"
    out.mkdir(parents=True, exist_ok=True)

    env = WorkstationEnv.from_config(config)
    policy = make_policy(policy_spec, env, config, seed)
    print(f"policy {policy_spec}, scenario {scenario.name} ({scenario_file}), seed {seed}")
    for index, task in enumerate(scenario.resolve(config.tasks)):
        trigger = f" -> {scenario.switches[index - 1].trigger} switch" if index else ""
        print(f"  task {index}: {scenario.instruction(index, task)!r}{trigger}")
    started = time.perf_counter()
    trial = run_trial(
        env,
        policy,
        scenario,
        config,
        seed,
        record_frames=not args.no_video,
        on_step=_step_printer(env.sim.control_hz, args.changes_only),
    )
    wall = time.perf_counter() - started
    video_path = None
    if trial.frames:
        video = VideoRecorder(fps=env.sim.control_hz)
        for frame, entry in zip(trial.frames, trial.log, strict=True):
            video.add(
                annotate(
                    frame,
                    time_s=entry.step / env.sim.control_hz,
                    instruction=entry.instruction,
                    behavior=entry.behavior,
                    contact_probability=entry.contact_probability,
                    filter_active=bool(entry.filter_active),
                    scale=args.video_scale,
                )
            )
        video_path = video.save(out / "demo.mp4")
    result = trial.result
    steps = len(trial.log)
    policy_ms = sorted(entry.policy_ms for entry in trial.log)
    summary = {
        "scene": args.scene,
        "policy": policy_spec,
        "scenario": scenario.name,
        "scenario_file": str(scenario_file),
        "seed": seed,
        "success": result.success,
        "failure": result.failure,
        "stages": [asdict(stage) | {"success": stage.success} for stage in result.stages],
        "steps": steps,
        "sim_time_s": steps / env.sim.control_hz,
        "wall_time_s": wall,
        "loop_hz": steps / wall if wall > 0 else None,
        "policy_step_ms_median": policy_ms[len(policy_ms) // 2] if policy_ms else None,
        "filter_active_steps": sum(bool(entry.filter_active) for entry in trial.log),
        "policy_holds": sum(bool(entry.policy_hold) for entry in trial.log),
        "unsafe_commands_executed": trial.unsafe_commands_executed,
        "collisions": trial.collisions,
        "behaviors": [entry.behavior for entry in trial.log],
        "contact_probabilities": [round(entry.contact_probability, 4) for entry in trial.log],
        "video": None if video_path is None else str(video_path),
    }
    write_json(out / "summary.json", summary)
    env.close()
    verdict = "success" if result.success else f"failed ({result.failure or 'criterion'})"
    stages = " -> ".join(f"{s.task} {'ok' if s.success else 'FAIL'}" for s in result.stages)
    print(
        f"{verdict}: {stages}; {steps} steps in {wall:.1f} s ({summary['loop_hz']:.1f} Hz), "
        f"{trial.unsafe_commands_executed} unsafe commands, {trial.collisions} collisions"
    )
    print(f"wrote {out / 'summary.json'}" + (f" and {video_path}" if video_path else ""))
    print(out)
    return cli.EXIT_OK if result.success else cli.EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
