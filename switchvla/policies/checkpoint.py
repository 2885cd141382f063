"""Checkpoint files: written atomically, read with errors that name the file and the problem.

A run folder holds

    checkpoints/policy.pt   what evaluation loads: EMA weights, model config, normalisation
                            stats, task list, home poses, inference settings, scene, step
    checkpoints/last.pt     the same plus the training state (raw weights, optimizer, step)
                            that `python -m switchvla.train` resumes from

Both are plain `torch.save` dicts of tensors, numbers, strings and lists, so they load with
`torch.load(weights_only=True)` (no pickled code runs on load).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from robots.description import CameraMount
from switchvla.errors import UserError
from switchvla.io_utils import atomic_path
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.switchvla.configuration_switchvla import SwitchVLAConfig
from switchvla.policies.task_table import TaskTable
from switchvla.sim.scene_config import CameraConfig

FORMAT = "switchvla-policy"
VERSION = 1
POLICY_FILE = "policy.pt"
RESUME_FILE = "last.pt"
CHECKPOINT_DIR = "checkpoints"
REQUIRED = ("format", "version", "model_config", "weights", "stats", "tasks", "home_poses")


class CheckpointError(UserError, ValueError):
    """A checkpoint that cannot be used; the message starts with the file's path."""

    def __init__(self, path: str | Path, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = Path(path)


@dataclass
class PolicyCheckpoint:
    model_config: SwitchVLAConfig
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
        if with_training and self.training is not None:
            payload["training"] = self.training
        return payload


def save_checkpoint(path: str | Path, checkpoint: PolicyCheckpoint, *, with_training: bool) -> None:
    """Write via a temp file and a rename: a killed job leaves the previous file intact."""
    with atomic_path(path) as tmp:
        torch.save(checkpoint.to_payload(with_training=with_training), tmp)


def resolve_checkpoint(path: str | Path) -> Path:
    """A file, a `checkpoints/` folder or a run folder -> the policy file to load."""
    path = Path(path)
    if path.is_file():
        return path
    for candidate in (
        path / POLICY_FILE,
        path / CHECKPOINT_DIR / POLICY_FILE,
        path / RESUME_FILE,
        path / CHECKPOINT_DIR / RESUME_FILE,
    ):
        if candidate.is_file():
            return candidate
    if path.is_dir():
        raise CheckpointError(
            path, f"no {POLICY_FILE} or {RESUME_FILE} here or under {CHECKPOINT_DIR}/"
        )
    raise CheckpointError(path, "no such checkpoint file or folder")


def read_checkpoint(path: str | Path) -> PolicyCheckpoint:
    """Load and check a checkpoint; every problem is a `CheckpointError` naming the file."""
    file = resolve_checkpoint(path)
    try:
        payload = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as error:  # truncated zip, wrong file type, unpickling refused
        raise CheckpointError(
            file, f"unreadable or corrupt ({type(error).__name__}: {error})"
        ) from None
    if not isinstance(payload, dict):
        raise CheckpointError(file, f"holds a {type(payload).__name__}, not a checkpoint dict")
    missing = [k for k in REQUIRED if k not in payload]
    if missing:
        raise CheckpointError(file, f"not a SwitchVLA checkpoint: lacks {missing}")
    if payload["format"] != FORMAT or payload["version"] != VERSION:
        raise CheckpointError(
            file,
            f"format {payload['format']!r} version {payload['version']}, "
            f"expected {FORMAT!r} version {VERSION}",
        )
    try:
        config = SwitchVLAConfig.from_dict(payload["model_config"])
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
    )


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
