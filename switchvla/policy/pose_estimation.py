"""Object poses read off the camera images: the perception half of a camera policy.

Given every object's pose, the state-observation policy meets the switching targets; the
end-to-end camera policies, at the same budget and the same error on the demonstrations,
still close 2 cm off the small objects (README, "Given the objects' poses"). This module
trains what they lack on its own: a `PoseEstimator` (per camera, `keypoints.KeypointEncoder`'s
spatial-softmax keypoints; with the joints, a 3-layer MLP to every object's 7-D pose) on
every frame of the demonstrations, supervised by the poses the simulator recorded, as the
policy's object-position head is. At run time `EstimatedPosesPolicy` puts its estimates in
place of the observation's poses before a state-observation policy sees them, so the pair
reads only images, joints and language; the simulator's poses are never passed on.

    python -m switchvla.policy.pose_estimation train --dataset D [D ...] --out DIR
    python -m switchvla.policy.pose_estimation score DIR/pose_estimator.pt --dataset D [D ...]
    python -m switchvla.policy.pose_estimation attach DIR/pose_estimator.pt STATE_POLICY DEST

`train` resumes from `DIR/estimator_last.pt`; `score` reports a trained estimator's held-out
error on datasets (split as its training split them; rollouts score the closed-loop error);
`attach` copies a state policy's checkpoint folder to DEST with the estimator beside it,
which `load_policy` then wraps.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from robots.transforms import quaternion_yaw, wrap_angle
from switchvla.data.errors import DatasetError
from switchvla.data.union import DatasetUnion
from switchvla.io_utils import atomic_path, write_json
from switchvla.policy.configuration_switchvla import CAMERAS
from switchvla.policy.data import split_episodes
from switchvla.policy.frame_cache import open_frame_caches
from switchvla.policy.hand_frames import HandFrames, wrist_arm_name
from switchvla.policy.images import PixelNormalizer, resize_frames
from switchvla.policy.interface import PolicyOutput, PolicyWrapper
from switchvla.policy.keypoints import KeypointEncoder
from switchvla.policy.modeling_switchvla import POSE_DIM
from switchvla.policy.normalization import NormStats
from switchvla.policy.resting_filter import RestingFilter
from switchvla.policy.schedule import cosine_decay
from switchvla.sim.observation import Observation

ESTIMATOR_FILE = "pose_estimator.pt"
#: Floors of the target stds, per pose entry: a plate that never tilts must not turn a
#: 0.1 degree wobble into a unit of loss (positions in m, quaternion components).
POSITION_STD_FLOOR, QUATERNION_STD_FLOOR = 5e-3, 5e-2
RESUME_FILE = "estimator_last.pt"
FORMAT = "switchvla-pose-estimator"
#: The heading of the model card section `attach` writes.
ESTIMATOR_SECTION = f"## Pose estimator (`{ESTIMATOR_FILE}`)"


@dataclass(frozen=True)
class PoseEstimatorConfig:
    object_names: tuple[str, ...]
    state_dim: int
    cameras: tuple[str, ...] = CAMERAS
    image_size: int = 64
    keypoint_channels: int = 32
    hidden: int = 512
    #: The head also reads the joints. They place an object in the hand, but near a grasp
    #: they also let the estimate of a resting object follow the hand (README, "What limits").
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


#: Parts of a pose the diagnostic `simulator_parts` can take from the simulator instead.
POSE_PARTS = {"position": slice(0, 3), "orientation": slice(3, 7)}


class EstimatedPosesPolicy(PolicyWrapper):
    """A state-observation policy that sees the estimator's poses, never the simulator's.

    `simulator_parts` (a diagnostic, `+policy.simulator_pose_parts=[position]`): those parts of
    every pose come from the simulator instead, which splits a camera policy's failures into
    the estimate's position and orientation; with any part set it no longer reads only images."""

    def __init__(
        self,
        policy: Any,
        reader: PoseReader,
        simulator_parts: tuple[str, ...] = (),
        resting_filter: RestingFilter | None = None,
    ) -> None:
        missing = [n for n in policy.config.object_names if n not in reader.config.object_names]
        if missing:
            raise ValueError(
                f"the pose estimator does not estimate {missing}, which the policy reads"
            )
        unknown = [p for p in simulator_parts if p not in POSE_PARTS]
        if unknown:
            raise ValueError(
                f"simulator_pose_parts {list(simulator_parts)}: valid parts {list(POSE_PARTS)}"
            )
        self.policy, self.reader = policy, reader
        self.simulator_parts = tuple(simulator_parts)
        self.resting_filter = resting_filter
        self.raw_poses: dict[str, np.ndarray] = {}  # the estimator's, before the filter

    _OWN = ("policy", "reader", "simulator_parts", "resting_filter", "raw_poses")

    def observed(self, observation: Observation) -> Observation:
        """The observation with the estimator's poses in place of the simulator's (through
        the resting filter, which keeps state within an episode: one call a frame)."""
        poses = self.reader(observation)
        if self.resting_filter is not None:
            self.raw_poses = poses
            poses = self.resting_filter(poses, observation.joint_positions)
        if self.simulator_parts:  # new arrays: the raw estimates stay as they were logged
            poses = {name: pose.copy() for name, pose in poses.items()}
        for name, pose in poses.items():
            for part in self.simulator_parts:
                pose[POSE_PARTS[part]] = observation.object_poses[name][POSE_PARTS[part]]
        return replace(observation, object_poses=poses)

    def observation_inputs(self, observation: Observation):
        return self.policy.observation_inputs(self.observed(observation))

    def reset(self) -> None:
        self.policy.reset()
        if self.resting_filter is not None:
            self.resting_filter.reset()

    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        started = time.perf_counter()
        estimated = self.observed(observation)
        poses = estimated.object_poses
        estimate_ms = (time.perf_counter() - started) * 1e3
        output = self.policy.step(estimated, instruction)
        output.info["estimated_poses"] = {name: pose.tolist() for name, pose in poses.items()}
        if self.resting_filter is not None:
            raw = self.raw_poses
            output.info["raw_estimated_poses"] = {n: p.tolist() for n, p in raw.items()}
        output.timing_ms["pose_estimate"] = estimate_ms
        output.timing_ms["step"] = output.timing_ms.get("step", 0.0) + estimate_ms
        return output


