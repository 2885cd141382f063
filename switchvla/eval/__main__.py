"""`python -m switchvla.eval --scene workstation1 --policy PATH|scripted --suite NAME --trials 12
--out DIR [--workers N] [--json]`

Closed-loop switch-injection evaluation at 15 Hz through the safety filter. Writes per-trial
JSON logs (behavior mode, contact prediction and filter interventions per step), tables in the
layout of the paper's Tables 1-3 (markdown and CSV), a failure-cause chart like its Figure 6,
and MP4s of the first `--videos` trials of each scenario. A killed evaluation resumes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from switchvla import cli
from switchvla.config import group_choices
from switchvla.errors import ConfigError


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The checked command line (a `UsageError` names a bad flag); builds nothing."""
    parser = cli.ArgumentParser(
        prog="python -m switchvla.eval",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", default="workstation1", help=f"one of {group_choices('scene')}")
    parser.add_argument(
        "--policy",
        default="scripted",
        help="'scripted', a checkpoint path, or a policy server: ws://HOST:PORT[?timeout_s=T]",
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--suite",
        default="pairwise",
        help="single, pairwise, long or paraphrase (single and pairwise in held-out phrasings)",
    )
    source.add_argument("--scenario", type=Path, help="a scenario YAML file")
    parser.add_argument("--trials", type=cli.integer(1), default=12, help="trials per scenario")
    parser.add_argument("--out", type=cli.folder, required=True)
    parser.add_argument("--workers", type=cli.integer(1), default=1)
    parser.add_argument(
        "--videos", type=cli.integer(0), default=1, help="MP4s of this many trials each"
    )
    parser.add_argument("--seed-base", type=int, default=1000)
    parser.add_argument(
        "--layouts",
        choices=["distinct", "shared"],
        default="distinct",
        help="distinct: every trial of the suite its own seed (object layout); shared: trial k "
        "of every scenario seed base + k (the rule of the figures published before)",
    )
    parser.add_argument(
        "--cases",
        nargs="+",
        metavar="CASE",
        help="run only these cases of the suite (none, early, mid, late, long), every trial on "
        "the layout it has in the whole suite",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("overrides", nargs="*", help="hydra overrides")
    args = parser.parse_args(argv)
    if args.scene not in group_choices("scene"):
        parser.error(f"unknown scene {args.scene!r}; valid: {group_choices('scene')}")
    remote = args.policy.startswith(("ws://", "wss://"))
    if args.policy != "scripted" and not remote and not Path(args.policy).exists():
        parser.error(f"--policy {args.policy!r}: no such checkpoint (or use 'scripted')")
    return args


@cli.entry_point
def main(argv: list[str]) -> int:
    """0 when every trial succeeded, 1 when any failed, 2 for a bad argument, config or file."""
    args = parse_args(argv)

    from switchvla.eval import report
    from switchvla.eval.evaluate import (
        check_cases,
        evaluation_setup,
        median_wall,
        policy_label,
        policy_reads_images,
        run_trials,
        summarize,
    )
    from switchvla.eval.overlay import annotate
    from switchvla.io_utils import write_json
    from switchvla.sim.video import VideoRecorder

    render = args.videos > 0 or policy_reads_images(args.policy)
    overrides, config, scenarios = evaluation_setup(
        args.scene, args.policy, args.overrides, render, args.suite, args.scenario
    )
    try:
        check_cases(scenarios, args.cases)
    except ValueError as error:
        raise ConfigError(f"--cases: {error}") from error
    args.out.mkdir(parents=True, exist_ok=True)

    def save_video(record: dict, frames) -> None:
        video = VideoRecorder(fps=config.sim.control_hz)
        for frame, step in zip(frames, record["log"], strict=True):
            video.add(
                annotate(
                    frame,
                    time_s=step["step"] / config.sim.control_hz,
                    instruction=step["instruction"],
                    behavior=step["behavior"],
                    contact_probability=step["contact_probability"],
                    filter_active=bool(step["filter_active"]),
                )
            )
        name = record["scenario"].replace(">", "").replace(":", "_")
        video.save(args.out / "videos" / f"{name}-{record['trial']:03d}.mp4")

    throughput: dict = {}
    records = run_trials(
        overrides,
        args.policy,
        scenarios,
        args.trials,
        args.out,
        args.workers,
        seed_base=args.seed_base,
        on_frames=save_video,
        video_trials=args.videos,
        layouts=args.layouts,
        cases=args.cases,
        throughput=throughput,
    )
    summary = summarize(records)
    label = policy_label(args.policy)
    outputs = {}
    for name, (markdown, rows) in {
        "cases": report.case_table(label, summary),
        "pairs": report.pair_table(summary),
        "long": report.long_table(summary),
    }.items():
        if len(rows) > 1 and any(cell not in ("-", "") for row in rows[1:] for cell in row[1:]):
            (args.out / f"table_{name}.md").write_text(markdown + "\n")
            report.write_csv(args.out / f"table_{name}.csv", rows)
            outputs[name] = markdown
    report.failure_chart(args.out / "failures.png", summary, f"{label} on {args.scene}")
    result = {
        "policy": label,
        "scene": args.scene,
        # the views the trials rendered
        "wrist_camera": config.robot.wrist_camera.to_dict(),
        "top_camera": config.scene.top_camera.to_dict(),
        **summary,
        # this invocation's speed (trials read back from an earlier run not counted) and the
        # median seconds a trial took in its worker, over every trial of the summary
        "throughput": throughput | {"trial_wall_s_median": median_wall(records)},
    }
    write_json(args.out / "summary.json", result)
    if args.json:
        print(
            json.dumps(
                {k: v for k, v in result.items() if k != "per_scenario"}
                | {"per_scenario": summary["per_scenario"]},
                indent=2,
            )
        )
    else:
        for markdown in outputs.values():
            print(markdown, end="\n\n")
        print(
            f"trials: {summary['trials']}, unsafe commands executed: "
            f"{summary['unsafe_commands_executed']}, collisions: {summary['collisions']}"
        )
        corrected = dict(summary["filter_steps"])
        steps = corrected.pop("steps", 0)
        print(
            f"steps the filter changed, of {steps}: "
            + (", ".join(f"{kind} {n}" for kind, n in corrected.items()) or "none")
        )
        if summary["policy_holds"]:
            print(f"steps held for a late policy reply: {summary['policy_holds']}")
        print(f"logs, tables, chart and videos in {args.out}")
    failed = any(not record["success"] for record in records)
    return cli.EXIT_FAILED if failed else cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
