"""The messages between a policy server and its client, and the version they are checked by.

On connecting the server sends `{"type": "hello", "server": "switchvla-policy", "protocol": N,
"metadata": {...}}` (`ServedMetadata`: what the client needs to set the scene up as for a local
checkpoint). Then the client asks and the server answers, one reply per request, matched by id:

    {"type": "reset", "id": n, "seed": s | None}            -> {"type": "reset", "id": n,
                                                                 "server_ms": t}
    {"type": "step", "id": n, "instruction": text,
     "observation": {step, time_s, images, joint_positions,
                     object_poses, articulations,
                     gripper_contacts}}                      -> {"type": "step", "id": n,
                                                                 "output": {action, behavior,
                                                                 contact_probability,
                                                                 timing_ms, info},
                                                                 "server_ms": t}
    anything the server cannot answer                       -> {"type": "error", "id": n,
                                                                 "message": text}

`server_ms` is the server's time inside the policy call. The policy's previous contact, its
instructions and its plan stay on the server, one policy per connection: a reconnected
client starts a new episode there. Images travel only for the cameras the policy reads.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from switchvla.errors import UserError
from switchvla.policies.interface import PolicyOutput
from switchvla.sim.observation import Observation

PROTOCOL_VERSION = 1
SERVER_NAME = "switchvla-policy"


class RemotePolicyError(UserError, RuntimeError):
    """A policy server that is not there, refuses, fails, or speaks another protocol."""


@dataclass(frozen=True)
class ServedMetadata:
    """What a served policy is and needs: `identity` (a digest of its files), the scenes and
    tasks it serves, the cameras it reads (none: no images travel), the views it was trained
    with (None: the client's own), the command layout it acts in, the control rate, and the
    identity of the robot it acts for (`robots.identity`; None from servers before it)."""

    policy: str
    identity: str
    scenes: list[str]
    tasks: list[str]
    cameras: list[str]
    command_names: list[str]
    control_hz: float
    wrist_camera: dict[str, Any] | None = None
    top_camera: dict[str, Any] | None = None
    robot: dict[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def for_config(
        cls, config: Any, policy: str, identity: str, cameras: list[str], views: bool = False
    ) -> ServedMetadata:
        """The metadata of a policy acting in `config`'s scene, tasks, robot and rate; with
        `views`, the config's wrist and top cameras as the views it was trained with."""
        return cls(
            policy=policy,
            identity=identity,
            scenes=[config.scene.name],
            tasks=[task.name for task in config.tasks],
            cameras=list(cameras),
            command_names=list(config.robot.command_names),
            control_hz=float(config.sim.control_hz),
            wrist_camera=config.robot.wrist_camera.to_dict() if views else None,
            top_camera=config.scene.top_camera.to_dict() if views else None,
            robot=config.robot.identity.to_dict(),
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> ServedMetadata:
        if not isinstance(data, dict):
            raise ValueError("metadata is not a mapping")
        known = {name: data[name] for name in cls.__dataclass_fields__ if name in data}
        return cls(**known)


def hello(metadata: ServedMetadata) -> dict[str, Any]:
    return {
        "type": "hello",
        "server": SERVER_NAME,
        "protocol": PROTOCOL_VERSION,
        "metadata": metadata.to_dict(),
    }


def read_hello(message: Any, url: str) -> ServedMetadata:
    """The metadata of a server's first message; a `RemotePolicyError` for another server or
    another protocol version."""
    if not isinstance(message, dict) or message.get("server") != SERVER_NAME:
        raise RemotePolicyError(f"{url} is not a SwitchVLA policy server (it sent no hello)")
    if message.get("protocol") != PROTOCOL_VERSION:
        raise RemotePolicyError(
            f"{url} speaks policy protocol {message.get('protocol')!r}, this client "
            f"{PROTOCOL_VERSION}: run server and client from the same release"
        )
    try:
        return ServedMetadata.from_dict(message.get("metadata"))
    except (TypeError, ValueError) as error:
        raise RemotePolicyError(f"{url} sent bad metadata ({error})") from None


def encode_observation(observation: Observation, cameras: list[str]) -> dict[str, Any]:
    """The observation as it travels: the images of `cameras` only, no `info`."""
    images = observation.images
    poses = observation.object_poses
    return {
        "step": int(observation.step),
        "time_s": float(observation.time_s),
        "images": {name: images[name] for name in cameras if name in images},
        "joint_positions": np.asarray(observation.joint_positions),
        "object_poses": {name: np.asarray(pose) for name, pose in poses.items()},
        "articulations": {name: float(v) for name, v in observation.articulations.items()},
        "gripper_contacts": {arm: sorted(c) for arm, c in observation.gripper_contacts.items()},
    }


def decode_observation(data: dict[str, Any]) -> Observation:
    return Observation(
        step=int(data["step"]),
        time_s=float(data["time_s"]),
        images=dict(data["images"]),
        joint_positions=np.asarray(data["joint_positions"]),
        object_poses={name: np.asarray(pose) for name, pose in data["object_poses"].items()},
        articulations={name: float(v) for name, v in data["articulations"].items()},
        gripper_contacts={arm: frozenset(c) for arm, c in data["gripper_contacts"].items()},
    )


def encode_output(output: PolicyOutput) -> dict[str, Any]:
    return {
        "action": np.asarray(output.action),
        "behavior": int(output.behavior),
        "contact_probability": float(output.contact_probability),
        "timing_ms": {key: float(v) for key, v in output.timing_ms.items()},
        "info": output.info,
    }


def decode_output(data: dict[str, Any]) -> PolicyOutput:
    return PolicyOutput(
        action=np.asarray(data["action"]),
        behavior=int(data["behavior"]),
        contact_probability=float(data["contact_probability"]),
        timing_ms=dict(data.get("timing_ms") or {}),
        info=dict(data.get("info") or {}),
    )
