"""Setting the scene up for a served policy as for a local checkpoint: the views it was trained
with become config overrides (a user's own override wins, with a warning), and its scene,
tasks, command layout and cameras are checked against the evaluation's config."""

from __future__ import annotations

from robots.identity import RobotIdentity, describe
from switchvla.config import AppConfig
from switchvla.policies.recorded_views import views_as_overrides
from switchvla.policies.remote.client import served_metadata
from switchvla.policies.remote.protocol import RemotePolicyError, ServedMetadata


def served_overrides(spec: str, overrides: list[str] | tuple[str, ...], scene: str) -> list[str]:
    """The served policy's views as overrides, less the fields `overrides` set themselves;
    a `RemotePolicyError` when the server does not serve `scene`."""
    metadata = served_metadata(spec)
    if scene not in metadata.scenes:
        raise RemotePolicyError(
            f"{spec} serves {metadata.policy} on scenes {metadata.scenes}, not {scene!r}"
        )
    return views_as_overrides(spec, metadata.wrist_camera, metadata.top_camera, overrides)


def check_served(metadata: ServedMetadata, config: AppConfig, spec: str) -> None:
    """The served policy acts on this config's robot, scene, tasks and cameras, or a
    `RemotePolicyError` names what differs."""
    problems = []
    if metadata.robot is not None:
        try:
            served = RobotIdentity.from_dict(metadata.robot)
        except (TypeError, ValueError, KeyError) as error:
            raise RemotePolicyError(f"{spec} sent a bad robot identity ({error})") from None
        if differences := served.differences(config.robot.identity):
            problems.append("it acts for another robot: " + describe(differences, "served", "here"))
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
