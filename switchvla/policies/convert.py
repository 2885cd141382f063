"""`python -m switchvla.policies.convert DIR [DIR ...] [--remove-legacy]`: old pickled
checkpoints -> the files that load without unpickling.

In each folder (a shipped checkpoint, a run folder or its `checkpoints/`, an estimator's
`--out`) `policy.pt` becomes `config.json` + `model.safetensors` and `pose_estimator.pt`
becomes `pose_estimator.safetensors` + `pose_estimator.json`. The old files are read with
`torch.load(weights_only=True)`: run this only on files you trust. Each new file is read
back and compared with the old one (every tensor bit for bit, every other field equal) before
`--remove-legacy` deletes the old file. Resume files (`last.pt`, `estimator_last.pt`) stay.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from switchvla import cli
from switchvla.policies.checkpoint import (
    CHECKPOINT_DIR,
    LEGACY_FILE,
    PolicyCheckpoint,
    read_checkpoint,
    save_checkpoint,
)
from switchvla.policies.checkpoint_files import CheckpointError
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    LEGACY_FILE as LEGACY_ESTIMATOR,
)
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    EstimatorCheckpoint,
)


def same_tensors(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    """Equal names, dtypes, shapes and bytes."""
    return a.keys() == b.keys() and all(
        a[k].dtype == b[k].dtype and torch.equal(a[k], b[k]) for k in a
    )


def convert_policy(old: Path) -> Path:
    """`policy.pt` -> `config.json` + `model.safetensors` beside it; returns the config file."""
    before = read_checkpoint(old, allow_pickle=True)
    before.training = None
    config = save_checkpoint(old.parent, before)
    after = read_checkpoint(config)
    if not (same_tensors(before.weights, after.weights) and _fields(before) == _fields(after)):
        raise CheckpointError(config, f"does not read back as {old} (nothing removed)")
    return config


def convert_estimator(old: Path) -> Path:
    """`pose_estimator.pt` -> `pose_estimator.safetensors` + `.json` beside it."""
    before = EstimatorCheckpoint.load(old, allow_pickle=True)
    before.training = None
    weights = before.save(old.parent)
    after = EstimatorCheckpoint.load(weights)
    if not (same_tensors(before.weights, after.weights) and before.payload() == after.payload()):
        raise CheckpointError(weights, f"does not read back as {old} (nothing removed)")
    return weights


def _fields(checkpoint: PolicyCheckpoint) -> dict:
    payload = checkpoint.to_payload(with_training=False)
    payload.pop("weights")
    return payload


def convert_folder(folder: Path, *, remove_legacy: bool = False) -> list[Path]:
    """Convert every old file in `folder` (and its `checkpoints/`); the new files' paths."""
    written = []
    for sub in (folder, folder / CHECKPOINT_DIR):
        for name, convert in ((LEGACY_FILE, convert_policy), (LEGACY_ESTIMATOR, convert_estimator)):
            old = sub / name
            if old.is_file():
                written.append(convert(old))
                if remove_legacy:
                    old.unlink()
    return written


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.policies.convert",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("folders", nargs="+", type=Path, help="checkpoint folders")
    parser.add_argument(
        "--remove-legacy", action="store_true", help="delete each old file once converted"
    )
    args = parser.parse_args(argv)
    for folder in args.folders:
        if not folder.is_dir():
            parser.error(f"{folder}: not a folder")
        written = convert_folder(folder, remove_legacy=args.remove_legacy)
        print(f"{folder}: " + (", ".join(map(str, written)) or "no old checkpoint files"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
