"""The estimator at run time: an observation's images and joints -> world-frame poses."""

from __future__ import annotations

import numpy as np
import torch

from switchvla.policies.common.images import resize_frames
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import EstimatorCheckpoint
from switchvla.policies.pose_estimator.hand_frames import HandFrames
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM
from switchvla.sim.observation import Observation


def unit_quaternions(poses: np.ndarray) -> np.ndarray:
    """(..., objects, 7) with each quaternion scaled to unit length and w >= 0 (q and -q are
    one rotation; the recorded ones are kept that way)."""
    out = np.array(poses, dtype=np.float64)
    q = out[..., 3:]
    q /= np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-9)
    q *= np.where(q[..., :1] < 0, -1.0, 1.0)
    return out


class PoseReader:
    """An `EstimatorCheckpoint` at run time: an observation's images and joints -> poses."""

    def __init__(self, checkpoint: EstimatorCheckpoint, device: torch.device | str = "cpu") -> None:
        self.checkpoint = checkpoint
        self.config = checkpoint.config
        self.device = torch.device(device)
        self.model = checkpoint.build().to(self.device)
        self.hand_frames = (
            HandFrames(
                self.config.kinematics,
                tuple(self.config.cameras[k] for k in self.config.wrist_cameras),
            )
            if self.config.hand_relative
            else None
        )

    @torch.no_grad()
    def estimate(self, frames: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """(B, cameras, S, S, 3) uint8 frames at the estimator's size and (B, D) joints ->
        (B, objects, 7) world-frame poses with unit quaternions."""
        state = self.checkpoint.state_stats.normalize(joints)
        tcp = None
        if self.hand_frames is not None:
            tcp = torch.from_numpy(self.hand_frames(joints)).to(self.device)
        predicted = self.model(
            torch.from_numpy(np.ascontiguousarray(frames)).to(self.device),
            torch.from_numpy(state).to(self.device),
            tcp,
        )
        poses = self.checkpoint.pose_stats.denormalize(predicted.cpu().numpy())
        return unit_quaternions(poses.reshape(len(frames), -1, POSE_DIM))

    def __call__(self, observation: Observation) -> dict[str, np.ndarray]:
        missing = [c for c in self.config.cameras if c not in observation.images]
        if missing:
            raise ValueError(
                f"observation lacks cameras {missing} (has {sorted(observation.images)}); "
                "the pose estimator needs sim.render and these cameras in sim.cameras"
            )
        size = self.config.image_size
        frames = np.stack([resize_frames(observation.images[c], size) for c in self.config.cameras])
        poses = self.estimate(frames[None], np.asarray(observation.joint_positions)[None])[0]
        return {name: poses[k] for k, name in enumerate(self.config.object_names)}
