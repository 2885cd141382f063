"""Hand-made observations for judging tests: a scene's objects at chosen poses."""

from __future__ import annotations

import numpy as np

from switchvla.sim.observation import Observation


def make_obs(
    config,
    step: int,
    poses: dict[str, tuple[float, float, float]] | None = None,
    touching: dict[str, set[str]] | None = None,
    joints: np.ndarray | None = None,
    door: float = 0.0,
) -> Observation:
    """Every object at its region centre resting on the table, unless `poses` moves it."""
    h = config.scene.table.height
    object_poses = {}
    for obj in config.scene.objects:
        x, y = obj.region.center
        z = h + obj.half_height
        if poses and obj.name in poses:
            x, y, z = poses[obj.name]
        object_poses[obj.name] = np.array([x, y, z, 1.0, 0.0, 0.0, 0.0])
    contacts = {
        arm.name: frozenset((touching or {}).get(arm.name, set())) for arm in config.robot.arms
    }
    return Observation(
        step=step,
        time_s=step / 15.0,
        images={},
        joint_positions=config.robot.home_command.copy() if joints is None else joints,
        object_poses=object_poses,
        articulations={d.name: door for d in config.scene.sliding_doors},
        gripper_contacts=contacts,
    )
