"""The pose estimator network: keypoints per camera (+ joints) -> every object's pose, with
optional wrist heads that read the objects relative to the hand."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from switchvla.policies.common.images import PixelNormalizer
from switchvla.policies.common.keypoints import KeypointEncoder
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM

#: Metres per unit of a wrist head's relative position output.
RELATIVE_SCALE = 0.1
#: Range of a head's predicted log variance of a position coordinate (m^2): 0.5 mm to 2.7 m.
LOG_VARIANCE_RANGE = (-15.0, 2.0)


def mlp(features: int, hidden: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(features, hidden),
        nn.SiLU(),
        nn.Linear(hidden, hidden),
        nn.SiLU(),
        nn.Linear(hidden, outputs),
    )


def fuse(positions: torch.Tensor, axes: torch.Tensor, log_variance: torch.Tensor) -> torch.Tensor:
    """The information-form mean of Gaussian estimates: (B, heads, objects, 3) positions, each
    head's variance axes (B, heads, 3, 3) and log variances along them (B, heads, objects, 3)
    -> (B, objects, 3). A wrist view fixes an object across its line of sight better than
    along it; per-axis variances let the other heads supply the depth. In float64: precisions
    span e^17."""
    rotation = axes.double()[:, :, None]  # (B, heads, 1, 3, 3)
    precision = torch.exp(-log_variance.double())  # (B, heads, objects, 3)
    information = (rotation * precision[..., None, :]) @ rotation.transpose(-1, -2)
    total = information.sum(1)  # (B, objects, 3, 3)
    weighted = (information @ positions.double()[..., None]).sum(1)  # (B, objects, 3, 1)
    return torch.linalg.solve(total, weighted)[..., 0].to(positions.dtype)


class PoseEstimator(nn.Module):
    """(B, cameras, S, S, 3) uint8 frames and (B, state_dim) normalised joints -> (B, 7 * objects)
    normalised poses. One keypoint CNN serves every camera (its keypoints keep their camera's
    place in the head's input); the joints, where `config.joints`, tell an object in the hand
    from one at rest.

    With `config.hand_relative` the joint head also predicts its positions' variances, and each
    wrist camera has a head of its own that reads that camera's keypoints and its TCP's pose
    and predicts every object's position relative to that TCP, with variances along the TCP's
    axes: an object near the hand fills the wrist view, and relative to the hand is what a
    grasp needs.
    The TCP frames ((B, wrist cameras, 3, 4), `hand_frames.HandFrames`) place these in the
    world, and the position returned is all heads' information-form mean (`fuse`)."""

    def __init__(self, config: PoseEstimatorConfig) -> None:
        super().__init__()
        config.validate()
        self.config = config
        self.pixels = PixelNormalizer()
        self.keypoints = KeypointEncoder(config.keypoint_channels)
        objects = len(config.object_names)
        features = len(config.cameras) * 2 * config.keypoint_channels
        features += config.state_dim if config.joints else 0
        variances = 3 * objects if config.hand_relative else 0
        self.head = mlp(features, config.hidden, POSE_DIM * objects + variances)
        if config.hand_relative:
            self.wrist_heads = nn.ModuleList(
                mlp(2 * config.keypoint_channels + 12, config.hidden, 6 * objects)
                for _ in config.wrist_cameras
            )
            # The world-position normalisation, to fuse in metres (`set_position_stats`).
            self.register_buffer("position_mean", torch.zeros(objects, 3))
            self.register_buffer("position_std", torch.ones(objects, 3))

    def set_position_stats(self, pose_stats: NormStats) -> None:
        objects = len(self.config.object_names)
        mean = np.asarray(pose_stats.mean, dtype=np.float32).reshape(objects, POSE_DIM)[:, :3]
        std = np.asarray(pose_stats.std, dtype=np.float32).reshape(objects, POSE_DIM)[:, :3]
        self.position_mean.copy_(torch.from_numpy(mean))
        self.position_std.copy_(torch.from_numpy(std))

    def parts(
        self, images: torch.Tensor, state: torch.Tensor, tcp: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        """ "poses" (B, 7 * objects) normalised; with `hand_relative` also each head's world
        "positions" (B, heads, objects, 3) in m, the "axes" its variances are along (B, heads,
        3, 3: world from head frame, the identity for the joint head, the TCP's rotation for a
        wrist head) and its "log_variances" (B, heads, objects, 3) along them, in m^2."""
        batch, objects = images.shape[0], len(self.config.object_names)
        keypoints = self.keypoints(self.pixels(images)).reshape(batch, len(self.config.cameras), -1)
        features = keypoints.reshape(batch, -1)
        if self.config.joints:
            features = torch.cat([features, state], dim=-1)
        out = self.head(features)
        if not self.config.hand_relative:
            return {"poses": out}
        if tcp is None:
            raise ValueError("a hand-relative estimator needs the TCP frames (tcp)")
        poses = out[:, : POSE_DIM * objects].reshape(batch, objects, POSE_DIM)
        positions = [poses[..., :3] * self.position_std + self.position_mean]
        log_variances = [out[:, POSE_DIM * objects :].reshape(batch, objects, 3)]
        axes = [torch.eye(3, dtype=out.dtype).expand(batch, 3, 3)]
        wrists = zip(self.wrist_heads, self.config.wrist_cameras, strict=True)
        for k, (head, camera) in enumerate(wrists):
            rotation, origin = tcp[:, k, :, :3], tcp[:, k, :, 3]
            # The shared keypoints, not trained through this head (from scratch, the wrist
            # heads' losses pulled the shared CNN off and every head came out worse), and the
            # TCP's pose: its height is what fixes an object's depth along the line of sight.
            reading = torch.cat([keypoints[:, camera].detach(), tcp[:, k].reshape(batch, 12)], -1)
            relative = head(reading).reshape(batch, objects, 6)
            world = torch.einsum("bij,bnj->bni", rotation, relative[..., :3] * RELATIVE_SCALE)
            positions.append(world + origin[:, None])
            log_variances.append(relative[..., 3:])
            axes.append(rotation)
        stacked = torch.stack(positions, dim=1)
        log_variance = torch.stack(log_variances, dim=1).clamp(*LOG_VARIANCE_RANGE)
        frames = torch.stack(axes, dim=1)
        fused = fuse(stacked, frames, log_variance)
        normalised = (fused - self.position_mean) / self.position_std
        fused_poses = torch.cat([normalised, poses[..., 3:]], dim=-1).reshape(batch, -1)
        return {
            "poses": fused_poses,
            "positions": stacked,
            "axes": frames,
            "log_variances": log_variance,
        }

    def forward(
        self, images: torch.Tensor, state: torch.Tensor, tcp: torch.Tensor | None = None
    ) -> torch.Tensor:
        return self.parts(images, state, tcp)["poses"]