# --- training ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class EstimatorTraining:
    steps: int = 4000
    batch_size: int = 64
    lr: float = 1e-3
    lr_min: float = 1e-5  # cosine decay to this at `steps`
    weight_decay: float = 1e-4
    holdout_fraction: float = 0.2  # by episode, as the policy trainer splits
    split_seed: int = 0
    seed: int = 0
    eval_every: int = 500
    keypoint_channels: int = 32
    hidden: int = 512
    joints: bool = True
    #: Side of the square frames the estimator reads, px (the cameras render 128): a 1.4 m
    #: table across 64 px is 2.2 cm a pixel, about the error that fails a pick.
    image_size: int = 64
    #: Loss weight of the quaternion entries against the positions'. A 2 cm position error is
    #: what fails a pick; weighed as much as the positions (1.0) the orientation came out no
    #: better on workstation2's boxes and the positions worse (README, workstation2).
    quaternion_weight: float = 0.1
    #: An estimator to start from (its weights and normalisation; a fresh optimiser and
    #: schedule): fine-tuning on added data, e.g. closed-loop rollouts (`switchvla.eval.rollouts`).
    init_from: str | None = None
    #: Wrist heads that read the target relative to the hand (`PoseEstimatorConfig`).
    hand_relative: bool = False
    #: Weight of the heads' variance likelihood in the loss.
    variance_weight: float = 0.1


