"""The project's half of `make interop`: read back what LeRobot edited, then resume it.

Compares every kept episode of LeRobot's edit with the dataset the project collected (rows
and decoded frames), compares the frames LeRobot decoded with the project's own decode, and
resumes a collection into the edited dataset: without `--seed-base` it must refuse (LeRobot
dropped the seeds), with one it records the missing episode and the dataset reads whole.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.union import DatasetUnion

#: Largest grey-level difference between two decoders of the same H.264 frame (YUV -> RGB
#: rounding); LeRobot's re-encode of a segment may add a little more.
DECODE_TOLERANCE = 3
REENCODE_TOLERANCE = 12


def step(message: str) -> None:
    print(f"[project] {message}", flush=True)


def compare(original: DatasetReader, edited: DatasetReader, deleted: set[int]) -> None:
    kept = [i for i in range(original.num_episodes) if i not in deleted]
    if edited.num_episodes != len(kept):
        raise SystemExit(f"edited dataset has {edited.num_episodes} episodes, expected {len(kept)}")
    worst = 0
    for new, old in enumerate(kept):
        a, b = original.load_episode(old), edited.load_episode(new)
        for name in ("state", "action", "contact_state", "gripper_contact"):
            if not np.array_equal(getattr(a, name), getattr(b, name)):
                raise SystemExit(f"episode {old} -> {new}: column {name} differs")
        for camera in original.spec.cameras:
            diff = np.abs(a.images[camera].astype(int) - b.images[camera].astype(int)).max()
            worst = max(worst, int(diff))
    if worst > REENCODE_TOLERANCE:
        raise SystemExit(f"edited videos differ from the originals by up to {worst} levels")
    step(f"read back {edited.num_episodes} episodes: rows identical, frames within {worst}")


def compare_decoders(original: DatasetReader, frames_path: Path) -> None:
    saved = np.load(frames_path)
    episode, frame = int(saved["episode"]), int(saved["frame"])
    index = int(original.episode_bounds[episode][0]) + frame
    if not np.array_equal(original.arrays.state[index], saved["state"]):
        raise SystemExit(f"frame {index}: LeRobot's observation.state differs from the project's")
    if int(original.arrays.task_index[index]) != int(saved["task_index"]):
        raise SystemExit(f"frame {index}: LeRobot's task_index differs from the project's")
    worst = 0
    for camera in original.spec.cameras:
        ours = original.video(episode, camera)[frame].astype(int)
        worst = max(worst, int(np.abs(ours - saved[f"observation.images.{camera}"]).max()))
    if worst > DECODE_TOLERANCE:
        raise SystemExit(f"LeRobot's decode differs from the project's by {worst} levels")
    step(f"LeRobot's decoded frames match the project's within {worst} levels")


def resume(edited: Path, scene: str, episodes_per_task: int) -> None:
    base = [sys.executable, "-m", "switchvla.collect", "--scene", scene, "--out", str(edited)]
    base += ["--episodes-per-task", str(episodes_per_task), "--workers", "1"]
    refused = subprocess.run(base, capture_output=True, text=True)
    if refused.returncode != 2 or "--seed-base" not in refused.stderr:
        raise SystemExit(f"resume without --seed-base: exit {refused.returncode}, expected 2")
    step(f"resume without --seed-base refused: {refused.stderr.strip().splitlines()[-1]}")
    subprocess.run([*base, "--seed-base", "1000"], check=True)
    reader = DatasetUnion.open(edited)
    step(f"resumed: {reader.num_episodes} episodes, {reader.num_frames} frames, training reads it")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("collected", type=Path)
    parser.add_argument("work", type=Path, help="lerobot_side.py's work folder")
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--episodes-per-task", type=int, default=1)
    args = parser.parse_args()
    original = DatasetReader(args.collected)
    edited = DatasetReader(args.work / "edited")
    compare(original, edited, deleted={1})
    compare_decoders(original, args.work / "lerobot_frames.npz")
    resume(args.work / "edited", args.scene, args.episodes_per_task)


if __name__ == "__main__":
    main()
