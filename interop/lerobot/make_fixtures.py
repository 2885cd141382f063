"""Write the LeRobot-made test fixtures: run with LeRobot 0.6.1 (`make interop-fixtures`).

Three tiny datasets that real LeRobot wrote, committed under `tests/data/fixtures/lerobot-0.6.1/`
so the tests read them without installing LeRobot:

- `plain`: `LeRobotDataset.create` + `add_frame` + `save_episode` + `finalize`, four episodes
  packed into one data file and one AV1 video per camera (LeRobot's defaults);
- `deleted`: an h264 dataset of four episodes after `delete_episodes([1])`: rows and video
  segments moved, the remaining episodes renumbered;
- `merged`: `merge_datasets` of `plain` and a second AV1 dataset with other tasks;
- `project-deleted` (with `--project-dataset DIR`, a dataset `project_dataset.py` wrote):
  the project's own layout after LeRobot's `delete_episodes([1])`, which drops
  `meta/switchvla.json` and repacks it: the dataset the writer must reopen and resume.

Every value is a function of (source, episode seed, frame) written in `manifest.json`, so a
test recomputes what each frame must hold: `state[j] = seed + 0.01 t + 0.001 j`,
`action = state + 0.5`, and each camera's image a uniform grey of `image_level(...)`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from lerobot.configs.video import RGBEncoderConfig
from lerobot.datasets.dataset_tools import delete_episodes, merge_datasets
from lerobot.datasets.lerobot_dataset import LeRobotDataset

FPS = 15
IMAGE = (64, 64, 3)  # SVT-AV1 refuses frames under 64 pixels a side
CAMERAS = ("top", "left_wrist")
JOINTS = [f"{arm}_panda_joint{i}" for arm in ("left", "right") for i in range(1, 8)] + [
    "left_gripper",
    "right_gripper",
]
TASKS_A = ("pick up the lemon and place it on the plate", "open the cabinet")
TASKS_B = ("push the plate forward", "put the tissue in the box")


def image_level(seed: int, frame: int, camera_index: int) -> int:
    """The grey level of a frame: steps of 30 between seeds (mod 7), 2 between frames."""
    return 40 + 30 * (seed % 7) + 2 * frame + 10 * camera_index


def features() -> dict:
    image = {"dtype": "video", "shape": IMAGE, "names": ["height", "width", "channels"]}
    vector = {"dtype": "float32", "shape": (len(JOINTS),), "names": JOINTS}
    return {
        "observation.state": vector,
        "action": dict(vector),
        **{f"observation.images.{c}": dict(image) for c in CAMERAS},
    }


def record(root: Path, episodes: list[tuple[int, str, int]], vcodec: str) -> LeRobotDataset:
    """A dataset of (seed, task, length) episodes, written the way a LeRobot user records."""
    dataset = LeRobotDataset.create(
        repo_id=f"switchvla/{root.name}",
        fps=FPS,
        features=features(),
        root=root,
        robot_type="dual_panda",
        rgb_encoder=RGBEncoderConfig(vcodec=vcodec),
    )
    for seed, task, length in episodes:
        for t in range(length):
            state = seed + 0.01 * t + 0.001 * np.arange(len(JOINTS), dtype=np.float32)
            frame = {
                "observation.state": state.astype(np.float32),
                "action": (state + 0.5).astype(np.float32),
                "task": task,
            }
            for k, camera in enumerate(CAMERAS):
                level = image_level(seed, t, k)
                frame[f"observation.images.{camera}"] = np.full(IMAGE, level, np.uint8)
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return LeRobotDataset(f"switchvla/{root.name}", root=root)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("tests/data/fixtures/lerobot-0.6.1"))
    parser.add_argument(
        "--project-dataset", type=Path, help="a dataset project_dataset.py wrote, to edit too"
    )
    args = parser.parse_args()
    work = args.out.parent / (args.out.name + ".work")
    shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(args.out, ignore_errors=True)

    source_a = [(0, TASKS_A[0], 9), (1, TASKS_A[1], 7), (2, TASKS_A[0], 8), (3, TASKS_A[1], 6)]
    source_b = [(5, TASKS_B[0], 7), (6, TASKS_B[1], 9)]
    source_h = [(10, TASKS_A[1], 6), (11, TASKS_A[0], 8), (12, TASKS_B[0], 7), (13, TASKS_A[0], 5)]

    plain = record(args.out / "plain", source_a, "libsvtav1")
    other = record(work / "other", source_b, "libsvtav1")
    h264 = record(work / "h264", source_h, "h264")
    delete_episodes(h264, [1], output_dir=args.out / "deleted", repo_id="switchvla/deleted")
    merge_datasets([plain, other], "switchvla/merged", output_dir=args.out / "merged")
    if args.project_dataset is not None:
        project = LeRobotDataset("switchvla/project", root=args.project_dataset)
        delete_episodes(project, [1], args.out / "project-deleted", "switchvla/project-deleted")
    shutil.rmtree(work)

    manifest = {
        "lerobot": __import__("lerobot").__version__,
        "state": "seed + 0.01 * frame + 0.001 * joint; action = state + 0.5",
        "image_size": list(IMAGE),
        "cameras": list(CAMERAS),
        "codec": {"plain": "av1", "deleted": "h264", "merged": "av1"},
        "episodes": {
            "plain": source_a,
            "deleted": [e for i, e in enumerate(source_h) if i != 1],
            "merged": source_a + source_b,
        },
    }
    (args.out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    size = sum(p.stat().st_size for p in args.out.rglob("*") if p.is_file())
    print(f"wrote {args.out} ({size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