class PoseFrames:
    """Every frame of the datasets: images (the trainer's frame cache), joints and poses."""

    def __init__(
        self,
        dataset: list[str],
        cache_dir: Path,
        config_cameras: tuple[str, ...],
        size: int,
        s: EstimatorTraining,
    ) -> None:
        union = DatasetUnion.open(dataset)
        if union.arrays.object_poses is None:
            raise ValueError(f"dataset {dataset} records no object poses")
        self.union = union
        self.objects = tuple(union.spec.object_names)
        self.frames = open_frame_caches(union.readers, list(config_cameras), size, cache_dir)
        self.kinematics = kinematics_of(union)
        self.wrist_cameras = tuple(c for c in config_cameras if wrist_arm_name(c) is not None)
        # Each wrist camera's TCP frame at every frame: the wrist heads' input, and the
        # near-hand rows of the held-out report.
        self.tcp = (
            HandFrames(self.kinematics, self.wrist_cameras)(union.arrays.state)
            if self.kinematics and self.wrist_cameras
            else None
        )
        train, held = split_episodes(
            [e.task_index for e in union.episodes], s.holdout_fraction, s.split_seed
        )

        def frames_of(episodes: list[int]) -> np.ndarray:
            return np.concatenate(
                [
                    np.arange(union.episodes[k].from_index, union.episodes[k].to_index)
                    for k in episodes
                ]
            )

        self.train, self.held = frames_of(train), frames_of(held)
        # Each frame's episode's first frame: where its objects started.
        self.episode_start = np.concatenate(
            [np.full(e.to_index - e.from_index, e.from_index) for e in union.episodes]
        )
        arrays = union.arrays
        self.state_stats = NormStats.fit(arrays.state[self.train])
        poses = unit_quaternions(arrays.object_poses.reshape(len(arrays.state), -1, POSE_DIM))
        self.poses = poses.reshape(len(arrays.state), -1)
        per_pose = np.array([POSITION_STD_FLOOR] * 3 + [QUATERNION_STD_FLOOR] * 4)
        self.pose_stats = NormStats.fit(
            self.poses[self.train], floor=np.tile(per_pose, len(self.objects))
        )
        weight = np.array([1.0] * 3 + [s.quaternion_weight] * 4, dtype=np.float32)
        self.loss_weight = torch.from_numpy(np.tile(weight, len(self.objects)))
        self.use_stats(self.state_stats, self.pose_stats)

    def use_stats(self, state_stats: NormStats, pose_stats: NormStats) -> None:
        """Normalise joints and poses with these statistics (an initial estimator's)."""
        self.state_stats, self.pose_stats = state_stats, pose_stats
        self.states = state_stats.normalize(self.union.arrays.state)
        self.targets = pose_stats.normalize(self.poses)

    def batch(
        self, index: np.ndarray
    ) -> tuple[tuple[torch.Tensor, torch.Tensor, torch.Tensor | None], torch.Tensor]:
        """The model's inputs (images, normalised joints, TCP frames) and normalised poses."""
        order = np.argsort(index)
        images = np.empty((len(index), *self.frames.shape[1:]), dtype=np.uint8)
        images[order] = self.frames[index[order]]
        tcp = None if self.tcp is None else torch.from_numpy(self.tcp[index])
        inputs = (torch.from_numpy(images), torch.from_numpy(self.states[index]), tcp)
        return inputs, torch.from_numpy(self.targets[index])


def kinematics_of(union: DatasetUnion) -> tuple[str, ...]:
    """The config overrides that compose the datasets' robot and scene (one scene); () when
    they span several."""
    if len(union.scenes) != 1:
        return ()
    return (f"robot={union.spec.robot_type}", f"scene={union.scenes[0]}")


#: A held-out frame is an approach frame of an object that still rests where its episode
#: began (within `RESTING_M`) with a TCP within `APPROACH_M` of it: where the estimate's error
#: decides whether the fingers close around it or land on it.
APPROACH_M, RESTING_M = 0.1, 0.005


def held_out_report(model: PoseEstimator, data: PoseFrames, limit: int = 4000) -> dict[str, Any]:
    """Position error (cm, RMS over x, y, z) per object on held-out frames, evenly spaced."""
    index = data.held[np.linspace(0, len(data.held) - 1, min(limit, len(data.held))).astype(int)]
    model.eval()
    with torch.no_grad():
        predicted = torch.cat(
            [model(*data.batch(index[i : i + 128])[0]) for i in range(0, len(index), 128)]
        ).numpy()
    model.train()
    estimate = data.pose_stats.denormalize(predicted).reshape(len(index), -1, POSE_DIM)
    truth = data.poses[index].reshape(len(index), -1, POSE_DIM)
    report: dict[str, Any] = {
        "held_out_frames": int(len(index)),
        "normalised_mse": float(((predicted - data.targets[index]) ** 2).mean()),
        "objects": {},
    }
    for k, name in enumerate(data.objects):
        error = np.linalg.norm(estimate[:, k, :3] - truth[:, k, :3], axis=-1) * 100.0
        spread = np.linalg.norm(truth[:, k, :3] - truth[:, k, :3].mean(0), axis=-1) * 100.0
        turn = wrap_angle(quaternion_yaw(estimate[:, k, 3:]) - quaternion_yaw(truth[:, k, 3:]))
        row = {
            "position_rmse_cm": float(np.sqrt((error**2).mean())),
            "position_median_cm": float(np.median(error)),
            "position_p95_cm": float(np.percentile(error, 95)),
            "spread_rmse_cm": float(np.sqrt((spread**2).mean())),  # predicting the mean
            "yaw_rmse_deg": float(np.degrees(np.sqrt((turn**2).mean()))),
        }
        if data.tcp is not None:
            hands = data.tcp[index][:, :, :, 3]  # (frames, wrist cameras, 3)
            reach = np.linalg.norm(hands - truth[:, None, k, :3], axis=-1).min(1)
            start = data.poses[data.episode_start[index]].reshape(len(index), -1, POSE_DIM)
            resting = np.linalg.norm(truth[:, k, :3] - start[:, k, :3], axis=-1) < RESTING_M
            approach = resting & (reach < APPROACH_M)
            row["approach_frames"] = int(approach.sum())
            row["approach_rmse_cm"] = (
                float(np.sqrt((error[approach] ** 2).mean())) if approach.any() else float("nan")
            )
        report["objects"][name] = row
    return report


