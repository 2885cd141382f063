"""Import LIBERO / robomimic HDF5 demonstrations as a dataset of `EpisodeRecord`s.

Layout read: `data/demo_<n>/actions` and `obs/` with either naming
(`agentview_rgb` | `agentview_image`, `eye_in_hand_rgb` | `robot0_eye_in_hand_image`,
`joint_states` | `robot0_joint_pos`, `gripper_states` | `robot0_gripper_qpos`); the
instruction from `data.attrs["problem_info"]` (LIBERO), else a `language_instruction` / `lang`
attribute, else the file name.

Mapping onto the dual-arm layout: the demo's single arm becomes `arm` (its 7 joints and its
gripper, the finger opening per finger in metres); the other arm stays at `idle_pose`. The
agent-view camera becomes `top`, the hand camera `<arm>_wrist`. Actions there are end-effector
deltas, so the action stored is the absolute joint target the demo reached next (state t+1;
gripper: open when the demo's last action entry is < 0, closed otherwise). Contact labels come
from the gripper heuristic; `contact_state_sim` then holds the same (no simulator truth).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from switchvla.data.episode import (
    PHASE_IN_CONTACT,
    PHASE_POST_CONTACT,
    PHASE_PRE_CONTACT,
    EpisodeRecord,
)
from switchvla.data.errors import DatasetError
from switchvla.data.lerobot_writer import DatasetWriter
from switchvla.data.spec import DatasetSpec
from switchvla.labeling.base import gripper_column
from switchvla.labeling.gripper import GripperHeuristic

if TYPE_CHECKING:
    from robots.description import RobotConfig

OBS_NAMES = {
    "top": ("agentview_rgb", "agentview_image"),
    "wrist": ("eye_in_hand_rgb", "robot0_eye_in_hand_image"),
    "joints": ("joint_states", "robot0_joint_pos"),
    "gripper": ("gripper_states", "robot0_gripper_qpos"),
}
OPEN_WIDTH = 0.04


@dataclass(frozen=True)
class ImportOptions:
    joint_names: tuple[str, ...]  # the dataset's full layout, e.g. the 16 dual-arm names
    arm: str = "right"  # which arm of the layout plays the demo's arm
    arms: tuple[str, ...] = ("left", "right")
    idle_pose: tuple[float, ...] | None = None  # the other arm's joints; zeros when None
    fps: int = 20  # LIBERO and robomimic record at 20 Hz
    scene: str | None = None  # default: the problem name or the file name
    task: str | None = None  # default: derived from the instruction
    target: str = "object"  # the VLM labeler's target; LIBERO files do not name one
    flip_images: bool = False  # LIBERO renders upside down: True turns images 180 degrees
    open_width: float = OPEN_WIDTH  # the layout's gripper command when open (source: Panda)
    gripper: GripperHeuristic = field(default_factory=GripperHeuristic)

    @staticmethod
    def for_robot(robot: RobotConfig, **fields: Any) -> ImportOptions:
        """Options whose layout is `robot`'s: its command names, arms, the home pose for the
        idle arm and its gripper's open command (`fields` on top). The source's arm must
        have as many joints as the robot's."""
        values: dict[str, Any] = {
            "joint_names": tuple(robot.command_names),
            "arms": tuple(a.name for a in robot.arms),
            "idle_pose": tuple(robot.home_arm),
            "open_width": robot.gripper_range[1],
        }
        return ImportOptions(**{**values, **fields})


def _natural_key(name: str) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


def _first(group: h5py.Group, names: Sequence[str], path: Path, demo: str) -> np.ndarray:
    for name in names:
        if name in group:
            return np.asarray(group[name])
    raise DatasetError(path, f"{demo}/obs has none of {list(names)}; has {sorted(group)}")


def read_instruction(file: h5py.File, demo: h5py.Group, path: Path) -> str:
    data = file["data"]
    raw = data.attrs.get("problem_info")
    if raw is not None:
        try:
            info = json.loads(raw if isinstance(raw, str) else raw.decode())
            if info.get("language_instruction"):
                return str(info["language_instruction"]).strip()
        except (ValueError, AttributeError):
            pass
    for attrs in (demo.attrs, data.attrs):
        for key in ("language_instruction", "lang"):
            if key in attrs:
                value = attrs[key]
                return (value.decode() if isinstance(value, bytes) else str(value)).strip()
    return re.sub(r"_demo$", "", path.stem).replace("_", " ")


def _problem_name(file: h5py.File) -> str | None:
    raw = file["data"].attrs.get("problem_info")
    try:
        return json.loads(raw if isinstance(raw, str) else raw.decode()).get("problem_name")
    except (ValueError, AttributeError, TypeError):
        return None


def finger_width(gripper_states: np.ndarray) -> np.ndarray:
    """Per-finger opening (m) from the two finger joint positions (one is negative)."""
    states = np.asarray(gripper_states, dtype=np.float64).reshape(len(gripper_states), -1)
    return np.abs(states).mean(axis=1)


