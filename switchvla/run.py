"""`python -m switchvla.run --scene workstation1`: the main job.

Runs a scene at 15 Hz through a scripted joint-space motion of both arms, records the three
cameras side by side to an MP4 and writes a JSON summary into the output folder it prints.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np

from switchvla.config import group_choices, load_config
from switchvla.io_utils import write_json


def scripted_motion(home: np.ndarray, robot, step: int, total: int) -> np.ndarray:
    """Both arms reach forward and down, sweep sideways and come back, grippers closing and
    opening: a smooth joint-space demonstration of the whole chain."""
    s = 0.5 - 0.5 * np.cos(2 * np.pi * step / total)  # 0 -> 1 -> 0, at rest at both ends
    target = home.copy()
    for arm_index in range(robot.n_arms):
        joints = robot.arm_slice(arm_index)
        sign = 1.0 if arm_index % 2 == 0 else -1.0
        target[joints.start + 0] += sign * 0.5 * np.sin(np.pi * s)
        target[joints.start + 1] += 0.7 * s
        target[joints.start + 3] += 0.6 * s
        target[joints.start + 5] -= 0.2 * s
        target[robot.gripper_index(arm_index)] = robot.command_upper[
            robot.gripper_index(arm_index)
        ] * (1.0 - s)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m switchvla.run", description=__doc__)
    scenes = group_choices("scene")
    parser.add_argument("--scene", default="workstation1", help=f"one of {scenes}")
    parser.add_argument("--seconds", type=float, default=6.0, help="length of the run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: new)")
    parser.add_argument("overrides", nargs="*", help="hydra overrides, e.g. sim.image_height=224")
    args = parser.parse_args(argv)
    if args.scene not in scenes:
        parser.error(f"unknown scene {args.scene!r}; valid: {scenes}")

    from switchvla.sim.env import WorkstationEnv
    from switchvla.sim.video import VideoRecorder, tile

    config = load_config([f"scene={args.scene}", *args.overrides])
    out = args.out or Path(config.output_dir) / f"run-{args.scene}-{datetime.now():%Y%m%d-%H%M%S}"
    out.mkdir(parents=True, exist_ok=True)
    env = WorkstationEnv.from_config(config)
    obs = env.reset(args.seed)
    video = VideoRecorder(fps=env.sim.control_hz)
    video.add(tile(obs.images, env.camera_names))
    total = int(round(args.seconds * env.sim.control_hz))
    started = time.perf_counter()
    interventions = 0
    for step in range(total):
        obs = env.step(scripted_motion(env.robot.home_command, env.robot, step, total))
        report = env.last_filter_report
        interventions += int(bool(report is not None and getattr(report, "active", None)))
        video.add(tile(obs.images, env.camera_names))
    wall = time.perf_counter() - started
    video_path = video.save(out / "cameras.mp4")
    summary = {
        "scene": args.scene,
        "seed": args.seed,
        "steps": total,
        "sim_time_s": obs.time_s,
        "wall_time_s": wall,
        "real_time_factor": obs.time_s / wall,
        "cameras": list(env.camera_names),
        "video": str(video_path),
        "safety_filter": env.safety_filter is not None,
        "filter_interventions": interventions,
        "robot_contacts": len(env.robot_contacts()),
        "mujoco_warnings": env.warnings(),
        "final_joint_positions": obs.joint_positions,
        "object_poses": obs.object_poses,
    }
    write_json(out / "summary.json", summary)
    env.close()
    print(f"wrote {video_path} and {out / 'summary.json'}")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