def estimator_loss(
    model: PoseEstimator,
    inputs: tuple[torch.Tensor, torch.Tensor, torch.Tensor | None],
    targets: torch.Tensor,
    data: PoseFrames,
    s: EstimatorTraining,
) -> torch.Tensor:
    """Weighted squared error of the normalised poses; a hand-relative estimator adds each
    head's own position error (so every head learns alone, not only through the fusion) and
    a Gaussian likelihood that makes each head's log variance its expected squared error."""
    parts = model.parts(*inputs)
    loss = (data.loss_weight * (parts["poses"] - targets) ** 2).mean()
    if "positions" not in parts:
        return loss
    objects = len(model.config.object_names)
    truth = targets.reshape(len(targets), objects, POSE_DIM)[..., :3]
    truth = truth * model.position_std + model.position_mean  # m, (B, objects, 3)
    error = parts["positions"] - truth[:, None]  # (B, heads, objects, 3), world axes
    # In units of RELATIVE_SCALE on every axis: by the poses' normalisation (a 5 mm floor on
    # the height, which the table fixes) a head's height error would weigh 400 times its error
    # across the table, where a grasp misses.
    per_head = ((error / RELATIVE_SCALE) ** 2).mean()
    # Along each head's variance axes: error_head = R^T error_world, m^2 per axis.
    squared = torch.einsum("bhji,bhnj->bhni", parts["axes"], error.detach()) ** 2
    log_variance = parts["log_variances"]
    likelihood = 0.5 * (squared * torch.exp(-log_variance) + log_variance).mean()
    return loss + per_head + s.variance_weight * likelihood


#: The joint head's log variance when wrist heads are added to a trained estimator: (2 cm)^2,
#: about its held-out error, so the new heads, unsure at first, do not outweigh it.
INITIAL_LOG_VARIANCE = float(np.log(0.02**2))


def add_wrist_heads(model: PoseEstimator, weights: dict[str, torch.Tensor]) -> None:
    """Load a plain estimator's weights into a hand-relative `model`: the keypoint CNN and the
    joint head as they were, the joint head's new variance outputs at `INITIAL_LOG_VARIANCE`;
    the wrist heads keep their fresh initialisation."""
    state = model.state_dict()
    last = f"head.{len(model.head) - 1}"
    for name, value in weights.items():
        if name in (f"{last}.weight", f"{last}.bias"):
            continue
        state[name] = value
    rows = weights[f"{last}.bias"].shape[0]
    state[f"{last}.weight"][:rows] = weights[f"{last}.weight"]
    state[f"{last}.weight"][rows:] = 0.0
    state[f"{last}.bias"][:rows] = weights[f"{last}.bias"]
    state[f"{last}.bias"][rows:] = INITIAL_LOG_VARIANCE
    model.load_state_dict(state)


def cosine_lr(step: int, s: EstimatorTraining) -> float:
    return cosine_decay(s.lr, s.lr_min, step / s.steps)


