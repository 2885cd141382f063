"""`python -m experiments.hand_follow --scene S --estimator EST --dataset D`

Does a pose estimator read a resting object's position off the hand? In the demonstrations
the hand is over the object whenever it is close to it, so an estimator that also reads the
joints can learn "the object is where the hand is" for the frames before a grasp. Closed loop,
that closes the hand wherever it is: a hand 3 cm off pulls the estimate towards itself and the
policy, seeing the object under the hand, grasps air.

The probe takes demonstration frames in which the acting arm's TCP is within `--radius` of
its task's resting target (before the target first moves), moves that arm's first joint by
`--turn` rad in the joints given to the estimator only (the images stay the recorded ones),
and reports how far the target's horizontal estimate follows the TCP's horizontal shift: 0
reads the object off the images, 1 copies the hand. Also the estimate's horizontal error on
those frames by the TCP's distance to the target; and the same for the yaw: that arm's last
(wrist) joint turned by `--wrist-turn` rad in the estimator's input, how far the target's yaw
estimate follows the TCP's yaw (a box's grasp is aligned to that yaw), and the yaw error.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from robots.pinocchio_model import RobotKinematics
from robots.transforms import quaternion_yaw, wrap_angle
from switchvla.config import AppConfig, load_config
from switchvla.data.errors import DatasetError
from switchvla.data.union import DatasetUnion
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import EstimatorCheckpoint
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM
from switchvla.training.frame_cache import open_frame_caches


@dataclass(frozen=True)
class FollowSettings:
    radius: float = 0.08  # m, TCP to the resting target, horizontally
    turn: float = 0.05  # rad added to the acting arm's first joint
    wrist_turn: float = 0.1  # rad added to the acting arm's last joint
    episode_stride: int = 3  # every k-th episode
    frame_stride: int = 2  # every k-th frame of it
    bands: tuple[float, ...] = (0.02, 0.04, 0.08)  # m, upper edges of the distance bands


class HandFollowProbe:
    def __init__(self, config: AppConfig, reader: PoseReader, settings: FollowSettings) -> None:
        self.config, self.reader, self.settings = config, reader, settings
        scene = config.scene
        self.kinematics = RobotKinematics(config.robot, scene.world_from_table, scene.obstacles())
        self.task_names = {task.instruction: task.name for task in config.tasks}

    def tcp(self, joints: np.ndarray, arm: int) -> np.ndarray:
        return self.kinematics.tcp_pose(np.asarray(joints, dtype=float), arm)[:3, 3]

    def tcp_yaw(self, joints: np.ndarray, arm: int) -> float:
        rotation = self.kinematics.tcp_pose(np.asarray(joints, dtype=float), arm)[:3, :3]
        return float(np.arctan2(rotation[1, 0], rotation[0, 0]))

    def _frames(self, union: DatasetUnion) -> list[tuple[int, int, int, float]]:
        """(frame, object index, arm index, TCP distance) of resting targets near the TCP."""
        s = self.settings
        names = list(self.reader.config.object_names)
        poses = union.arrays.object_poses.reshape(union.num_frames, -1, POSE_DIM)
        tasks = {task.name: task for task in self.config.tasks}
        chosen = []
        for episode in union.episodes[:: s.episode_stride]:
            task = tasks.get(self.task_names.get(union.tasks[episode.task_index], ""))
            if task is None or task.kind == "slide_open" or task.target not in names:
                continue
            k, arm = names.index(task.target), self.config.robot.arm_index(task.arm)
            start = poses[episode.from_index, k, :3]
            for t in range(episode.from_index, episode.to_index, s.frame_stride):
                if np.linalg.norm(poses[t, k, :3] - start) > 0.005:
                    break  # the target moved: the grasp has begun
                tcp = self.tcp(union.arrays.state[t], arm)
                distance = float(np.linalg.norm((tcp - start)[:2]))
                if distance < s.radius:
                    chosen.append((t, k, arm, distance))
        return chosen

    def run(self, union: DatasetUnion, frames: Any) -> dict[str, Any]:
        chosen = self._frames(union)
        if not chosen:
            raise ValueError(
                f"no frame has a resting target within {self.settings.radius} m of the TCP"
            )
        index = np.array([c[0] for c in chosen])
        joints = union.arrays.state[index].astype(np.float32)
        images = np.asarray(frames[index])
        turned, wrist = joints.copy(), joints.copy()
        for row, (_, _, arm, _) in enumerate(chosen):
            joint_range = self.config.robot.arm_slice(arm)
            turned[row, joint_range.start] += self.settings.turn
            wrist[row, joint_range.stop - 1] += self.settings.wrist_turn
        estimate = self.reader.estimate(images, joints)
        moved = self.reader.estimate(images, turned)
        twisted = self.reader.estimate(images, wrist)
        follow, shifts, errors, hand_turns = [], [], [], []
        truth = union.arrays.object_poses.reshape(union.num_frames, -1, POSE_DIM)
        for row, (t, k, arm, _) in enumerate(chosen):
            shift = (self.tcp(turned[row], arm) - self.tcp(joints[row], arm))[:2]
            estimate_shift = moved[row, k, :2] - estimate[row, k, :2]
            follow.append(float(estimate_shift @ shift / max(shift @ shift, 1e-12)))
            shifts.append(float(np.linalg.norm(shift)))
            errors.append(float(np.linalg.norm(estimate[row, k, :2] - truth[t, k, :2])))
            hand_turns.append(self.tcp_yaw(wrist[row], arm) - self.tcp_yaw(joints[row], arm))
        # The target's yaw: estimated, estimated with the wrist turned, and true.
        rows, targets = np.arange(len(chosen)), np.array([c[1] for c in chosen])
        estimate_yaw = quaternion_yaw(estimate[rows, targets, 3:])
        twisted_yaw = quaternion_yaw(twisted[rows, targets, 3:])
        true_yaw = quaternion_yaw(truth[index, targets, 3:])
        hand_turn = wrap_angle(hand_turns)
        estimate_turn = wrap_angle(twisted_yaw - estimate_yaw)
        turned_hand = np.abs(hand_turn) > 1e-6
        yaw_follow = np.where(turned_hand, estimate_turn / np.where(turned_hand, hand_turn, 1), 0)
        yaw_errors = np.abs(wrap_angle(estimate_yaw - true_yaw))
        distance = np.array([c[3] for c in chosen])
        errors_cm = np.array(errors) * 100.0
        bands, low = {}, 0.0
        for high in self.settings.bands:
            inside = (distance >= low) & (distance < high)
            if inside.any():
                bands[f"{low * 100:.0f}-{high * 100:.0f} cm"] = {
                    "frames": int(inside.sum()),
                    "error_median_cm": float(np.median(errors_cm[inside])),
                    "error_p90_cm": float(np.percentile(errors_cm[inside], 90)),
                }
            low = high
        return {
            "frames": len(chosen),
            "tcp_shift_median_cm": float(np.median(shifts) * 100.0),
            "follow_median": float(np.median(follow)),
            "follow_p25": float(np.percentile(follow, 25)),
            "follow_p75": float(np.percentile(follow, 75)),
            "horizontal_error_by_tcp_distance": bands,
            "yaw_follow_median": float(np.median(yaw_follow)),
            "yaw_follow_p25": float(np.percentile(yaw_follow, 25)),
            "yaw_follow_p75": float(np.percentile(yaw_follow, 75)),
            "yaw_error_median_deg": float(np.degrees(np.median(yaw_errors))),
            "yaw_error_p90_deg": float(np.degrees(np.percentile(yaw_errors, 90))),
        }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.hand_follow",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    defaults = FollowSettings()
    parser.add_argument("--scene", required=True, help="workstation1 or workstation2")
    parser.add_argument("--estimator", type=Path, required=True, help="pose_estimator.safetensors")
    parser.add_argument("--dataset", nargs="+", required=True, help="datasets to probe")
    parser.add_argument("--cache-dir", type=Path, required=True, help="decoded-frame cache")
    parser.add_argument("--radius", type=float, default=defaults.radius)
    parser.add_argument("--turn", type=float, default=defaults.turn)
    parser.add_argument("--wrist-turn", type=float, default=defaults.wrist_turn)
    parser.add_argument("--episode-stride", type=int, default=defaults.episode_stride)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.radius <= 0 or args.turn == 0 or args.wrist_turn == 0 or args.episode_stride < 1:
        parser.error(
            "--radius must be > 0, --turn and --wrist-turn non-zero, --episode-stride >= 1"
        )
    torch.set_num_threads(1)
    try:
        config = load_config([f"scene={args.scene}"])
        reader = PoseReader(EstimatorCheckpoint.load(args.estimator))
        union = DatasetUnion.open(args.dataset)
        size = reader.config.image_size
        frames = open_frame_caches(union.readers, list(reader.config.cameras), size, args.cache_dir)
        settings = FollowSettings(
            radius=args.radius,
            turn=args.turn,
            wrist_turn=args.wrist_turn,
            episode_stride=args.episode_stride,
        )
        report = HandFollowProbe(config, reader, settings).run(union, frames)
    except (ValueError, DatasetError, FileNotFoundError) as error:
        raise SystemExit(f"error: {error}") from None
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"{report['frames']} frames: TCP moved {report['tcp_shift_median_cm']:.1f} cm, the "
            f"estimate followed {report['follow_median']:.2f} of it (median; p25 "
            f"{report['follow_p25']:.2f}, p75 {report['follow_p75']:.2f})"
        )
        print(
            f"wrist turned: the yaw estimate followed {report['yaw_follow_median']:.2f} of the "
            f"TCP's yaw (median; p25 {report['yaw_follow_p25']:.2f}, p75 "
            f"{report['yaw_follow_p75']:.2f}); yaw error median "
            f"{report['yaw_error_median_deg']:.1f} deg, p90 {report['yaw_error_p90_deg']:.1f} deg"
        )
        for band, row in report["horizontal_error_by_tcp_distance"].items():
            print(
                f"TCP {band} from the target: {row['frames']} frames, horizontal error median "
                f"{row['error_median_cm']:.2f} cm, p90 {row['error_p90_cm']:.2f} cm"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
