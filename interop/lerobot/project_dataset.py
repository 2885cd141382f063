"""Write a tiny project dataset for LeRobot to edit (run with the project's environment).

Four synthetic episodes (`switchvla.data.synthetic`, 32x32 images) in the project's own layout:
one data file and one video per camera and episode, `meta/switchvla.json` beside LeRobot's
metadata. `make_fixtures.py --project-dataset` deletes one of them with LeRobot, which drops
the sidecar and repacks the files: the fixture the writer's resume is tested on.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

#: (task, seed, length) of each episode; the tests rebuild them with `synthetic_episode`.
EPISODES = (("lemon_to_plate", 0, 9), ("coke", 1, 7), ("cookie", 2, 8), ("lemon_to_plate", 3, 6))
IMAGE_SIZE = (32, 32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="dataset folder to (re)write")
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    episodes = [synthetic_episode(t, s, n, image_size=IMAGE_SIZE) for t, s, n in EPISODES]
    write_synthetic_dataset(args.out, episodes)
    print(f"wrote {args.out}: {len(episodes)} episodes")


if __name__ == "__main__":
    main()