def train(
    dataset: list[str], out: Path, s: EstimatorTraining, cache_dir: Path | None = None
) -> EstimatorCheckpoint:
    """Train (or resume) the estimator into `out`; returns the final checkpoint."""
    data = PoseFrames(dataset, cache_dir or out / "cache", CAMERAS, s.image_size, s)
    config = PoseEstimatorConfig(
        object_names=data.objects,
        state_dim=data.states.shape[1],
        image_size=s.image_size,
        keypoint_channels=s.keypoint_channels,
        hidden=s.hidden,
        joints=s.joints,
        hand_relative=s.hand_relative,
        kinematics=data.kinematics if s.hand_relative else (),
    )
    if s.hand_relative and not data.kinematics:
        raise ValueError(
            f"--hand-relative: datasets of one scene needed, these span {data.union.scenes}"
        )
    torch.manual_seed(s.seed)
    model = PoseEstimator(config)
    if s.hand_relative:
        model.set_position_stats(data.pose_stats)
    optimizer = torch.optim.AdamW(model.parameters(), lr=s.lr, weight_decay=s.weight_decay)
    rng = np.random.default_rng(s.seed)
    start, history, initial_command = 0, [], None
    resume = out / RESUME_FILE
    if resume.is_file():
        saved = EstimatorCheckpoint.load(resume)
        if saved.config != config or saved.training is None:
            raise ValueError(
                f"{resume}: made with another dataset or settings; remove it to restart"
            )
        model.load_state_dict(saved.weights)
        data.use_stats(saved.state_stats, saved.pose_stats)  # an --init-from run's are its own
        optimizer.load_state_dict(saved.training["optimizer"])
        rng.bit_generator.state = saved.training["rng"]
        start, history = saved.step, list(saved.training["history"])
        initial_command = saved.provenance.get("initial_command")
        print(f"resuming {resume} at step {start}")
    elif s.init_from is not None:
        initial = EstimatorCheckpoint.load(s.init_from)
        plain = replace(config, hand_relative=False, kinematics=())
        if initial.config == config:
            model.load_state_dict(initial.weights)  # a hand-relative one's position stats too
        elif config.hand_relative and initial.config == plain:
            add_wrist_heads(model, initial.weights)
        else:
            raise ValueError(
                f"--init-from {s.init_from}: an estimator of another shape or objects "
                f"({initial.config} vs {config})"
            )
        data.use_stats(initial.state_stats, initial.pose_stats)
        if config.hand_relative:
            model.set_position_stats(data.pose_stats)
        print(f"starting from {s.init_from} (its step {initial.step})")
        # Its own training, so the card reproduces the chain without the file it started from.
        initial_command = train_command(initial.provenance, initial.config, initial.step, "OUT0")
    provenance = {
        "datasets": [str(r) for r in data.union.roots],
        "wrist_camera": data.union.spec.wrist_camera,
        "top_cameras": data.union.top_cameras,
        "training": asdict(s),
        "train_frames": int(len(data.train)),
    }
    if initial_command:
        provenance["initial_command"] = initial_command

    def checkpoint(step: int, report: dict, with_training: bool) -> EstimatorCheckpoint:
        return EstimatorCheckpoint(
            config,
            {k: v.clone() for k, v in model.state_dict().items()},
            data.state_stats,
            data.pose_stats,
            step,
            provenance,
            report,
            {
                "optimizer": optimizer.state_dict(),
                "rng": rng.bit_generator.state,
                "history": history,
            }
            if with_training
            else None,
        )

    started = time.perf_counter()
    bar = tqdm(range(start, s.steps), initial=start, total=s.steps, desc="pose estimator")
    for step in bar:
        for group in optimizer.param_groups:
            group["lr"] = cosine_lr(step, s)
        inputs, targets = data.batch(rng.choice(data.train, size=s.batch_size))
        loss = estimator_loss(model, inputs, targets, data, s)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        bar.set_postfix(loss=f"{loss.item():.4f}")
        done = step + 1
        if done % s.eval_every == 0 or done == s.steps:
            report = held_out_report(model, data)
            history.append({"step": done, "loss": float(loss.item()), **report})
            worst = max(v["position_rmse_cm"] for v in report["objects"].values())
            turn = max(v["yaw_rmse_deg"] for v in report["objects"].values())
            bar.write(
                f"step {done}: held-out normalised mse {report['normalised_mse']:.4f}, "
                f"worst object position rmse {worst:.2f} cm, worst yaw rmse {turn:.1f} deg"
            )
            checkpoint(done, report, with_training=True).save(resume)
    final = checkpoint(s.steps, history[-1] if history else held_out_report(model, data), False)
    final.report = {**final.report, "elapsed_s_this_run": time.perf_counter() - started}
    final.save(out / ESTIMATOR_FILE)
    write_json(out / "history.json", history)
    return final


def score(
    estimator: str | Path, dataset: list[str], cache_dir: Path, limit: int = 4000
) -> dict[str, Any]:
    """The held-out report of a trained estimator on the held-out episodes of `dataset`, split
    as its own training split them (same fraction and seed): two estimators trained on the
    same datasets are compared on the same frames, near-hand rows included."""
    checkpoint = EstimatorCheckpoint.load(estimator)
    config = checkpoint.config
    trained = checkpoint.provenance.get("training") or {}
    settings = replace(
        EstimatorTraining(),
        holdout_fraction=trained.get("holdout_fraction", EstimatorTraining.holdout_fraction),
        split_seed=trained.get("split_seed", EstimatorTraining.split_seed),
    )
    data = PoseFrames(dataset, cache_dir, config.cameras, config.image_size, settings)
    if data.objects != tuple(config.object_names):
        raise ValueError(
            f"{estimator} estimates {list(config.object_names)}; the datasets record "
            f"{list(data.objects)}"
        )
    data.use_stats(checkpoint.state_stats, checkpoint.pose_stats)
    return held_out_report(checkpoint.build(), data, limit)


