"""Checkpoint files: written atomically, read with errors that name the file and the problem.

A policy checkpoint is a folder (a shipped one, or a run folder's `checkpoints/`) holding

    config.json         model config, normalisation stats, task list, home poses, inference
                        settings, scene, camera views, robot identity, step, format and version
    model.safetensors   the EMA weights

and nothing in either is unpickled on load (`checkpoint_files`). A run's `checkpoints/last.pt`
is the resume file of `python -m switchvla.train` (raw weights, optimizer, step): a
`torch.save` dict the trainer wrote itself on this machine, read back only by the trainer, with
`torch.load(weights_only=True)`. The old single-file `policy.pt` loads only with
`allow_pickle=True`; `python -m switchvla.policies.convert DIR` rewrites it as the pair above.

The robot identity (`robots.identity`) says which robot the demonstrations were recorded on;
`trained_robot` reads it, and for a checkpoint written before identities were, the `robot:`
section of the training config beside it (`config.yaml` of a shipped or run folder), which is
what such a checkpoint records of its robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import yaml

from robots.description import CameraMount
from robots.identity import RobotIdentity
from switchvla.io_utils import atomic_path
from switchvla.policies.checkpoint_files import (
    CheckpointError,
    read_legacy,
    read_tensors_and_json,
    write_tensors_and_json,
)
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.families import config_from_dict
from switchvla.policies.task_table import TaskTable
from switchvla.sim.scene_config import CameraConfig

__all__ = ["CheckpointError", "PolicyCheckpoint", "read_checkpoint", "save_checkpoint"]

FORMAT = "switchvla-policy"
VERSION = 2  # config.json + model.safetensors
LEGACY_VERSION = 1  # policy.pt / last.pt: one torch.save dict
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
LEGACY_FILE = "policy.pt"
RESUME_FILE = "last.pt"
CHECKPOINT_DIR = "checkpoints"
REQUIRED = ("format", "version", "model_config", "stats", "tasks", "home_poses")


@dataclass
class PolicyCheckpoint:
    #: A config of any model family (`families`): `model_config.family` in the file, and a
    #: config without it is SwitchVLA's.
    model_config: Any
    weights: dict[str, torch.Tensor]  # EMA weights
    stats: dict[str, NormStats]  # "state", "action" (+ "object_poses")
    tasks: TaskTable
    home_poses: dict[str, list[float]]
    scene: str = ""  # "workstation1", or "workstation1+workstation2" for several
    step: int = 0
    inference: dict[str, Any] = field(default_factory=dict)
    training: dict[str, Any] | None = None  # resume state (last.pt only)
    #: The wrist cameras' mount of the training images (`CameraMount.to_dict`); None: not
    #: recorded (checkpoints of datasets written before the mount was).
    wrist_camera: dict[str, Any] | None = None
    #: Scene -> its top camera (`CameraConfig.to_dict`) in the training images, for the scenes
    #: whose data recorded one.
    top_cameras: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: The robot the training data was recorded on (`RobotIdentity.to_dict`); None: not
    #: recorded (checkpoints written before identities were; see `trained_robot`).
    robot: dict[str, Any] | None = None

    @property
    def scenes(self) -> list[str]:
        """The scenes the policy was trained on."""
        return [name for name in self.scene.split("+") if name]

    def to_payload(self, *, with_training: bool) -> dict[str, Any]:
        payload = {
            "format": FORMAT,
            "version": VERSION,
            "model_config": self.model_config.to_dict(),
            "weights": {k: v.detach().cpu() for k, v in self.weights.items()},
            "stats": {k: v.to_dict() for k, v in self.stats.items()},
            "tasks": self.tasks.to_list(),
            "home_poses": {k: list(map(float, v)) for k, v in self.home_poses.items()},
            "scene": self.scene,
            "step": int(self.step),
            "inference": dict(self.inference),
        }
        if self.wrist_camera is not None:
            payload["wrist_camera"] = dict(self.wrist_camera)
        if self.top_cameras:
            payload["top_cameras"] = {k: dict(v) for k, v in self.top_cameras.items()}
        if self.robot is not None:
            payload["robot"] = dict(self.robot)
        if with_training and self.training is not None:
            payload["training"] = self.training
        return payload


def save_checkpoint(folder: str | Path, checkpoint: PolicyCheckpoint) -> Path:
    """Write `config.json` and `model.safetensors` into `folder` (each atomically); returns
    the config file, the path `read_checkpoint` resolves the folder to."""
    folder = Path(folder)
    payload = checkpoint.to_payload(with_training=False)
    weights = payload.pop("weights")
    payload["version"] = VERSION
    write_tensors_and_json(folder / WEIGHTS_FILE, folder / CONFIG_FILE, weights, payload)
    return folder / CONFIG_FILE


def save_resume(file: str | Path, checkpoint: PolicyCheckpoint) -> None:
    """The trainer's own resume file (`last.pt`, optimizer state included): a torch dict of
    tensors and plain containers, written via a temp file and a rename."""
    payload = checkpoint.to_payload(with_training=True)
    payload["version"] = LEGACY_VERSION
    with atomic_path(file) as tmp:
        torch.save(payload, tmp)


def is_legacy(file: Path) -> bool:
    """A torch (pickle) file: the old `policy.pt`, or a resume file."""
    return file.suffix == ".pt"


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint folder, a run folder or one of a checkpoint's files -> the file that names
    the checkpoint: its `config.json`, else (the old format) its `policy.pt`."""
    path = Path(path)
    if path.is_file():
        if path.name in (CONFIG_FILE, WEIGHTS_FILE):
            return path.parent / CONFIG_FILE
        if is_legacy(path):
            return path
        raise CheckpointError(path, f"not a checkpoint file ({CONFIG_FILE}, {WEIGHTS_FILE})")
    for name in (CONFIG_FILE, LEGACY_FILE):
        for candidate in (path / name, path / CHECKPOINT_DIR / name):
            if candidate.is_file():
                return candidate
    if path.is_dir():
        raise CheckpointError(
            path, f"no {CONFIG_FILE} + {WEIGHTS_FILE} here or under {CHECKPOINT_DIR}/"
        )
    raise CheckpointError(path, "no such checkpoint file or folder")


