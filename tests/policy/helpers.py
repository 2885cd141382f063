"""Small datasets and models for the policy tests (no simulator, no video decoding cost)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

#: The workstation1 tasks (name, instruction, acting arm), as in configs/scene/workstation1.yaml.
TASKS = (
    ("lemon_to_plate", "pick up lemon place on plate", "right"),
    ("coke_to_plate", "pick up coke bottle place on plate", "right"),
    ("cookie_to_plate", "pick up cookie place on plate", "left"),
    ("open_cabinet", "slide open upper cabinet", "left"),
)
#: A wrist camera mount for the synthetic datasets: the robot's default one, tilted 25 degrees
#: further towards the fingers, so that a test can tell the recorded mount from the config's.
WRIST_CAMERA = {
    "body": "panda_hand",
    "xyz": [0.06, 0.0, 0.03],
    "rpy": [-2.7053, 0.0, -1.5707963],
    "fovy": 75.0,
}
#: A top camera for the synthetic datasets: closer and narrower than the scenes' default, so
#: that a test can tell the recorded view from the config's.
TOP_CAMERA = {"xyz": [0.4, 0.0, 1.35], "lookat": [0.62, 0.0, 0.0], "fovy": 42.0}
#: The workstation2 tasks, as in configs/scene/workstation2.yaml.
TASKS_WS2 = (
    ("red_gum_to_plate", "pick up red gum place on plate", "right"),
    ("tissue_to_plate", "pick up tissue place on plate", "right"),
    ("sandwich_to_plate", "pick up sandwich place on plate", "left"),
    ("push_plate", "push plate to customer", "left"),
)


def make_dataset(
    root: Path,
    episodes_per_task: int = 2,
    length: int = 24,
    size: int = 32,
    *,
    scene: str = "workstation1",
    tasks=TASKS,
    wrist_camera: dict | None = WRIST_CAMERA,
    top_camera: dict | None = TOP_CAMERA,
    robot: dict | None = None,
) -> Path:
    """A 4-task dataset of synthetic episodes (the middle third of each in contact); `robot`:
    the robot identity its spec records (none by default)."""
    episodes = [
        replace(
            synthetic_episode(
                task=name,
                seed=seed,
                length=length,
                arm=arm,
                instruction=instruction,
                image_size=(size, size),
            ),
            scene=scene,
        )
        for name, instruction, arm in tasks
        for seed in range(episodes_per_task)
    ]
    return write_synthetic_dataset(
        root, episodes, wrist_camera=wrist_camera, top_camera=top_camera, robot=robot
    )
