"""`python -m experiments.probe --scene workstation1 --policy P --dataset D`

Open-loop precision near the grasp. At frames shortly before each demonstration's first
contact, the policy predicts a chunk from the recorded observation; the probe compares the
acting arm's TCP at chunk action `--ahead` with the demonstration's, under the task's own
instruction and under each other task's of the same arm. A closed-loop miss then reads as
imprecision (a large own-instruction error) or as blurred tasks (the other instruction's
prediction close to the demonstration), without running the simulator. `follow_x` /
`follow_y` say how far the predicted TCP moves with the demonstrated one across the episodes
(the object's placement): 1 follows the object, 0 goes to one place wherever it lies.

Close to contact the recorded arm is already where the object is, so a policy that reads only
its joints and carries on scores well there. Where the policy aims from the images alone
shows at frames early in the approach, and the chunk's last action:
`--before 55 40 --ahead 49`.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from robots.pinocchio_model import RobotKinematics
from switchvla.config import AppConfig, load_config
from switchvla.data.episode import EpisodeRecord
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.runtime.additions import ComposedPolicy
from switchvla.sim.observation import Observation
from switchvla.tasks.spec import TaskSpec
from switchvla.training.splits import split_episodes

#: Which demonstrations to probe: all, or one side of the trainer's split (`split_episodes`).
SPLITS = ("all", "training", "held-out")


@dataclass(frozen=True)
class ProbeSettings:
    episodes_per_task: int = 6
    before: tuple[int, ...] = (30, 15, 5)  # frames before the first contact
    ahead: int = 12  # chunk action compared (0.8 s at 15 Hz)
    seed: int = 0  # flow noise, the same for every prediction
    split: str = "all"
    holdout_fraction: float = 0.2  # the trainer's defaults (configs/train/default.yaml)
    split_seed: int = 0


def frame_observation(episode: EpisodeRecord, t: int) -> Observation:
    """What the policy saw at frame `t` of a recorded episode."""
    return Observation(
        step=t,
        time_s=t / episode.fps,
        images={name: frames[t] for name, frames in episode.images.items()},
        joint_positions=episode.state[t].astype(float),
        object_poses={name: poses[t].astype(float) for name, poses in episode.object_poses.items()},
        articulations={},
        gripper_contacts={},
    )


def predicted_action(
    policy: ComposedPolicy, obs: Observation, instruction: str, ahead: int, seed: int
) -> np.ndarray:
    """Chunk action `ahead` for `instruction` as the current and previous one, c_pre 0."""
    policy.reset()
    learned = policy.policy
    learned.l_pre = learned.l_cur = instruction
    learned.generator = torch.Generator(device=learned.device).manual_seed(seed)
    seen, _ = policy.observed(obs)
    actions = learned.predict(learned.observation_inputs(seen)).actions
    return actions[min(ahead, len(actions) - 1)]


class TcpProbe:
    """Open-loop TCP errors of one policy on one dataset's demonstrations."""

    def __init__(self, policy: ComposedPolicy, config: AppConfig, settings: ProbeSettings):
        self.policy, self.config, self.settings = policy, config, settings
        scene = config.scene
        self.kinematics = RobotKinematics(config.robot, scene.world_from_table, scene.obstacles())

    def tcp(self, command: np.ndarray, arm: int) -> np.ndarray:
        return self.kinematics.tcp_pose(np.asarray(command, dtype=float), arm)[:3, 3]

    def _rivals(self, task: TaskSpec) -> list[TaskSpec]:
        return [t for t in self.config.tasks if t.arm == task.arm and t.name != task.name]

    def run(self, reader: DatasetReader) -> dict[str, dict[str, dict[str, float]]]:
        """task -> "frames_before_N" -> median metres: "own" (TCP error under the task's own
        instruction), "own_xy" (its horizontal part: a late or early descent shows in z only)
        and "under <task>" (under a rival's), over the episodes probed; and "follow_x",
        "follow_y" (`follow_slope`, unitless) where the demonstrations spread along the axis."""
        s = self.settings
        errors: dict[str, dict[int, dict[str, list[float]]]] = {}
        points: dict[tuple[str, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        tasks = {t.name: t for t in self.config.tasks}
        pool = reader.episodes
        if s.split != "all":
            train, held = split_episodes(
                [e.task_index for e in pool], s.holdout_fraction, s.split_seed
            )
            keep = set(train if s.split == "training" else held)
            pool = [e for k, e in enumerate(pool) if k in keep]
        chosen = [
            info
            for name in tasks
            for info in [e for e in pool if e.task == name][: s.episodes_per_task]
        ]
        for info in tqdm(chosen, desc="probe", unit="episode"):
            task = tasks[info.task]
            arm = self.config.robot.arm_index(task.arm)
            episode = reader.load_episode(info.index)
            contact = np.flatnonzero(episode.contact_state > 0)
            if not len(contact):
                continue  # nothing grasped (cannot happen for a successful demonstration)
            for back in s.before:
                t = int(contact[0]) - back
                if t < 0:
                    continue
                obs = frame_observation(episode, t)
                demo = self.tcp(episode.action[min(t + s.ahead, len(episode.action) - 1)], arm)
                row = errors.setdefault(task.name, {}).setdefault(back, {})
                for rival in [task, *self._rivals(task)]:
                    action = predicted_action(self.policy, obs, rival.instruction, s.ahead, s.seed)
                    key = "own" if rival is task else f"under {rival.name}"
                    predicted = self.tcp(action, arm)
                    error = predicted - demo
                    row.setdefault(key, []).append(float(np.linalg.norm(error)))
                    if rival is task:  # across the table: what a grasp needs; z is timing too
                        row.setdefault("own_xy", []).append(float(np.linalg.norm(error[:2])))
                        points.setdefault((task.name, back), []).append((demo, predicted))
        return {
            task: {
                f"frames_before_{back}": {
                    **{key: float(np.median(v)) for key, v in row.items()},
                    **follow_slopes(points[(task, back)]),
                }
                for back, row in sorted(by_back.items(), reverse=True)
            }
            for task, by_back in errors.items()
        }


#: Demonstrations closer together than this along an axis say nothing about following it.
MIN_SPREAD_M = 0.005


def follow_slope(demonstrated: np.ndarray, predicted: np.ndarray) -> float:
    """Least-squares slope of the predicted positions on the demonstrated ones (both about
    the demonstrations' mean): 1 when the prediction moves with the object, 0 when it goes to
    the same place wherever the object is (a regression to the mean position)."""
    centred = demonstrated - demonstrated.mean()
    return float(centred @ (predicted - demonstrated.mean()) / (centred @ centred))


def follow_slopes(points: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """`follow_x`, `follow_y` of the (demonstrated, predicted) TCP positions of a task."""
    if len(points) < 3:
        return {}
    demonstrated = np.array([d for d, _ in points])
    predicted = np.array([p for _, p in points])
    return {
        f"follow_{axis}": follow_slope(demonstrated[:, k], predicted[:, k])
        for k, axis in enumerate("xy")
        if demonstrated[:, k].std() >= MIN_SPREAD_M
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.probe",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--policy", required=True, help="checkpoint file or folder")
    parser.add_argument("--dataset", required=True, help="a dataset written by switchvla.collect")
    parser.add_argument("--episodes-per-task", type=int, default=ProbeSettings.episodes_per_task)
    parser.add_argument("--before", type=int, nargs="+", default=list(ProbeSettings.before))
    parser.add_argument("--ahead", type=int, default=ProbeSettings.ahead)
    parser.add_argument(
        "--split",
        choices=SPLITS,
        default="all",
        help="probe only the trainer's training or held-out episodes (its default split: "
        "--holdout-fraction 0.2, --split-seed 0)",
    )
    parser.add_argument("--holdout-fraction", type=float, default=ProbeSettings.holdout_fraction)
    parser.add_argument("--split-seed", type=int, default=ProbeSettings.split_seed)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    if args.episodes_per_task < 1:
        parser.error(f"--episodes-per-task must be >= 1, got {args.episodes_per_task}")
    if args.split != "all" and not 0.0 < args.holdout_fraction < 1.0:
        parser.error(f"--holdout-fraction must lie in (0, 1), got {args.holdout_fraction}")
    if args.ahead < 0 or min(args.before) < 0:
        parser.error("--ahead and --before must be >= 0")
    from switchvla.policies.loading import camera_overrides, load_policy

    config = load_config([f"scene={args.scene}", *camera_overrides(args.policy, scene=args.scene)])
    policy = load_policy(args.policy, config, device="cpu")
    settings = ProbeSettings(
        args.episodes_per_task,
        tuple(args.before),
        args.ahead,
        split=args.split,
        holdout_fraction=args.holdout_fraction,
        split_seed=args.split_seed,
    )
    result = TcpProbe(policy, config, settings).run(DatasetReader(args.dataset))
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    for task, by_back in result.items():
        for frames, row in by_back.items():
            cells = ", ".join(
                f"{key} {value:.2f}" if key.startswith("follow_") else f"{key} {value * 100:.1f} cm"
                for key, value in row.items()
            )
            print(f"{task:20s} {frames:18s} TCP error at +{args.ahead}: {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
