"""Setting the scene up for a served policy as for a local checkpoint: the views it was trained
with become config overrides (a user's own override wins, with a warning), and its scene,
tasks, command layout and cameras are checked against the evaluation's config."""

from __future__ import annotations

import logging

from robots.description import CameraMount
from switchvla.config import AppConfig, override_key
from switchvla.policies.remote.client import served_metadata
from switchvla.policies.remote.protocol import RemotePolicyError, ServedMetadata
from switchvla.sim.scene_config import CameraConfig

log = logging.getLogger(__name__)
WRIST_CAMERA_KEY = "robot.wrist_camera"
TOP_CAMERA_KEY = "scene.top_camera"


def served_overrides(spec: str, overrides: list[str] | tuple[str, ...], scene: str) -> list[str]:
    """The served policy's views as overrides, less the fields `overrides` set themselves;
    a `RemotePolicyError` when the server does not serve `scene`."""
    metadata = served_metadata(spec)
    if scene not in metadata.scenes:
        raise RemotePolicyError(
            f"{spec} serves {metadata.policy} on scenes {metadata.scenes}, not {scene!r}"
        )
    recorded = []
    if metadata.wrist_camera is not None:
        mount = metadata.wrist_camera
        recorded.append((WRIST_CAMERA_KEY, mount, CameraMount.from_dict(mount).overrides()))
    if metadata.top_camera is not None:
        top = metadata.top_camera
        recorded.append((TOP_CAMERA_KEY, top, CameraConfig.from_dict(top).overrides()))
    own = {override_key(item) for item in overrides}
    chosen: list[str] = []
    for key, camera, items in recorded:
        chosen += [item for item in items if override_key(item) not in own]
        kept = sorted(k for k in own if k.startswith(key + "."))
        if kept:
            log.warning(
                "%s was trained with %s %s; rendering with your %s instead", spec, key, camera, kept
            )
    return chosen


def check_served(metadata: ServedMetadata, config: AppConfig, spec: str) -> None:
    """The served policy acts on this config's robot, scene, tasks and cameras, or a
    `RemotePolicyError` names what differs."""
    problems = []
    if list(metadata.command_names) != list(config.robot.command_names):
        problems.append(
            f"it commands {metadata.command_names}, robot {config.robot.name!r} takes "
            f"{list(config.robot.command_names)}"
        )
    if config.scene.name not in metadata.scenes:
        problems.append(f"it serves scenes {metadata.scenes}, config is {config.scene.name!r}")
    missing = sorted({t.name for t in config.tasks} - set(metadata.tasks))
    if missing:
        problems.append(f"it knows tasks {metadata.tasks}, not {missing}")
    cameras = [c for c in metadata.cameras if c not in config.sim.cameras]
    if cameras or (metadata.cameras and not config.sim.render):
        problems.append(
            f"it reads cameras {metadata.cameras}; sim.cameras is {list(config.sim.cameras)} "
            f"and sim.render {config.sim.render}"
        )
    if problems:
        raise RemotePolicyError(f"{spec} ({metadata.policy}) does not fit: " + "; ".join(problems))