def convert_demo(file: h5py.File, name: str, options: ImportOptions, path: Path) -> EpisodeRecord:
    """One demo group as an EpisodeRecord in the dataset's layout."""
    demo = file["data"][name]
    if "obs" not in demo or "actions" not in demo:
        raise DatasetError(path, f"data/{name} lacks 'obs' or 'actions'")
    obs = demo["obs"]
    joints = _first(obs, OBS_NAMES["joints"], path, name)
    width = finger_width(_first(obs, OBS_NAMES["gripper"], path, name))
    actions = np.asarray(demo["actions"])
    top = _first(obs, OBS_NAMES["top"], path, name)
    wrist = _first(obs, OBS_NAMES["wrist"], path, name)
    length = len(joints)
    n = len(options.joint_names)
    arm_index = options.arms.index(options.arm)
    arm_dof = (n - len(options.arms)) // len(options.arms)  # the layout's joints per arm
    if (
        not (len(width) == len(actions) == len(top) == len(wrist) == length)
        or joints.shape[1] != arm_dof
    ):
        raise DatasetError(
            path,
            f"data/{name}: inconsistent lengths or joints {joints.shape} (the layout has "
            f"{arm_dof} joints per arm)",
        )
    idle = np.zeros(arm_dof) if options.idle_pose is None else np.asarray(options.idle_pose)
    state = np.zeros((length, n), dtype=np.float32)
    for a in range(len(options.arms)):
        state[:, a * arm_dof : (a + 1) * arm_dof] = idle
    state[:, n - len(options.arms) :] = options.open_width
    state[:, arm_index * arm_dof : (arm_index + 1) * arm_dof] = joints
    column = gripper_column(options.arm, n, options.arms)
    state[:, column] = width
    action = np.concatenate([state[1:], state[-1:]], axis=0)
    action[:, column] = np.where(actions[:, -1] < 0, options.open_width, 0.0)

    held = options.gripper.holding(state[:, column], action[:, column]).astype(np.int8)
    phase = np.full(length, PHASE_PRE_CONTACT, dtype=np.int8)
    touched = np.flatnonzero(held)
    if len(touched):
        phase[touched[0] : touched[-1] + 1] = PHASE_IN_CONTACT
        phase[touched[-1] + 1 :] = PHASE_POST_CONTACT
    gripper_contact = np.zeros((length, len(options.arms)), dtype=np.int8)
    gripper_contact[:, arm_index] = held

    def image(frames: np.ndarray) -> np.ndarray:
        frames = np.asarray(frames, dtype=np.uint8)
        return np.ascontiguousarray(frames[:, ::-1, ::-1]) if options.flip_images else frames

    instruction = read_instruction(file, demo, path)
    seed = int(re.sub(r"\D", "", name) or 0)
    return EpisodeRecord(
        scene=options.scene or _problem_name(file) or path.stem,
        task=options.task or re.sub(r"\W+", "_", instruction.lower()).strip("_"),
        instruction=instruction,
        seed=seed,
        fps=float(options.fps),
        images={"top": image(top), f"{options.arm}_wrist": image(wrist)},
        state=state,
        action=action,
        contact_state=held,
        object_poses={},
        gripper_contact=gripper_contact,
        phase=phase,
        success=True,
        extras={
            "arm": options.arm,
            "target": options.target,
            "source": f"{path.name}:data/{name}",
            "contact_label": {"labeler": "gripper", "source": "hdf5_import"},
        },
    )


def iter_demos(path: str | Path, options: ImportOptions) -> Iterator[EpisodeRecord]:
    """The file's demos in natural order (demo_2 before demo_10)."""
    path = Path(path)
    try:
        file = h5py.File(path, "r")
    except OSError as error:
        raise DatasetError(path, f"not a readable HDF5 file ({error})") from None
    with file:
        if "data" not in file:
            raise DatasetError(path, "no 'data' group (not a LIBERO/robomimic file)")
        for name in sorted(file["data"], key=_natural_key):
            if name.startswith("demo"):
                yield convert_demo(file, name, options, path)


def import_hdf5(
    paths: Sequence[str | Path], root: str | Path, options: ImportOptions, **spec: Any
) -> int:
    """Write every demo of `paths` into the dataset at `root`; returns its episode count.

    Re-running after an interruption skips the demos already stored (key: task, demo number).
    """
    writer: DatasetWriter | None = None
    try:
        for path in paths:
            for episode in iter_demos(path, options):
                if writer is None:
                    values = {"fps": options.fps, "arm_names": options.arms, **spec}
                    writer = DatasetWriter(
                        root, DatasetSpec.for_episode(episode, options.joint_names, **values)
                    )
                writer.write_episode(episode)
    finally:
        if writer is not None:
            writer.close()
    if writer is None:
        raise DatasetError(Path(paths[0]) if paths else Path(root), "no demos found")
    return writer.num_episodes
