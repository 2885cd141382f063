"""Small datasets and models for the policy tests (no simulator, no video decoding cost)."""

from __future__ import annotations

from pathlib import Path

from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

#: The workstation1 tasks (name, instruction, acting arm), as in configs/scene/workstation1.yaml.
TASKS = (
    ("lemon_to_plate", "pick up lemon place on plate", "right"),
    ("coke_to_plate", "pick up coke bottle place on plate", "right"),
    ("cookie_to_plate", "pick up cookie place on plate", "left"),
    ("open_cabinet", "slide open upper cabinet", "left"),
)


def make_dataset(root: Path, episodes_per_task: int = 2, length: int = 24, size: int = 32) -> Path:
    """A 4-task dataset of synthetic episodes (the middle third of each in contact)."""
    episodes = [
        synthetic_episode(
            task=name,
            seed=seed,
            length=length,
            arm=arm,
            instruction=instruction,
            image_size=(size, size),
        )
        for name, instruction, arm in TASKS
        for seed in range(episodes_per_task)
    ]
    return write_synthetic_dataset(root, episodes)
