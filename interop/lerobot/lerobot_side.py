"""The LeRobot half of `make interop` (run with LeRobot 0.6.1's own environment).

Opens a dataset the project collected with `LeRobotDataset`, draws DataLoader batches with
action chunks (`delta_timestamps`), trains a few ACT steps on it with `lerobot-train`, and
deletes one episode with LeRobot's own editing tool, for the project to read back. Frames it
decoded are saved so the project can compare them with its own decode.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.dataset_tools import delete_episodes
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.video_utils import get_video_info

VIDEO_BACKEND = "pyav"  # torchcodec needs FFmpeg's shared libraries, which not every host has
ACT_STEPS = 3


def step(message: str) -> None:
    print(f"[lerobot] {message}", flush=True)


def open_and_batch(root: Path, out: Path) -> LeRobotDataset:
    dataset = LeRobotDataset("local/interop", root=root, video_backend=VIDEO_BACKEND)
    step(
        f"LeRobotDataset: {dataset.num_episodes} episodes, {dataset.num_frames} frames, "
        f"{len(dataset.meta.tasks)} tasks, cameras {dataset.meta.video_keys}"
    )
    chunk = {"action": [k / dataset.fps for k in range(10)]}
    chunked = LeRobotDataset(
        "local/interop", root=root, delta_timestamps=chunk, video_backend=VIDEO_BACKEND
    )
    loader = torch.utils.data.DataLoader(chunked, batch_size=4, shuffle=True, num_workers=0)
    batch = next(iter(loader))
    step(f"DataLoader batch: action {tuple(batch['action'].shape)}, task {batch['task'][0]!r}")
    episode = 1
    first = int(dataset.meta.episodes[episode]["dataset_from_index"])
    frames = {
        key: (dataset[first + 3][key].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        for key in dataset.meta.video_keys
    }
    row = dataset.hf_dataset[first + 3]
    np.savez(
        out / "lerobot_frames.npz",
        episode=episode,
        frame=3,
        state=row["observation.state"].numpy(),
        task_index=int(row["task_index"]),
        **frames,
    )
    video = root / dataset.meta.get_video_file_path(episode, dataset.meta.video_keys[0])
    info = get_video_info(video)
    step(f"video {video.name}: codec {info['video.codec']}, {info['video.fps']} fps")
    return dataset


def train_act(root: Path, out: Path) -> None:
    started = time.perf_counter()
    command = [
        str(Path(sys.executable).with_name("lerobot-train")),
        "--dataset.repo_id=local/interop",
        f"--dataset.root={root}",
        f"--dataset.video_backend={VIDEO_BACKEND}",
        "--policy.type=act",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null",  # no model hub here: random init
        f"--steps={ACT_STEPS}",
        "--batch_size=2",
        "--num_workers=0",
        "--log_freq=1",
        f"--save_freq={ACT_STEPS}",
        "--wandb.enable=false",
        f"--output_dir={out / 'act'}",
    ]
    result = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    losses = re.findall(r" loss:([0-9.]+)", result.stdout)
    if result.returncode != 0 or len(losses) != ACT_STEPS:
        sys.stderr.write(result.stdout[-4000:])
        raise SystemExit(f"lerobot-train exited {result.returncode} after {len(losses)} steps")
    step(
        f"lerobot-train ACT: {ACT_STEPS} steps, loss {' -> '.join(losses)}, "
        f"{time.perf_counter() - started:.0f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a dataset the project collected")
    parser.add_argument("out", type=Path, help="work folder: the edited dataset goes to out/edited")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    dataset = open_and_batch(args.dataset, args.out)
    train_act(args.dataset, args.out)
    edited = args.out / "edited"
    delete_episodes(dataset, [1], output_dir=edited, repo_id="local/interop-edited")
    step(f"delete_episodes([1]) -> {edited}")
    json.dump({"deleted": [1]}, (args.out / "lerobot_side.json").open("w"))


if __name__ == "__main__":
    main()
