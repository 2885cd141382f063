"""Attaching an estimator to a state policy's checkpoint folder, and its model card section."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from robots.identity import describe
from switchvla.io_utils import atomic_path
from switchvla.policies.checkpoint import read_checkpoint, resolve_checkpoint, trained_robot
from switchvla.policies.pose_estimator.checkpoint_pose_estimator import (
    ESTIMATOR_CONFIG,
    ESTIMATOR_FILE,
    LEGACY_FILE,
    EstimatorCheckpoint,
)
from switchvla.policies.pose_estimator.configuration_pose_estimator import PoseEstimatorConfig
from switchvla.training.estimator_settings import APPROACH_M, EstimatorTraining

#: How a card describes the state observation; `attach` rewrites it.
STATE_OBSERVATION = "the objects' poses from the simulator, no images: privileged, a diagnostic"
#: The heading of the model card section `attach` writes.
ESTIMATOR_SECTION = f"## Pose estimator (`{ESTIMATOR_FILE}`)"


def attach(estimator: Path, policy: Path, dest: Path) -> Path:
    """Copy the state policy's checkpoint folder to `dest` with the estimator's files beside
    its own; refuses a policy that reads images, one trained on other camera views, or on
    another robot than the estimator's data (as far as both record it: `robot_differences`).
    Reads no pickle: an old `policy.pt` or `pose_estimator.pt` is refused (convert it first)."""
    file = resolve_checkpoint(policy)
    checkpoint = read_checkpoint(file)
    if checkpoint.model_config.observation != "state":
        raise ValueError(
            f"{file}: observation {checkpoint.model_config.observation!r}; "
            "attach a pose estimator to a policy with observation 'state'"
        )
    reader = EstimatorCheckpoint.load(estimator)
    missing = [
        n for n in checkpoint.model_config.object_names if n not in reader.config.object_names
    ]
    if missing:
        raise ValueError(f"{estimator} does not estimate {missing}, which {file} reads")
    robot, where = trained_robot(file, checkpoint)
    if robot is not None and (differences := reader.robot_differences(robot)):
        policy_side = where.replace("the checkpoint", "the policy")
        raise ValueError(
            f"{estimator} learnt from another robot's data than {file}: "
            + describe(differences, "in the estimator", policy_side)
        )
    if reader.config.state_dim != checkpoint.model_config.state_dim:
        raise ValueError(
            f"{estimator} reads {reader.config.state_dim} joint values, {file} "
            f"{checkpoint.model_config.state_dim}: they were trained on different robots"
        )
    seen = reader.provenance.get("wrist_camera")
    if checkpoint.wrist_camera is not None and seen is not None and seen != checkpoint.wrist_camera:
        raise ValueError(
            f"{estimator} saw wrist cameras {seen}, {file} records {checkpoint.wrist_camera}"
        )
    for scene, top in checkpoint.top_cameras.items():
        other = (reader.provenance.get("top_cameras") or {}).get(scene)
        if other is not None and other != top:
            raise ValueError(
                f"{estimator} saw the {scene} top camera {other}, {file} records {top}"
            )
    if dest.resolve() != file.parent.resolve():
        dest.mkdir(parents=True, exist_ok=True)
        for item in file.parent.iterdir():
            if item.is_file() and item.name not in (ESTIMATOR_FILE, ESTIMATOR_CONFIG, LEGACY_FILE):
                shutil.copy2(item, dest / item.name)
    reader.save(dest)  # the files of the estimator as read, whichever path named them
    (dest / LEGACY_FILE).unlink(missing_ok=True)  # an old estimator it replaces
    card = dest / "MODEL_CARD.md"
    before = card.read_text() if card.is_file() else ""
    # Attaching to a camera policy's folder replaces its estimator, and its card's section.
    before = before.split(ESTIMATOR_SECTION, 1)[0].rstrip("\n") + ("\n" if before else "")
    # The copied card speaks of its source folder and of privileged poses: now of dest's.
    before = before.replace(f"# `{file.parent.name}`", f"# `{dest.name}`", 1)
    before = before.replace(f"checkpoints/{file.parent.name} ", f"{dest} ")
    before = before.replace(f"checkpoints/{file.parent.name}\n", f"{dest}\n")
    before = before.replace(
        STATE_OBSERVATION,
        f"object poses read off the camera images by `{ESTIMATOR_FILE}`, see below",
    )
    with atomic_path(card) as tmp:
        tmp.write_text(before + estimator_card(reader, file, dest))
    return dest


COMMAND = "python -m switchvla.training.estimator"


def train_command(
    provenance: dict[str, Any], config: PoseEstimatorConfig, step: int, out: str
) -> str:
    """The `train` command line that makes an estimator of this provenance (non-defaults only)."""
    s = provenance.get("training") or {}
    default = EstimatorTraining()
    flags = f" --steps {step}"
    for key, flag in (("batch_size", "--batch-size"), ("lr", "--lr")):
        if s.get(key, getattr(default, key)) != getattr(default, key):
            flags += f" {flag} {s[key]}"
    if not config.joints:
        flags += " --no-joints"
    if config.image_size != default.image_size:
        flags += f" --image-size {config.image_size}"
    weight = s.get("quaternion_weight", default.quaternion_weight)
    if weight != default.quaternion_weight:
        flags += f" --quaternion-weight {weight}"
    if s.get("init_from"):
        started = "OUT0/" + ESTIMATOR_FILE if provenance.get("initial_command") else s["init_from"]
        if started.endswith(".pt"):  # a pickled estimator since converted in place (convert.py)
            started = started[: -len(".pt")] + ".safetensors"
        flags += f" --init-from {started}"
    if config.hand_relative:
        flags += " --hand-relative"
    datasets = " ".join(provenance.get("datasets") or [])
    return f"{COMMAND} train --dataset {datasets} --out {out}{flags}"


def estimator_card(reader: EstimatorCheckpoint, policy: Path, dest: Path) -> str:
    """The model card section that says the policy's poses come from the images, and how."""
    s = reader.provenance.get("training") or {}
    datasets = " ".join(reader.provenance.get("datasets") or [])
    weight = s.get("quaternion_weight", EstimatorTraining.quaternion_weight)
    rows = "\n".join(
        f"| {name} | {row['position_rmse_cm']:.2f} | {row['position_median_cm']:.2f} | "
        f"{row['position_p95_cm']:.2f} | {row['spread_rmse_cm']:.2f} | "
        f"{row.get('approach_rmse_cm', float('nan')):.2f} | "
        f"{row.get('yaw_rmse_deg', float('nan')):.1f} |"
        for name, row in (reader.report.get("objects") or {}).items()
    )
    wrist_heads = ""
    if reader.config.hand_relative:
        wrist_heads = (
            " Each wrist camera also has a head that reads every object's position relative\n"
            "to its arm's TCP from that camera's keypoints and the TCP's pose;\n"
            f"the exact kinematics ({', '.join(reader.config.kinematics)}) place it in\n"
            "the world, and the position used is the information-form mean of these heads\n"
            "and the joint head, each with variances along its own axes."
        )
    joints = " and the joints" if reader.config.joints else " (not the joints)"
    reproduce = train_command(reader.provenance, reader.config, reader.step, "OUT")
    initial, note = reader.provenance.get("initial_command"), ""
    if initial:
        reproduce = f"{initial}\n    {reproduce}"
    elif s.get("init_from"):
        note = (
            "\n`--init-from` names the estimator this one started from: the file that path held"
            "\nbefore this estimator was attached (the repository's history keeps it).\n"
        )
    return f"""
{ESTIMATOR_SECTION}: this checkpoint reads the cameras

With `{ESTIMATOR_FILE}` beside `model.safetensors`, `load_policy` feeds the policy above the object
poses that `switchvla.training.estimator.PoseEstimator` reads off the
{", ".join(reader.config.cameras)} images ({reader.config.image_size} px){joints} at
every step; the simulator's poses never reach it. The estimator: a spatial-softmax keypoint
CNN ({reader.config.keypoint_channels} keypoints per camera) and a 3-layer MLP (width
{reader.config.hidden}), trained on every frame of {datasets}
({reader.provenance.get("train_frames", "?")} training frames) for {reader.step} steps x
batch {s.get("batch_size", "?")}, lr {s.get("lr", "?")} with a cosine decay to
{s.get("lr_min", "?")}, supervised by the poses the simulator recorded.{wrist_heads}

Held-out error on {reader.report.get("held_out_frames", "?")} frames of held-out
episodes (position in cm; "mean pose": predicting each object's mean position; "approach":
frames where the object still rests and a TCP is within {APPROACH_M * 100:.0f} cm of it; yaw
RMSE in degrees, orientation loss weight {weight} against the positions'):

| object | RMSE | median | 95th percentile | mean pose | approach RMSE | yaw RMSE (deg) |
|---|---|---|---|---|---|---|
{rows}

Reproduce:

    {reproduce}
    {COMMAND} attach OUT/{ESTIMATOR_FILE} {policy.parent} {dest}
{note}"""
