"""A privileged diagnostic: parts of every pose from the simulator instead of the estimator.

It splits a camera policy's failures into the estimate's position and its orientation: with
`+policy.additions=[experiments.simulator_pose:positions]` (or `:orientations`) on
`python -m switchvla.eval`, the policy sees the estimated poses with those parts replaced by
the simulator's. A policy run so no longer reads only images: never report it as one.
"""

from __future__ import annotations

from dataclasses import replace

from switchvla.config import AppConfig
from switchvla.runtime.additions import Addition
from switchvla.sim.observation import Observation

#: The parts of a 7-D pose (xyz, quaternion wxyz) this diagnostic can take from the simulator.
POSE_PARTS = {"position": slice(0, 3), "orientation": slice(3, 7)}


class SimulatorPoseParts(Addition):
    """After the estimator (and any filter): `parts` of each pose from the simulator."""

    name = "simulator_pose_parts"

    def __init__(self, parts: tuple[str, ...]) -> None:
        unknown = [p for p in parts if p not in POSE_PARTS]
        if unknown or not parts:
            raise ValueError(f"simulator pose parts {list(parts)}: valid parts {list(POSE_PARTS)}")
        self.parts = tuple(parts)

    def observe(self, observation: Observation, recorded: Observation) -> Observation:
        # New arrays: the estimates (and raw estimates) stay as they were logged.
        poses = {name: pose.copy() for name, pose in observation.object_poses.items()}
        for name, pose in poses.items():
            for part in self.parts:
                pose[POSE_PARTS[part]] = recorded.object_poses[name][POSE_PARTS[part]]
        return replace(observation, object_poses=poses)


def positions(config: AppConfig) -> SimulatorPoseParts:
    return SimulatorPoseParts(("position",))


def orientations(config: AppConfig) -> SimulatorPoseParts:
    return SimulatorPoseParts(("orientation",))
