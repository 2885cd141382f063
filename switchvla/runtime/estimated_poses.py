"""A state-observation policy fed the poses an estimator reads off the images.

`EstimatedPoses` is the first addition of a camera policy (`ComposedPolicy`): it replaces the
observation's object poses with the estimator's before anything else sees them, so the
policy reads only images, joints and language; the simulator's poses are never passed on.
What the policy saw is logged as `estimated_poses` (after any filter that follows).
"""

from __future__ import annotations

from dataclasses import replace

from switchvla.policies.interface import Policy, PolicyOutput
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader
from switchvla.runtime.additions import Addition
from switchvla.sim.observation import Observation


class EstimatedPoses(Addition):
    """The observation's object poses replaced by `reader`'s estimates."""

    name = "pose_estimate"

    def __init__(self, reader: PoseReader, policy_objects: tuple[str, ...]) -> None:
        missing = [n for n in policy_objects if n not in reader.config.object_names]
        if missing:
            raise ValueError(
                f"the pose estimator does not estimate {missing}, which the policy reads"
            )
        self.reader = reader

    def observe(self, observation: Observation, recorded: Observation) -> Observation:
        return replace(observation, object_poses=self.reader(observation))

    def act(
        self, observation: Observation, instruction: str, output: PolicyOutput, policy: Policy
    ) -> PolicyOutput:
        output.info["estimated_poses"] = {
            name: pose.tolist() for name, pose in observation.object_poses.items()
        }
        return output