def estimated_poses(
    estimator: str | Path, union: DatasetUnion, cache_dir: Path, progress: bool = True
) -> np.ndarray:
    """(N, 7 * objects) poses the estimator reads off every frame of `union`, in its object
    order: what a state policy trained on them sees in place of the recorded poses."""
    checkpoint = EstimatorCheckpoint.load(estimator)
    names = tuple(union.spec.object_names)
    if tuple(checkpoint.config.object_names) != names:
        raise ValueError(
            f"{estimator} estimates {list(checkpoint.config.object_names)}; the datasets "
            f"record {list(names)}"
        )
    reader = PoseReader(checkpoint)
    config = checkpoint.config
    frames = open_frame_caches(
        union.readers, list(config.cameras), config.image_size, cache_dir, progress=progress
    )
    joints = union.arrays.state
    out = np.empty((union.num_frames, POSE_DIM * len(names)), dtype=np.float32)
    for start in tqdm(
        range(0, union.num_frames, 512), desc="estimating poses", disable=not progress
    ):
        index = np.arange(start, min(start + 512, union.num_frames))
        out[index] = reader.estimate(frames[index], joints[index]).reshape(len(index), -1)
    return out


# --- attaching to a state policy --------------------------------------------------------------


def attach(estimator: Path, policy: Path, dest: Path) -> Path:
    """Copy the state policy's checkpoint folder to `dest` with the estimator beside
    `policy.pt`; refuses a policy that reads images, or one trained on other camera views."""
    from switchvla.policy.checkpoint import read_checkpoint, resolve_checkpoint
    from switchvla.policy.ship import STATE_OBSERVATION

    file = resolve_checkpoint(policy)
    checkpoint = read_checkpoint(file)
    if checkpoint.model_config.observation != "state":
        raise ValueError(
            f"{file}: observation {checkpoint.model_config.observation!r}; "
            "attach a pose estimator to a policy with observation 'state'"
        )
    reader = EstimatorCheckpoint.load(estimator)
    missing = [
        n for n in checkpoint.model_config.object_names if n not in reader.config.object_names
    ]
    if missing:
        raise ValueError(f"{estimator} does not estimate {missing}, which {file} reads")
    seen = reader.provenance.get("wrist_camera")
    if checkpoint.wrist_camera is not None and seen is not None and seen != checkpoint.wrist_camera:
        raise ValueError(
            f"{estimator} saw wrist cameras {seen}, {file} records {checkpoint.wrist_camera}"
        )
    for scene, top in checkpoint.top_cameras.items():
        other = (reader.provenance.get("top_cameras") or {}).get(scene)
        if other is not None and other != top:
            raise ValueError(
                f"{estimator} saw the {scene} top camera {other}, {file} records {top}"
            )
    if dest.resolve() != file.parent.resolve():
        dest.mkdir(parents=True, exist_ok=True)
        for item in file.parent.iterdir():
            if item.is_file() and item.name != ESTIMATOR_FILE:
                shutil.copy2(item, dest / item.name)
    shutil.copy2(estimator, dest / ESTIMATOR_FILE)
    card = dest / "MODEL_CARD.md"
    before = card.read_text() if card.is_file() else ""
    # Attaching to a camera policy's folder replaces its estimator, and its card's section.
    before = before.split(ESTIMATOR_SECTION, 1)[0].rstrip("\n") + ("\n" if before else "")
    # The copied card speaks of its source folder and of privileged poses: now of dest's.
    before = before.replace(f"# `{file.parent.name}`", f"# `{dest.name}`", 1)
    before = before.replace(f"checkpoints/{file.parent.name} ", f"{dest} ")
    before = before.replace(f"checkpoints/{file.parent.name}\n", f"{dest}\n")
    before = before.replace(
        STATE_OBSERVATION,
        "object poses read off the camera images by `pose_estimator.pt`, see below",
    )
    with atomic_path(card) as tmp:
        tmp.write_text(before + estimator_card(reader, file, dest))
    return dest


