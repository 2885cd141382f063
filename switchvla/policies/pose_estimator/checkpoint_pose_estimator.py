"""The pose estimator's files beside a policy: `pose_estimator.safetensors` (its weights) and
`pose_estimator.json` (config, normalisation stats, provenance, held-out report), read without
unpickling (`checkpoint_files`). The old single-file `pose_estimator.pt` loads only with
`allow_pickle=True`. `estimator_last.pt`, the resume file of `switchvla.training.estimator
train` (optimizer and rng state), stays a torch dict: the trainer writes it on this machine and
alone reads it back, with `torch.load(weights_only=True)`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from robots.identity import RobotIdentity
from switchvla.io_utils import atomic_path
from switchvla.policies.checkpoint_files import (
    CheckpointError,
    read_legacy,
    read_tensors_and_json,
    write_tensors_and_json,
)
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.policies.pose_estimator.modeling_pose_estimator import PoseEstimator

ESTIMATOR_FILE = "pose_estimator.safetensors"
ESTIMATOR_CONFIG = "pose_estimator.json"
LEGACY_FILE = "pose_estimator.pt"
RESUME_FILE = "estimator_last.pt"
FORMAT = "switchvla-pose-estimator"


@dataclass
class EstimatorCheckpoint:
    config: PoseEstimatorConfig
    weights: dict[str, torch.Tensor]
    state_stats: NormStats
    pose_stats: NormStats
    step: int = 0
    #: Where the training images came from: dataset roots, wrist mount, top cameras, and the
    #: robot's identity (`robot`, absent in estimators trained before it was recorded).
    provenance: dict[str, Any] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)  # held-out errors at `step`
    training: dict[str, Any] | None = None  # optimizer and rng (estimator_last.pt only)

    def payload(self) -> dict[str, Any]:
        """Everything but the weights and the training state: what the JSON file holds."""
        return {
            "format": FORMAT,
            "config": self.config.to_dict(),
            "state_stats": self.state_stats.to_dict(),
            "pose_stats": self.pose_stats.to_dict(),
            "step": int(self.step),
            "provenance": self.provenance,
            "report": self.report,
        }

    def save(self, path: str | Path) -> Path:
        """`pose_estimator.safetensors` + `pose_estimator.json` at `path` (the weights file
        or its folder), each atomically; returns the weights file."""
        weights = estimator_weights(Path(path))
        write_tensors_and_json(weights, weights.with_suffix(".json"), self.weights, self.payload())
        return weights

    def save_resume(self, path: str | Path) -> None:
        """The trainer's resume file, training state included (a torch dict)."""
        weights = {k: v.detach().cpu() for k, v in self.weights.items()}
        payload = self.payload() | {"weights": weights}
        if self.training is not None:
            payload["training"] = self.training
        with atomic_path(path) as tmp:
            torch.save(payload, tmp)

    @staticmethod
    def load(path: str | Path, *, allow_pickle: bool = False) -> EstimatorCheckpoint:
        """The estimator at `path` (its `.safetensors` or `.json` file, or their folder); an
        old `.pt` file only with `allow_pickle` (and then `weights_only=True`)."""
        path = Path(path)
        if path.suffix == ".pt":
            return EstimatorCheckpoint._parse(path, read_legacy(path, allow_pickle=allow_pickle))
        weights = estimator_weights(path)
        tensors, raw = read_tensors_and_json(weights, weights.with_suffix(".json"))
        return EstimatorCheckpoint._parse(weights, raw | {"weights": tensors})

    @staticmethod
    def load_resume(path: str | Path) -> EstimatorCheckpoint:
        """The trainer's own `estimator_last.pt` (`weights_only=True`)."""
        path = Path(path)
        return EstimatorCheckpoint._parse(path, read_legacy(path, allow_pickle=True))

    @staticmethod
    def _parse(file: Path, raw: Any) -> EstimatorCheckpoint:
        if not isinstance(raw, dict) or raw.get("format") != FORMAT:
            raise CheckpointError(file, f"not a pose estimator file (format {FORMAT!r} expected)")
        try:
            return EstimatorCheckpoint(
                config=PoseEstimatorConfig.from_dict(raw["config"]),
                weights=raw["weights"],
                state_stats=NormStats.from_dict(raw["state_stats"]),
                pose_stats=NormStats.from_dict(raw["pose_stats"]),
                step=int(raw["step"]),
                provenance=dict(raw.get("provenance") or {}),
                report=dict(raw.get("report") or {}),
                training=raw.get("training"),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise CheckpointError(file, f"bad pose estimator ({error})") from None

    def robot_differences(self, robot: RobotIdentity) -> list[tuple[str, Any, Any]]:
        """(field, estimator's, `robot`'s) for what differs between the robot whose data the
        estimator learnt from and `robot`, from what it records: its identity, else (trained
        before identities were) the robot its kinematics compose (`robot=NAME`) and the size
        of the joint vector it reads."""
        recorded = self.provenance.get("robot")
        if recorded is not None:
            return RobotIdentity.from_dict(recorded).differences(robot)
        found: list[tuple[str, Any, Any]] = []
        name = kinematics_robot(self.config.kinematics)
        if name is not None and name != robot.name:
            found.append(("name", name, robot.name))
        if self.config.state_dim != len(robot.joint_names):
            found.append(("command_size", self.config.state_dim, len(robot.joint_names)))
        return found

    def build(self) -> PoseEstimator:
        model = PoseEstimator(self.config)
        model.load_state_dict(self.weights)
        return model.eval()


def kinematics_robot(kinematics: tuple[str, ...]) -> str | None:
    """The robot a `robot=NAME` entry of an estimator's kinematics overrides names, if any."""
    names = [item.partition("=")[2] for item in kinematics if item.startswith("robot=")]
    return names[-1] if names else None


def estimator_weights(path: Path) -> Path:
    """The weights file an estimator path names: itself, its `.json`'s, or a folder's."""
    if path.suffix == ".json":
        return path.with_suffix(".safetensors")
    return path if path.suffix == ".safetensors" else path / ESTIMATOR_FILE


def estimator_beside(policy_file: Path) -> Path | None:
    """The pose estimator attached to a policy checkpoint (its weights file, else an old
    `pose_estimator.pt`, which `load` refuses without opt-in), if any."""
    folder = Path(policy_file).parent
    for name in (ESTIMATOR_FILE, ESTIMATOR_CONFIG, LEGACY_FILE):
        if (folder / name).is_file():
            return folder / (LEGACY_FILE if name == LEGACY_FILE else ESTIMATOR_FILE)
    return None


def estimator_files(found: Path) -> list[Path]:
    """The files of the estimator `estimator_beside` found."""
    return [found] if found.suffix == ".pt" else [found, found.with_suffix(".json")]
