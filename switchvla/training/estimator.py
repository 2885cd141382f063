"""Object poses read off the camera images: the perception half of a camera policy.

Given every object's pose, the state-observation policy meets the switching targets; the
end-to-end camera policies, at the same budget and the same error on the demonstrations, still
close 2 cm off the small objects (docs/experiments/13-state-observation-diagnostic.md). This
module trains what they lack on its own: a `PoseEstimator` (per camera,
`keypoints.KeypointEncoder`'s spatial-softmax keypoints; with the joints, a 3-layer MLP to every
object's 7-D pose) on every frame of the demonstrations, supervised by the poses the simulator
recorded, as the policy's object-position head is. At run time `runtime.estimated_poses` puts
its estimates in place of the observation's poses before a state-observation policy sees them,
so the pair reads only images, joints and language; the simulator's poses are never passed on.

    python -m switchvla.training.estimator train --dataset D [D ...] --out DIR
    python -m switchvla.training.estimator score DIR/pose_estimator.safetensors --dataset D [D ...]
    python -m switchvla.training.estimator attach DIR/pose_estimator.safetensors STATE_POLICY DEST

`train` resumes from `DIR/estimator_last.pt`; `score` reports a trained estimator's held-out
error on datasets (split as its training split them; rollouts score the closed-loop error);
`attach` copies a state policy's checkpoint folder to DEST with the estimator beside it,
which `load_policy` then wraps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from robots.transforms import quaternion_yaw, wrap_angle
from switchvla import cli
from switchvla.data.union import DatasetUnion
from switchvla.errors import ConfigError
from switchvla.io_utils import write_json
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    ESTIMATOR_FILE,
    RESUME_FILE,
    EstimatorCheckpoint,
)
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.policies.pose_estimator.hand_frames import HandFrames, wrist_arm_name
from switchvla.policies.pose_estimator.modeling_pose_estimator import RELATIVE_SCALE, PoseEstimator
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader, unit_quaternions
from switchvla.policies.switchvla.configuration_switchvla import CAMERAS
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM
from switchvla.training.estimator_card import attach, train_command
from switchvla.training.estimator_settings import APPROACH_M, RESTING_M, EstimatorTraining
from switchvla.training.frame_cache import open_frame_caches
from switchvla.training.schedule import cosine_decay
from switchvla.training.splits import split_episodes

#: Floors of the target stds, per pose entry: a plate that never tilts must not turn a
#: 0.1 degree wobble into a unit of loss (positions in m, quaternion components).
POSITION_STD_FLOOR, QUATERNION_STD_FLOOR = 5e-3, 5e-2


# --- training ---------------------------------------------------------------------------------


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
        saved = EstimatorCheckpoint.load_resume(resume)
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
        "robot": data.union.spec.robot,  # None: the datasets record no robot identity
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
            checkpoint(done, report, with_training=True).save_resume(resume)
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


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.training.estimator",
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
        help="pose_estimator.safetensors to start from (its weights and normalisation): "
        "fine-tuning",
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
    fit.add_argument("--threads", type=cli.integer(1), default=2, help="torch threads")
    fit.add_argument("--json", action="store_true", help="print the final report as JSON")
    rate = commands.add_parser(
        "score", help="an estimator's held-out report on datasets (near-hand rows included)"
    )
    rate.add_argument("estimator", type=Path, help="pose_estimator.safetensors (or its folder)")
    rate.add_argument("--dataset", nargs="+", required=True, help="the datasets it trained on")
    rate.add_argument("--cache-dir", type=Path, required=True, help="decoded-frame cache")
    rate.add_argument("--threads", type=cli.integer(1), default=2, help="torch threads")
    join = commands.add_parser("attach", help="a state policy + an estimator -> a camera policy")
    join.add_argument("estimator", type=Path, help="pose_estimator.safetensors of `train`")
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
    except (ValueError, FileNotFoundError) as error:  # DatasetError is a UserError already
        raise ConfigError(str(error)) from error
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
