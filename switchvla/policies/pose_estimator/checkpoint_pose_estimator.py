"""The pose estimator's file: `pose_estimator.pt` (weights_only torch dict) beside a policy."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from switchvla.io_utils import atomic_path
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.policies.pose_estimator.modeling_pose_estimator import PoseEstimator

ESTIMATOR_FILE = "pose_estimator.pt"
RESUME_FILE = "estimator_last.pt"
FORMAT = "switchvla-pose-estimator"


@dataclass
class EstimatorCheckpoint:
    config: PoseEstimatorConfig
    weights: dict[str, torch.Tensor]
    state_stats: NormStats
    pose_stats: NormStats
    step: int = 0
    #: Where the training images came from: dataset roots, wrist mount, top cameras.
    provenance: dict[str, Any] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)  # held-out errors at `step`
    training: dict[str, Any] | None = None  # optimizer and rng (estimator_last.pt only)

    def save(self, path: str | Path) -> None:
        payload = {
            "format": FORMAT,
            "config": self.config.to_dict(),
            "weights": {k: v.detach().cpu() for k, v in self.weights.items()},
            "state_stats": self.state_stats.to_dict(),
            "pose_stats": self.pose_stats.to_dict(),
            "step": int(self.step),
            "provenance": self.provenance,
            "report": self.report,
        }
        if self.training is not None:
            payload["training"] = self.training
        with atomic_path(path) as tmp:
            torch.save(payload, tmp)

    @staticmethod
    def load(path: str | Path) -> EstimatorCheckpoint:
        path = Path(path)
        try:
            raw = torch.load(path, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, EOFError) as error:
            raise ValueError(f"{path}: cannot read the pose estimator ({error})") from None
        if not isinstance(raw, dict) or raw.get("format") != FORMAT:
            raise ValueError(f"{path}: not a pose estimator file (format {FORMAT!r} expected)")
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

    def build(self) -> PoseEstimator:
        model = PoseEstimator(self.config)
        model.load_state_dict(self.weights)
        return model.eval()


def estimator_beside(policy_file: Path) -> Path | None:
    """The pose estimator attached to a policy checkpoint file, if any."""
    candidate = Path(policy_file).parent / ESTIMATOR_FILE
    return candidate if candidate.is_file() else None
