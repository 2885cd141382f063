"""`python -m switchvla.expert --scene workstation1 --trials 20 --json`

Success rates of the scripted switching expert (the upper bound policies are compared with):
per task with no switch, and per switch phase (early, mid, late) for every ordered task pair.
Trials are stored under `--out` and a re-run resumes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from switchvla import cli
from switchvla.config import group_choices, load_config


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.expert",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", default="workstation1", help=f"one of {group_choices('scene')}")
    parser.add_argument("--trials", type=int, default=20, help="trials per task and per case")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="trial logs (default: outputs/)")
    parser.add_argument(
        "--layouts",
        choices=["distinct", "shared"],
        default="distinct",
        help="seeds of the trials, as in `python -m switchvla.eval --help`",
    )
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("overrides", nargs="*", help="hydra overrides")
    args = parser.parse_args(argv)
    if args.scene not in group_choices("scene"):
        parser.error(f"unknown scene {args.scene!r}; valid: {group_choices('scene')}")

    from switchvla.eval.evaluate import ResumeMismatch, run_trials, summarize
    from switchvla.eval.scenario import builtin_suite

    overrides = [f"scene={args.scene}", "sim.render=false", *args.overrides]
    config = load_config(overrides)
    scenarios = builtin_suite("single", args.scene, config.tasks) + builtin_suite(
        "pairwise", args.scene, config.tasks
    )
    out = args.out or Path(config.output_dir) / f"expert-{args.scene}"
    try:
        records = run_trials(
            overrides, "scripted", scenarios, args.trials, out, args.workers, layouts=args.layouts
        )
    except ResumeMismatch as error:
        parser.error(str(error))
    summary = summarize(records)
    single = {k: v for k, v in summary["per_scenario"].items() if "->" not in k}
    pairs = {k: v for k, v in summary["per_scenario"].items() if "->" in k}
    result = {
        "scene": args.scene,
        "trials_per_case": args.trials,
        "success_single_min": min(single.values()),
        "success_switch_min": min(pairs.values()),
        "success": summary["success"],
        "per_task": single,
        "per_pair_phase": pairs,
        "failures": summary["failures"],
        "unsafe_commands_executed": summary["unsafe_commands_executed"],
        "collisions": summary["collisions"],
        "trials": summary["trials"],
        "out": str(out),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"expert on {args.scene}: single min {result['success_single_min']:.2f}, "
            f"switch min {result['success_switch_min']:.2f}; by case {summary['success']}"
        )
        worst = sorted(pairs.items(), key=lambda kv: kv[1])[:5]
        print("weakest pairs:", worst)
    return 0


if __name__ == "__main__":
    sys.exit(main())