COMMAND = "python -m switchvla.policy.pose_estimation"


def train_command(
    provenance: dict[str, Any], config: PoseEstimatorConfig, step: int, out: str
) -> str:
    """The `train` command line that makes an estimator of this provenance (non-defaults only)."""
    s = provenance.get("training") or {}
    default = EstimatorTraining()
    flags = f" --steps {step}"
    for key, flag in (("batch_size", "--batch-size"), ("lr", "--lr")):
        if s.get(key, getattr(default, key)) != getattr(default, key):
            flags += f" {flag} {s[key]}"
    if not config.joints:
        flags += " --no-joints"
    if config.image_size != default.image_size:
        flags += f" --image-size {config.image_size}"
    weight = s.get("quaternion_weight", default.quaternion_weight)
    if weight != default.quaternion_weight:
        flags += f" --quaternion-weight {weight}"
    if s.get("init_from"):
        started = "OUT0/" + ESTIMATOR_FILE if provenance.get("initial_command") else s["init_from"]
        flags += f" --init-from {started}"
    if config.hand_relative:
        flags += " --hand-relative"
    datasets = " ".join(provenance.get("datasets") or [])
    return f"{COMMAND} train --dataset {datasets} --out {out}{flags}"


def estimator_card(reader: EstimatorCheckpoint, policy: Path, dest: Path) -> str:
    """The model card section that says the policy's poses come from the images, and how."""
    s = reader.provenance.get("training") or {}
    datasets = " ".join(reader.provenance.get("datasets") or [])
    weight = s.get("quaternion_weight", EstimatorTraining.quaternion_weight)
    rows = "\n".join(
        f"| {name} | {row['position_rmse_cm']:.2f} | {row['position_median_cm']:.2f} | "
        f"{row['position_p95_cm']:.2f} | {row['spread_rmse_cm']:.2f} | "
        f"{row.get('approach_rmse_cm', float('nan')):.2f} | "
        f"{row.get('yaw_rmse_deg', float('nan')):.1f} |"
        for name, row in (reader.report.get("objects") or {}).items()
    )
    wrist_heads = ""
    if reader.config.hand_relative:
        wrist_heads = (
            " Each wrist camera also has a head that reads every object's position relative\n"
            "to its arm's TCP from that camera's keypoints and the TCP's pose;\n"
            f"the exact kinematics ({', '.join(reader.config.kinematics)}) place it in\n"
            "the world, and the position used is the information-form mean of these heads\n"
            "and the joint head, each with variances along its own axes."
        )
    joints = " and the joints" if reader.config.joints else " (not the joints)"
    reproduce = train_command(reader.provenance, reader.config, reader.step, "OUT")
    initial, note = reader.provenance.get("initial_command"), ""
    if initial:
        reproduce = f"{initial}\n    {reproduce}"
    elif s.get("init_from"):
        note = (
            "\n`--init-from` names the estimator this one started from: the file that path held"
            "\nbefore this estimator was attached (the repository's history keeps it).\n"
        )
    return f"""
{ESTIMATOR_SECTION}: this checkpoint reads the cameras

With `{ESTIMATOR_FILE}` beside `policy.pt`, `load_policy` feeds the policy above the object
poses that `switchvla.policy.pose_estimation.PoseEstimator` reads off the
{", ".join(reader.config.cameras)} images ({reader.config.image_size} px){joints} at
every step; the simulator's poses never reach it. The estimator: a spatial-softmax keypoint
CNN ({reader.config.keypoint_channels} keypoints per camera) and a 3-layer MLP (width
{reader.config.hidden}), trained on every frame of {datasets}
({reader.provenance.get("train_frames", "?")} training frames) for {reader.step} steps x
batch {s.get("batch_size", "?")}, lr {s.get("lr", "?")} with a cosine decay to
{s.get("lr_min", "?")}, supervised by the poses the simulator recorded.{wrist_heads}

Held-out error on {reader.report.get("held_out_frames", "?")} frames of held-out
episodes (position in cm; "mean pose": predicting each object's mean position; "approach":
frames where the object still rests and a TCP is within {APPROACH_M * 100:.0f} cm of it; yaw
RMSE in degrees, orientation loss weight {weight} against the positions'):

| object | RMSE | median | 95th percentile | mean pose | approach RMSE | yaw RMSE (deg) |
|---|---|---|---|---|---|---|
{rows}

Reproduce:

    {reproduce}
    {COMMAND} attach OUT/{ESTIMATOR_FILE} {policy.parent} {dest}
{note}"""


