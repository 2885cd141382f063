"""Label a dataset's contact states: `python -m switchvla.label --dataset DIR --labeler NAME`.

The new labels replace the `contact_state` column episode by episode (each data file rewritten
atomically); the simulator's labels stay in `contact_state_sim`. Each episode records which
labeler and settings produced its labels, so an interrupted run resumes where it stopped and a
repeated run changes nothing. `--report` prints per-task accuracy against `contact_state_sim`
as a markdown table (the paper's Table 4); `--json` prints the same as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from robots.description import GraspGeometry, RobotConfig
from switchvla import cli
from switchvla.config import CONFIG_DIR, compose_config
from switchvla.data.frames import column_array
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.errors import ConfigError
from switchvla.labeling.registry import LABELERS, make_labeler
from switchvla.labeling.report import AccuracyReport


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.label",
        description=(
            "Write contact-state labels into a LeRobot v3 dataset (contact_state; the simulator's "
            "labels are kept as contact_state_sim) and report their accuracy per task."
        ),
        epilog=(
            "Settings come from configs/labeling/<labeler>.yaml (or --config); --window, "
            "--flip-rate and --seed override them. Interrupted runs resume per episode."
        ),
    )
    parser.add_argument("--dataset", required=True, type=Path, help="dataset folder (has meta/)")
    parser.add_argument("--labeler", required=True, choices=LABELERS, help="how to label")
    parser.add_argument("--report", action="store_true", help="print per-task accuracy (markdown)")
    parser.add_argument("--json", action="store_true", help="print the accuracy report as JSON")
    parser.add_argument("--window", type=cli.integer(1), help="mode-filter window K in frames")
    parser.add_argument(
        "--flip-rate", type=cli.number(0, 1), help="noisy_oracle: probability of a flip"
    )
    parser.add_argument("--seed", type=int, help="noisy_oracle: seed of the flips")
    parser.add_argument("--config", type=Path, help="labeler settings file instead of the default")
    parser.add_argument("--dry-run", action="store_true", help="compute and report, write nothing")
    return parser.parse_args(argv)


def robot_grasp(robot_type: str) -> GraspGeometry:
    """The grasp geometry of the dataset's robot (`configs/robot/<robot_type>.yaml`); a robot
    without a config here (an imported dataset) gets the Panda hand's defaults."""
    if not (CONFIG_DIR / "robot" / f"{robot_type}.yaml").is_file():
        return GraspGeometry()
    raw = compose_config([f"robot={robot_type}"])["robot"]
    return RobotConfig.from_dict(raw).grasp


def _same(a: dict, b: dict) -> bool:
    return json.loads(json.dumps(a)) == json.loads(json.dumps(b))


def label_dataset(args: argparse.Namespace) -> AccuracyReport:
    writer = None if args.dry_run else DatasetWriter(args.dataset)  # locks, repairs, refreshes
    try:
        reader = DatasetReader(args.dataset)
        overrides = {"window": args.window, "flip_rate": args.flip_rate, "seed": args.seed}
        labeler = make_labeler(
            args.labeler,
            arms=reader.spec.arm_names,
            config_path=args.config,
            overrides=overrides,
            gripper=robot_grasp(reader.spec.robot_type),
        )
        fingerprint = labeler.fingerprint()
        report = AccuracyReport(args.labeler)
        skipped = 0
        for episode in tqdm(reader.episodes, desc=f"label {args.labeler}", unit="episode"):
            table = reader.episode_table(episode.index, ["contact_state", "contact_state_sim"])
            truth = column_array(table, "contact_state_sim").astype(np.int8)
            if _same(episode.contact_label, fingerprint):
                labels = column_array(table, "contact_state").astype(np.int8)
                skipped += 1
            else:
                record = reader.load_episode(episode.index, labeler.cameras_for(episode.arm))
                labels = labeler.label(record)
                if writer is not None:
                    writer.replace_columns(episode.index, {"contact_state": labels}, fingerprint)
            report.add(str(episode.extras.get("task_id") or episode.task), labels, truth)
        if writer is not None:
            writer.refresh_meta()
        if skipped:
            print(f"{skipped} episodes already labelled by these settings", file=sys.stderr)
        return report
    finally:
        if writer is not None:
            writer.close()


@cli.entry_point
def main(argv: list[str]) -> int:
    args = parse_args(argv)
    try:
        report = label_dataset(args)
    except ValueError as error:  # a labeler's settings (DatasetError, LabelingError: UserError)
        raise ConfigError(str(error)) from error
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    elif args.report:
        print(report.markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
