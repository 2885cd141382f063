"""`load_policy(path, config)`: a checkpoint -> a ready `Policy`, checked against the app config.

`path` is a checkpoint file, a `checkpoints/` folder or a training run folder. Everything the
policy needs travels in the file (EMA weights, model config, normalisation stats, tasks, home
poses, inference settings); `config` (the evaluation's AppConfig) is only checked against it:
the robot (its identity: name, command names, arm mounts, gripper units; for a checkpoint
written before identities were, what its training config records, else its command size),
scene, tasks and cameras must agree (a checkpoint of several scenes serves each of them), and
an attached pose estimator must have learnt from that robot's data, or a `CheckpointError`
names the file and what differs. The camera views are part of
what a policy was trained on: `camera_overrides` turns the checkpoint's recorded wrist mount
and top camera into config overrides, which the evaluation and the demo apply before they
build the simulator (an override the user gives for the same field wins, with a warning).
Inference settings in `config.raw["policy"]["inference"]` (when the evaluation composes a
policy group) override the checkpoint's. A state-observation checkpoint folder that also holds
`pose_estimator.safetensors` (`switchvla.training.estimator attach`) loads as a camera policy:
the estimator's poses replace the simulator's before the policy sees the observation.

The network is of the family the checkpoint's model config names (`families`: SwitchVLA, the
MT-ACT and Diffusion Policy baselines; a config without the field is SwitchVLA's), and every
family runs through the same `SwitchVLAPolicy` and run-time additions.

Nothing here unpickles: a checkpoint is `config.json` + `model.safetensors` (`checkpoint`).
The old `policy.pt` / `pose_estimator.pt` load only with `allow_pickle=True`, or the config key
`allow_legacy_pickle=true` (`run` and `eval` take it as an override), and then with
`torch.load(weights_only=True)`.
"""

from __future__ import annotations

import importlib
import logging
from pathlib import Path
from typing import Any

import numpy as np
import torch

from robots.identity import describe
from robots.pinocchio_model import RobotKinematics
from switchvla.config import AppConfig
from switchvla.policies.checkpoint import (
    CheckpointError,
    PolicyCheckpoint,
    checkpoint_files,
    load_weights,
    read_checkpoint,
    resolve_checkpoint,
    trained_robot,
)
from switchvla.policies.checkpoint_files import OPT_IN_KEY, opted_in
from switchvla.policies.families import build_model as build_network
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    EstimatorCheckpoint,
    estimator_beside,
    estimator_files,
)
from switchvla.policies.pose_estimator.processor_pose_estimator import PoseReader
from switchvla.policies.recorded_views import TOP_CAMERA_KEY, WRIST_CAMERA_KEY, views_as_overrides
from switchvla.policies.switchvla.policy_switchvla import InferenceSettings, SwitchVLAPolicy
from switchvla.runtime.additions import Addition, ComposedPolicy
from switchvla.runtime.estimated_poses import EstimatedPoses
from switchvla.runtime.regrasp import Regrasp, RegraspSettings
from switchvla.runtime.resting_filter import (
    RestingFilter,
    RestingFilterSettings,
    filtered_objects,
    picked_objects,
)

log = logging.getLogger(__name__)


def camera_overrides(
    policy: str | Path, overrides: list[str] | tuple[str, ...] = (), scene: str | None = None
) -> list[str]:
    """Overrides that render the cameras as the checkpoint's training images were: its wrist
    mount and `scene`'s top camera (the only scene's where None), less the fields the user's
    `overrides` set themselves (with a warning); [] when the checkpoint records neither. An
    old `policy.pt` is read only where `overrides` set `allow_legacy_pickle=true`."""
    file = resolve_checkpoint(policy)
    checkpoint = read_checkpoint(file, allow_pickle=opted_in(overrides))
    if scene is None and len(checkpoint.scenes) == 1:
        scene = checkpoint.scenes[0]
    top = checkpoint.top_cameras.get(scene or "")
    return views_as_overrides(file, checkpoint.wrist_camera, top, overrides)


def policy_files(path: str | Path) -> list[Path]:
    """The files that make a checkpoint's policy: its own and its pose estimator's."""
    file = resolve_checkpoint(path)
    found = estimator_beside(file)
    return checkpoint_files(file) + ([] if found is None else estimator_files(found))


