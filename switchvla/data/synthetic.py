"""Synthetic episodes (no simulator) for tests and labeling experiments.

The acting arm's gripper closes onto an object in the middle third of the episode and its wrist
camera sees red while in contact, so a fake VLM can answer from the image alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from switchvla.data.episode import (
    PHASE_IN_CONTACT,
    PHASE_POST_CONTACT,
    PHASE_PRE_CONTACT,
    EpisodeRecord,
)
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.spec import DatasetSpec

ARMS = ("left", "right")
JOINT_NAMES = tuple(
    [f"{arm}/panda_joint{i}" for arm in ARMS for i in range(1, 8)]
    + [f"{arm}/panda_finger_joint1" for arm in ARMS]
)
CAMERAS = ("left_wrist", "right_wrist", "top")
OPEN_WIDTH = 0.04
#: Red in the wrist image while in contact, dark blue otherwise.
CONTACT_COLOR, FREE_COLOR = (200, 40, 40), (30, 40, 120)


def contact_segment(length: int, start: float = 1 / 3, stop: float = 2 / 3) -> tuple[int, int]:
    return int(round(start * length)), int(round(stop * length))


def synthetic_episode(
    task: str = "lemon_to_plate",
    seed: int = 0,
    length: int = 24,
    *,
    arm: str = "right",
    target: str = "lemon",
    task_id: str | None = None,
    instruction: str | None = None,
    image_size: tuple[int, int] = (32, 32),
    held_width: float = 0.02,
    segment: tuple[int, int] | None = None,
    fps: float = 15.0,
    joint_names: tuple[str, ...] = JOINT_NAMES,
    open_width: float = OPEN_WIDTH,
) -> EpisodeRecord:
    """An episode whose acting arm holds `target` during `segment` (default: the middle third).

    `joint_names` / `open_width`: the command layout (2n arm joints, then one gripper per arm)
    and the open gripper command; the dual Panda's by default, `RobotConfig.command_names` and
    `gripper_range[1]` for another robot."""
    rng = np.random.default_rng(seed)
    start, stop = segment if segment is not None else contact_segment(length)
    contact = np.zeros(length, dtype=np.int8)
    contact[start:stop] = 1
    arm_index = ARMS.index(arm)
    arm_values = len(joint_names) - len(ARMS)
    gripper = arm_values + arm_index

    state = np.zeros((length, len(joint_names)), dtype=np.float32)
    t = np.linspace(0.0, 1.0, length, dtype=np.float32)
    for j in range(arm_values):
        state[:, j] = 0.1 * (j + 1) * np.sin(2 * np.pi * t + j) + 0.01 * rng.standard_normal(length)
    state[:, arm_values:] = open_width
    width = np.full(length, open_width, dtype=np.float32)
    closing = max(start - 3, 0)
    width[closing:start] = np.linspace(open_width, held_width, start - closing + 1)[1:]
    width[start:stop] = held_width
    width[stop : stop + 3] = np.linspace(held_width, open_width, 4)[
        1 : 1 + len(width[stop : stop + 3])
    ]
    state[:, gripper] = width
    action = np.roll(state, -1, axis=0)
    action[-1] = state[-1]
    action[closing:stop, gripper] = 0.0  # commanded closed: the object blocks the fingers
    action[stop:, gripper] = open_width

    height, width_px = image_size
    images = {}
    for camera in CAMERAS:
        ramp = np.linspace(0, 60, width_px, dtype=np.float32)[None, None, :, None]
        frames = np.broadcast_to(ramp, (length, height, width_px, 3)).copy()
        if camera == f"{arm}_wrist":
            colors = np.where(contact[:, None], CONTACT_COLOR, FREE_COLOR).astype(np.float32)
            frames += colors[:, None, None, :]
        else:
            frames += (40 + 100 * t)[:, None, None, None]
        images[camera] = np.clip(frames, 0, 255).astype(np.uint8)

    phase = np.full(length, PHASE_PRE_CONTACT, dtype=np.int8)
    phase[start:stop] = PHASE_IN_CONTACT
    phase[stop:] = PHASE_POST_CONTACT
    gripper_contact = np.zeros((length, len(ARMS)), dtype=np.int8)
    gripper_contact[:, arm_index] = contact
    lemon = np.tile(np.array([0.5, 0.1, 0.8, 1, 0, 0, 0], dtype=np.float32), (length, 1))
    lemon[start:, 2] += np.linspace(0, 0.1, length - start, dtype=np.float32)
    plate = np.tile(np.array([0.5, -0.2, 0.76, 1, 0, 0, 0], dtype=np.float32), (length, 1))
    return EpisodeRecord(
        scene="workstation1",
        task=task,
        instruction=instruction or task.replace("_", " "),
        seed=seed,
        fps=fps,
        images=images,
        state=state,
        action=action.astype(np.float32),
        contact_state=contact,
        object_poses={"lemon": lemon, "plate": plate},
        gripper_contact=gripper_contact,
        phase=phase,
        success=True,
        extras={"arm": arm, "target": target, "task_id": task_id or task},
    )


def write_synthetic_dataset(
    root: str | Path,
    episodes: list[EpisodeRecord],
    joint_names: tuple[str, ...] = JOINT_NAMES,
    **spec_fields: Any,
) -> Path:
    """A dataset folder holding `episodes` (spec taken from the first, `spec_fields` on top,
    e.g. `wrist_camera`, or `robot_type` with another robot's `joint_names`); returns its path."""

    spec = DatasetSpec.for_episode(episodes[0], joint_names, arm_names=ARMS, **spec_fields)
    with DatasetWriter(root, spec) as writer:
        for episode in episodes:
            writer.write_episode(episode)
    return Path(root)
