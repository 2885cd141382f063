"""What a pose estimator is: its cameras, objects, sizes and heads (stored in its checkpoint)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from switchvla.policies.pose_estimator.hand_frames import wrist_arm_name
from switchvla.policies.switchvla.configuration_switchvla import CAMERAS


@dataclass(frozen=True)
class PoseEstimatorConfig:
    object_names: tuple[str, ...]
    state_dim: int
    cameras: tuple[str, ...] = CAMERAS
    image_size: int = 64
    keypoint_channels: int = 32
    hidden: int = 512
    #: The head also reads the joints. They place an object in the hand, but near a grasp
    #: they also let the estimate of a resting object follow the hand
    #: (docs/experiments/17-estimate-follows-the-hand.md).
    joints: bool = True
    #: Wrist heads: each wrist camera's keypoints and its TCP's pose -> every object's
    #: position relative to that TCP, placed in the world by the exact kinematics
    #: (`hand_frames.HandFrames` composed from `kinematics`) and fused with the joint head's
    #: by predicted variance.
    hand_relative: bool = False
    #: Config overrides (robot=..., scene=...) of the robot and scene the TCP frames come from.
    kinematics: tuple[str, ...] = ()

    def validate(self) -> None:
        unknown = [c for c in self.cameras if c not in CAMERAS]
        if not self.cameras or unknown:
            raise ValueError(
                f"cameras {list(self.cameras)}; valid: a non-empty subset of {CAMERAS}"
            )
        if not self.object_names:
            raise ValueError("object_names: the estimator needs at least one object")
        for name in ("state_dim", "image_size", "keypoint_channels", "hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.hand_relative and not self.wrist_cameras:
            raise ValueError(
                f"hand_relative needs a wrist camera among cameras {list(self.cameras)}"
            )
        if self.hand_relative and not self.kinematics:
            raise ValueError("hand_relative needs kinematics (robot=..., scene=... overrides)")

    @property
    def wrist_cameras(self) -> tuple[int, ...]:
        """Indices into `cameras` of the cameras that ride on a hand."""
        return tuple(k for k, c in enumerate(self.cameras) if wrist_arm_name(c) is not None)

    def to_dict(self) -> dict[str, Any]:
        raw = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in raw.items()}

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> PoseEstimatorConfig:
        config = PoseEstimatorConfig(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}
        )
        config.validate()
        return config