def build_model(checkpoint: PolicyCheckpoint, file: str | Path) -> torch.nn.Module:
    """The network of a checkpoint, of its model family (`families`), its weights loaded (no
    pretrained download or load)."""
    model = build_network(checkpoint.model_config, load_pretrained=False)
    load_weights(model, checkpoint.weights, file)
    return model.eval()


def check_compatible(
    checkpoint: PolicyCheckpoint, config: AppConfig, file: Path, estimator: PoseReader | None = None
) -> None:
    model = checkpoint.model_config
    problems = []
    trained, where = trained_robot(file, checkpoint)
    robot = config.robot.identity
    if trained is not None and (differences := trained.differences(robot)):
        problems.append("trained on another robot: " + describe(differences, where, "now"))
    if estimator is not None and (differences := estimator.checkpoint.robot_differences(robot)):
        problems.append(
            "its pose estimator learnt from another robot's data: "
            + describe(differences, "in the estimator", "now")
        )
    dim = config.robot.command_dim
    if model.action_dim != dim or model.state_dim != dim:
        problems.append(
            f"model acts on {model.action_dim} commands from {model.state_dim} states, robot "
            f"{config.robot.name!r} has {dim}"
        )
    if checkpoint.scene and config.scene.name not in checkpoint.scenes:
        problems.append(f"trained on scene {checkpoint.scene!r}, config is {config.scene.name!r}")
    # A checkpoint trained on several scenes knows more tasks than one scene has.
    trained = sorted(checkpoint.tasks.names)
    configured = sorted(t.name for t in config.tasks)
    if not set(configured) <= set(trained):
        problems.append(f"tasks {trained} in the checkpoint, {configured} in the config")
    cameras = model.cameras if model.observation == "rgb" else []
    if estimator is not None:
        cameras = list(estimator.config.cameras)
    if cameras:
        missing = [c for c in cameras if c not in config.sim.cameras]
        if missing or not config.sim.render:
            problems.append(
                f"needs rendered cameras {cameras}; sim.cameras is {list(config.sim.cameras)}"
                f" and sim.render {config.sim.render}"
            )
    if model.observation == "state":
        objects = {o.name for o in config.scene.objects}
        missing = [o for o in model.object_names if o not in objects]
        if missing:
            problems.append(f"state observation needs objects {missing} absent from the scene")
    if problems:
        raise CheckpointError(file, "does not match the config: " + "; ".join(problems))
    for key, trained, configured in (
        (WRIST_CAMERA_KEY, checkpoint.wrist_camera, config.robot.wrist_camera.to_dict()),
        (
            TOP_CAMERA_KEY,
            checkpoint.top_cameras.get(config.scene.name),
            config.scene.top_camera.to_dict(),
        ),
    ):
        if trained is not None and trained != configured:
            log.warning(
                "%s was trained with %s %s; the config renders %s (pass the checkpoint's "
                "views with camera_overrides)",
                file,
                key,
                trained,
                configured,
            )


def inference_settings(checkpoint: PolicyCheckpoint, config: AppConfig | None) -> InferenceSettings:
    merged: dict[str, Any] = dict(checkpoint.inference)
    if config is not None:
        policy = config.raw.get("policy") or {}
        merged.update(dict(policy.get("inference") or {}))
    return InferenceSettings.from_dict(merged)


def attached_estimator(
    file: Path, device: str | torch.device, *, allow_pickle: bool = False
) -> PoseReader | None:
    """The pose estimator beside a state policy's checkpoint, ready to run; None if none."""
    found = estimator_beside(file)
    if found is None:
        return None
    try:
        return PoseReader(EstimatorCheckpoint.load(found, allow_pickle=allow_pickle), device)
    except (KeyError, TypeError, ValueError, RuntimeError) as error:
        raise CheckpointError(found, f"bad pose estimator ({error})") from None