def estimator_beside(policy_file: Path) -> Path | None:
    """The pose estimator attached to a policy checkpoint file, if any."""
    candidate = Path(policy_file).parent / ESTIMATOR_FILE
    return candidate if candidate.is_file() else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m switchvla.policy.pose_estimation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True)
    defaults = EstimatorTraining()
    fit = commands.add_parser("train", help="train (or resume) an estimator on demonstrations")
    fit.add_argument("--dataset", nargs="+", required=True, help="datasets of switchvla.collect")
    fit.add_argument("--out", type=Path, required=True, help="run folder (resumes from it)")
    fit.add_argument("--steps", type=int, default=defaults.steps)
    fit.add_argument("--batch-size", type=int, default=defaults.batch_size)
    fit.add_argument("--lr", type=float, default=defaults.lr)
    fit.add_argument("--eval-every", type=int, default=defaults.eval_every)
    fit.add_argument(
        "--image-size",
        type=int,
        default=defaults.image_size,
        help="px side of the frames it reads (the cameras render 128; 64 by default)",
    )
    fit.add_argument(
        "--quaternion-weight",
        type=float,
        default=defaults.quaternion_weight,
        help="loss weight of the orientation entries against the positions' (yaw of boxes)",
    )
    fit.add_argument(
        "--init-from",
        default=None,
        help="pose_estimator.pt to start from (its weights and normalisation): fine-tuning",
    )
    fit.add_argument(
        "--hand-relative",
        action="store_true",
        help="wrist heads: each wrist camera reads the objects relative to its TCP, placed by "
        "the exact kinematics and fused with the joint head by predicted variance",
    )
    fit.add_argument(
        "--no-joints",
        dest="joints",
        action="store_false",
        help="images only: the estimate of a resting object cannot follow the hand's joints",
    )
    fit.add_argument(
        "--cache-dir",
        type=Path,
        default=None,
        help="decoded-frame cache (default OUT/cache; a training run's cache/ serves)",
    )
    fit.add_argument("--threads", type=int, default=2, help="torch threads")
    fit.add_argument("--json", action="store_true", help="print the final report as JSON")
    rate = commands.add_parser(
        "score", help="an estimator's held-out report on datasets (near-hand rows included)"
    )
    rate.add_argument("estimator", type=Path, help="pose_estimator.pt")
    rate.add_argument("--dataset", nargs="+", required=True, help="the datasets it trained on")
    rate.add_argument("--cache-dir", type=Path, required=True, help="decoded-frame cache")
    rate.add_argument("--threads", type=int, default=2, help="torch threads")
    join = commands.add_parser("attach", help="a state policy + an estimator -> a camera policy")
    join.add_argument("estimator", type=Path, help="pose_estimator.pt of `train`")
    join.add_argument("policy", type=Path, help="a state-observation checkpoint (file or folder)")
    join.add_argument("dest", type=Path, help="the new checkpoint folder")
    args = parser.parse_args(argv)
    try:
        if args.command == "attach":
            print(attach(args.estimator, args.policy, args.dest))
            return 0
        torch.set_num_threads(args.threads)
        if args.command == "score":
            print(json.dumps(score(args.estimator, list(args.dataset), args.cache_dir), indent=2))
            return 0
        if min(args.steps, args.batch_size, args.eval_every, args.image_size) < 1 or args.lr <= 0:
            parser.error(
                "--steps, --batch-size, --eval-every and --image-size must be >= 1, --lr > 0"
            )
        if args.quaternion_weight < 0:
            parser.error(f"--quaternion-weight {args.quaternion_weight}: must be >= 0")
        settings = replace(
            defaults,
            steps=args.steps,
            batch_size=args.batch_size,
            lr=args.lr,
            eval_every=args.eval_every,
            joints=args.joints,
            image_size=args.image_size,
            quaternion_weight=args.quaternion_weight,
            init_from=args.init_from,
            hand_relative=args.hand_relative,
        )
        final = train(list(args.dataset), args.out, settings, args.cache_dir)
    except (ValueError, DatasetError, FileNotFoundError) as error:
        raise SystemExit(f"error: {error}") from None
    if args.json:
        print(json.dumps(final.report, indent=2))
    else:
        for name, row in final.report["objects"].items():
            print(
                f"{name:14s} held-out {row['position_rmse_cm']:.2f} cm "
                f"(median {row['position_median_cm']:.2f}; mean pose {row['spread_rmse_cm']:.2f}), "
                f"yaw {row['yaw_rmse_deg']:.1f} deg"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