def checkpoint_files(file: Path) -> list[Path]:
    """The files of the checkpoint `resolve_checkpoint` named by `file`."""
    return [file] if is_legacy(file) else [file, file.parent / WEIGHTS_FILE]


def read_checkpoint(path: str | Path, *, allow_pickle: bool = False) -> PolicyCheckpoint:
    """Load and check a checkpoint; every problem is a `CheckpointError` naming the file. An
    old `.pt` checkpoint loads only with `allow_pickle` (and `weights_only=True`)."""
    file = resolve_checkpoint(path)
    if is_legacy(file):
        return _checked(file, read_legacy(file, allow_pickle=allow_pickle), LEGACY_VERSION)
    weights, payload = read_tensors_and_json(file.parent / WEIGHTS_FILE, file)
    payload["weights"] = weights
    return _checked(file, payload, VERSION)


def read_resume(file: str | Path) -> PolicyCheckpoint:
    """The trainer's `last.pt` (self-written on this machine; `weights_only=True`)."""
    file = Path(file)
    return _checked(file, read_legacy(file, allow_pickle=True), LEGACY_VERSION)


def _checked(file: Path, payload: Any, version: int) -> PolicyCheckpoint:
    if not isinstance(payload, dict):
        raise CheckpointError(file, f"holds a {type(payload).__name__}, not a checkpoint dict")
    missing = [k for k in (*REQUIRED, "weights") if k not in payload]
    if missing:
        raise CheckpointError(file, f"not a SwitchVLA checkpoint: lacks {missing}")
    if payload["format"] != FORMAT or payload["version"] != version:
        raise CheckpointError(
            file,
            f"format {payload['format']!r} version {payload['version']}, "
            f"expected {FORMAT!r} version {version}",
        )
    try:
        config = config_from_dict(dict(payload["model_config"]))
    except (TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad model_config ({error})") from None
    try:
        stats = {k: NormStats.from_dict(v) for k, v in payload["stats"].items()}
        tasks = TaskTable.from_list(payload["tasks"])
    except (KeyError, TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad stats or task list ({error})") from None
    for key, size in (("state", config.state_dim), ("action", config.action_dim)):
        if key not in stats or stats[key].mean.shape != (size,):
            raise CheckpointError(file, f"stats[{key!r}] missing or not of size {size}")
    return PolicyCheckpoint(
        model_config=config,
        weights=payload["weights"],
        stats=stats,
        tasks=tasks,
        home_poses=payload["home_poses"],
        scene=str(payload.get("scene", "")),
        step=int(payload.get("step", 0)),
        inference=dict(payload.get("inference", {})),
        training=payload.get("training"),
        wrist_camera=_wrist_camera(payload.get("wrist_camera"), file),
        top_cameras=_top_cameras(payload.get("top_cameras"), file),
        robot=_robot(payload.get("robot"), file),
    )


def _robot(raw: Any, file: Path) -> dict[str, Any] | None:
    if raw is None:
        return None
    try:
        return RobotIdentity.from_dict(dict(raw)).to_dict()
    except (TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad robot ({error})") from None


#: The training config beside a checkpoint's files (shipped folder) or above them (run folder).
TRAINING_CONFIG = "config.yaml"


def training_config(file: Path) -> Path | None:
    """The resolved training config of the checkpoint `resolve_checkpoint` named, if any."""
    folder = file.parent.parent if file.parent.name == CHECKPOINT_DIR else file.parent
    path = folder / TRAINING_CONFIG
    return path if path.is_file() else None


def trained_robot(file: Path, checkpoint: PolicyCheckpoint) -> tuple[RobotIdentity | None, str]:
    """The identity of the robot the checkpoint was trained on and where it is recorded: its
    own (`robot` in config.json), else, for a checkpoint written before identities were, its
    training config's `robot:` section; (None, "") when neither says."""
    if checkpoint.robot is not None:
        return RobotIdentity.from_dict(checkpoint.robot), "in the checkpoint"
    config = training_config(file)
    if config is None:
        return None, ""
    try:
        section = (yaml.safe_load(config.read_text()) or {}).get("robot")
        return RobotIdentity.from_section(section), f"in its training {TRAINING_CONFIG}"
    except (OSError, yaml.YAMLError, AttributeError, ValueError):
        return None, ""  # not a config this project wrote: nothing recorded


def _wrist_camera(raw: Any, file: Path) -> dict[str, Any] | None:
    if raw is None:
        return None
    try:
        return CameraMount.from_dict(dict(raw)).to_dict()
    except (TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad wrist_camera ({error})") from None


def _top_cameras(raw: Any, file: Path) -> dict[str, dict[str, Any]]:
    try:
        return {
            str(scene): CameraConfig.from_dict(dict(camera)).to_dict()
            for scene, camera in dict(raw or {}).items()
        }
    except (TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad top_cameras ({error})") from None


def load_weights(
    model: torch.nn.Module, weights: dict[str, torch.Tensor], file: str | Path
) -> None:
    """Load `weights` into `model`, or say exactly which names and shapes do not match."""
    own = model.state_dict()
    missing = sorted(set(own) - set(weights))
    unexpected = sorted(set(weights) - set(own))
    wrong = [
        f"{k} {tuple(weights[k].shape)} vs model {tuple(own[k].shape)}"
        for k in sorted(set(own) & set(weights))
        if tuple(own[k].shape) != tuple(weights[k].shape)
    ]
    if missing or unexpected or wrong:
        parts = []
        if missing:
            parts.append(f"missing {_few(missing)}")
        if unexpected:
            parts.append(f"unexpected {_few(unexpected)}")
        if wrong:
            parts.append(f"shape mismatch {_few(wrong)}")
        raise CheckpointError(file, "weights do not fit the model config: " + "; ".join(parts))
    model.load_state_dict(weights)


def _few(items: list[str], n: int = 5) -> str:
    shown = ", ".join(items[:n])
    return f"[{shown}{', ...' if len(items) > n else ''}] ({len(items)})"