def load_policy(
    path: str | Path,
    config: AppConfig,
    *,
    device: str | torch.device | None = None,
    allow_pickle: bool | None = None,
) -> ComposedPolicy:
    """The checkpoint's policy with its run-time additions, in this order: a state policy with
    a pose estimator beside it reads the poses off the cameras (`EstimatedPoses`, then the
    `perception.resting_filter`); any `policy.additions` the config names (`module:factory`,
    each called with the config: research diagnostics, e.g. `experiments.simulator_pose`); the
    `recovery.regrasp` last. The learned policy is `.policy`. `allow_pickle` (default: the
    config's `allow_legacy_pickle`) lets old `.pt` checkpoints load."""
    file = resolve_checkpoint(path)
    if allow_pickle is None:
        allow_pickle = bool(config.raw.get(OPT_IN_KEY, False))
    policy, estimator = _learned_policy(file, config, device, allow_pickle)
    try:
        additions = []
        if estimator is not None:
            additions.append(EstimatedPoses(estimator, tuple(policy.config.object_names)))
            resting = resting_filter(config, estimator.config.object_names)
            if resting is not None:
                additions.append(resting)
        additions += named_additions(config)
        recovery = regrasp(config)
        if recovery is not None:
            additions.append(recovery)
    except ValueError as error:
        raise CheckpointError(file, str(error)) from None
    return ComposedPolicy(policy, additions)


def named_additions(config: AppConfig) -> list[Addition]:
    """`policy.additions`: `module:factory` names; each factory(config) returns an Addition."""
    names = list((config.raw.get("policy") or {}).get("additions") or [])
    additions = []
    for name in names:
        module, sep, attribute = str(name).partition(":")
        if not sep:
            raise ValueError(f"policy.additions: {name!r} is not module:factory")
        try:
            factory = getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"policy.additions: cannot load {name!r} ({error})") from None
        addition = factory(config)
        if not isinstance(addition, Addition):
            raise ValueError(f"policy.additions: {name!r} returned no Addition")
        additions.append(addition)
    return additions


def regrasp(config: AppConfig) -> Regrasp | None:
    """The `recovery.regrasp` of the config; None if it is off."""
    settings = RegraspSettings.from_dict((config.raw.get("recovery") or {}).get("regrasp"))
    if not settings.enabled:
        return None
    robot = config.robot
    return Regrasp(
        settings,
        picked_objects(config.tasks),
        RobotKinematics(robot, config.scene.world_from_table),
        robot.gripper_indices,
        np.full(robot.n_arms, robot.gripper_range[1]),
        np.full(robot.n_arms, robot.gripper_range[0]),
    )


def _learned_policy(
    file: Path, config: AppConfig, device: str | torch.device | None, allow_pickle: bool
) -> tuple[SwitchVLAPolicy, PoseReader | None]:
    checkpoint = read_checkpoint(file, allow_pickle=allow_pickle)
    device = device or ("cuda" if torch.cuda.is_available() else "cpu")
    estimator = (
        attached_estimator(file, device, allow_pickle=allow_pickle)
        if checkpoint.model_config.observation == "state"
        else None
    )
    check_compatible(checkpoint, config, file, estimator)
    model = build_model(checkpoint, file)
    try:
        settings = inference_settings(checkpoint, config)
    except (TypeError, ValueError) as error:
        raise CheckpointError(file, f"bad inference settings ({error})") from None
    policy = SwitchVLAPolicy(
        model,
        checkpoint.stats,
        checkpoint.tasks,
        settings,
        home_poses=checkpoint.home_poses,
        gripper_dims=config.robot.gripper_indices,
        device=device,
    )
    return policy, estimator


def resting_filter(config: AppConfig, estimated: tuple[str, ...]) -> RestingFilter | None:
    """The `perception.resting_filter` of the config for an estimator's objects; None if off."""
    settings = RestingFilterSettings.from_dict(
        (config.raw.get("perception") or {}).get("resting_filter")
    )
    if not settings.enabled:
        return None
    robot = config.robot
    return RestingFilter(
        settings,
        filtered_objects(settings, config.tasks, tuple(estimated)),
        RobotKinematics(robot, config.scene.world_from_table),
        robot.gripper_indices,
        robot.command_upper[robot.gripper_indices],
        carriers=carriers(config, tuple(estimated)),
    )


def carriers(config: AppConfig, estimated: tuple[str, ...]) -> dict[str, float]:
    """The pushed objects (push-task targets) the estimator estimates, each with its footprint
    radius: what rests on one rides along when it is pushed."""
    shapes = {o.name: o for o in config.scene.objects}
    pushed = dict.fromkeys(t.target for t in config.tasks if t.kind == "push")
    return {n: shapes[n].footprint_radius for n in pushed if n in estimated and n in shapes}
