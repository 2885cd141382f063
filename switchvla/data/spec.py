"""What a dataset holds, fixed when it is created: robot layout, cameras, objects, rate.

The spec is stored in `meta/switchvla.json` (LeRobot ignores it) and turned into the LeRobot
`features` of `meta/info.json`. Besides the layout it may hold the `recording`: how the episodes
were made (config keys and command-line options, flat), so that a resumed collection cannot
append episodes rendered or driven differently. Reopening a dataset with a different spec is a
`SpecMismatchError` naming each differing field with both values. A field the stored spec
leaves unrecorded (None, or a recording key it lacks: datasets written before it was recorded)
is not compared, since nothing says what the old episodes used.

The `robot` is the identity of the robot the episodes were recorded on (`robots.identity`):
its name, command names, arm mounts and gripper units. `robot_type` (LeRobot's `info.json`
field) stays its name; a resumed dataset compares the identity field by field.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from typing import Any

from robots.description import CameraMount
from robots.identity import RobotIdentity
from switchvla.data.episode import EpisodeRecord
from switchvla.data.layout import MAX_CHUNKS_SIZE, image_key
from switchvla.sim.scene_config import CameraConfig

POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")
#: Per-frame columns LeRobot itself adds to every dataset.
INDEX_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}


@dataclass(frozen=True)
class DatasetSpec:
    scene: str
    joint_names: tuple[str, ...]  # state/action columns, e.g. the robot's 16 command names
    cameras: tuple[str, ...]
    image_size: tuple[int, int]  # (height, width), the same for every camera
    object_names: tuple[str, ...] = ()
    arm_names: tuple[str, ...] = ("left", "right")
    fps: int = 15
    robot_type: str = "dual_panda"
    chunks_size: int = MAX_CHUNKS_SIZE
    #: The wrist cameras' mount (`CameraMount.to_dict`) the images were rendered with; None:
    #: not recorded (datasets written before the mount was).
    wrist_camera: dict[str, Any] | None = None
    #: The scene's top camera (`CameraConfig.to_dict`) the images were rendered with; None: not
    #: recorded (datasets written before it was).
    top_camera: dict[str, Any] | None = None
    #: How the episodes were recorded: dotted key -> JSON value, e.g. `robot.wrist_camera.rpy`
    #: or `--noise-sigma` (`switchvla.expert.recording`); None: not recorded (datasets written
    #: before it was, or by tools that record none).
    recording: dict[str, Any] | None = None
    #: The identity of the robot the episodes were recorded on (`RobotIdentity.to_dict`);
    #: None: not recorded (datasets written before it was, or by tools that know no robot).
    robot: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        for name in ("joint_names", "cameras", "object_names", "arm_names"):
            object.__setattr__(self, name, tuple(str(v) for v in getattr(self, name)))
        object.__setattr__(self, "image_size", tuple(int(v) for v in self.image_size))
        for name, view in (("wrist_camera", CameraMount), ("top_camera", CameraConfig)):
            if getattr(self, name) is not None:  # recorded: checked and in canonical form
                try:
                    record = view.from_dict(dict(getattr(self, name))).to_dict()
                except (TypeError, ValueError) as error:
                    raise ValueError(f"dataset spec {name} invalid: {error}") from None
                object.__setattr__(self, name, record)
        if self.recording is not None:  # JSON form, so a spec read back compares equal
            try:
                record = json.loads(json.dumps(dict(self.recording), allow_nan=False))
            except (TypeError, ValueError) as error:
                raise ValueError(f"dataset spec recording invalid: {error}") from None
            object.__setattr__(self, "recording", record)
        if self.robot is not None:
            try:
                identity = RobotIdentity.from_dict(dict(self.robot)).to_dict()
            except (TypeError, ValueError) as error:
                raise ValueError(f"dataset spec robot invalid: {error}") from None
            object.__setattr__(self, "robot", identity)
        self.validate()

    def validate(self) -> None:
        """Bad layouts fail here, naming the field, before any file is written."""
        for name in ("joint_names", "cameras", "object_names", "arm_names"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ValueError(f"dataset spec {name} has duplicates: {list(values)}")
        if not self.joint_names:
            raise ValueError("dataset spec joint_names is empty")
        if not self.cameras:
            raise ValueError("dataset spec cameras is empty")
        if not self.arm_names or len(self.arm_names) > len(self.joint_names):
            raise ValueError(f"dataset spec arm_names {list(self.arm_names)} invalid")
        height, width = self.image_size
        if len(self.image_size) != 2 or height < 2 or width < 2 or height % 2 or width % 2:
            raise ValueError(
                f"dataset spec image_size {self.image_size} invalid: (height, width), even, "
                ">= 2 (H.264 with yuv420p needs even sizes)"
            )
        if not isinstance(self.fps, int) or self.fps <= 0:
            raise ValueError(f"dataset spec fps {self.fps!r} invalid: a positive integer")
        if not 1 <= self.chunks_size <= MAX_CHUNKS_SIZE:
            raise ValueError(
                f"dataset spec chunks_size {self.chunks_size} not in 1..{MAX_CHUNKS_SIZE}"
            )
        if self.robot is not None:  # one robot, described twice: the two must agree
            if self.robot["name"] != self.robot_type:
                raise ValueError(
                    f"dataset spec robot {self.robot['name']!r} but robot_type {self.robot_type!r}"
                )
            if tuple(self.robot["joint_names"]) != self.joint_names:
                raise ValueError(
                    f"dataset spec robot joint_names {self.robot['joint_names']} differ from "
                    f"joint_names {list(self.joint_names)}"
                )

    @property
    def identity(self) -> RobotIdentity | None:
        """The recorded robot identity; None when the dataset does not record one."""
        return None if self.robot is None else RobotIdentity.from_dict(self.robot)

    @staticmethod
    def for_episode(
        episode: EpisodeRecord, joint_names: tuple[str, ...] | list[str], **overrides: Any
    ) -> DatasetSpec:
        """The spec fitting `episode` (cameras, image size, objects); the rest from `overrides`."""
        first = next(iter(episode.images.values()))
        values: dict[str, Any] = {
            "scene": episode.scene,
            "joint_names": tuple(joint_names),
            "cameras": tuple(episode.images),
            "image_size": tuple(first.shape[1:3]),
            "object_names": tuple(episode.object_poses),
            "fps": int(round(episode.fps)),
        }
        values.update(overrides)
        return DatasetSpec(**values)

    # --- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> DatasetSpec:
        known = {f.name for f in fields(DatasetSpec)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"dataset spec has unknown fields {unknown}; known: {sorted(known)}")
        return DatasetSpec(**raw)

    def differences(self, other: DatasetSpec) -> list[str]:
        return [f.name for f in fields(self) if getattr(self, f.name) != getattr(other, f.name)]

    def mismatches(self, other: DatasetSpec) -> list[tuple[str, Any, Any]]:
        """(field, ours, other's) for each field that differs, the recording key by key and
        the robot identity field by field (`robot.mounts.left.base_xyz`, ...; its name and
        joint names are `robot_type` and `joint_names`); fields and recording keys this
        (stored) spec does not record are skipped."""
        found: list[tuple[str, Any, Any]] = []
        for f in fields(self):
            ours, theirs = getattr(self, f.name), getattr(other, f.name)
            if ours is None or ours == theirs:
                continue
            if f.name == "robot" and theirs is not None:
                found.extend(
                    (f"robot.{name}", a, b)
                    for name, a, b in RobotIdentity.from_dict(ours).differences(
                        RobotIdentity.from_dict(theirs)
                    )
                    if name not in ("name", "joint_names")  # listed as robot_type, joint_names
                )
                continue
            if f.name != "recording":
                found.append((f.name, ours, theirs))
                continue
            now = theirs or {}
            found.extend((k, v, now[k]) for k, v in ours.items() if k in now and v != now[k])
        return found

    # --- the LeRobot view ---------------------------------------------------------------------
    @property
    def gripper_columns(self) -> dict[str, int]:
        """Arm -> state column of its gripper: the last `n_arms` columns, in arm order."""
        first = len(self.joint_names) - len(self.arm_names)
        return {arm: first + i for i, arm in enumerate(self.arm_names)}

    def features(self) -> dict[str, dict[str, Any]]:
        """The `features` of `meta/info.json`, in LeRobot's dtype/shape/names form."""
        height, width = self.image_size
        features: dict[str, dict[str, Any]] = {}
        for camera in self.cameras:
            features[image_key(camera)] = {
                "dtype": "video",
                "shape": [height, width, 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.height": height,
                    "video.width": width,
                    "video.codec": "h264",
                    "video.pix_fmt": "yuv420p",
                    "video.is_depth_map": False,
                    "video.fps": self.fps,
                    "video.channels": 3,
                    "has_audio": False,
                },
            }
        n = len(self.joint_names)
        features["observation.state"] = {
            "dtype": "float32",
            "shape": [n],
            "names": list(self.joint_names),
        }
        features["action"] = {"dtype": "float32", "shape": [n], "names": list(self.joint_names)}
        if self.object_names:
            names = [f"{obj}.{p}" for obj in self.object_names for p in POSE_NAMES]
            features["observation.object_poses"] = {
                "dtype": "float32",
                "shape": [len(names)],
                "names": names,
            }
        features["contact_state"] = {"dtype": "int8", "shape": [1], "names": None}
        features["contact_state_sim"] = {"dtype": "int8", "shape": [1], "names": None}
        features["phase"] = {"dtype": "int8", "shape": [1], "names": None}
        features["gripper_contact"] = {
            "dtype": "int8",
            "shape": [len(self.arm_names)],
            "names": list(self.arm_names),
        }
        features.update({k: dict(v) for k, v in INDEX_FEATURES.items()})
        return features

    def check_episode(self, episode: EpisodeRecord) -> None:
        """An episode that does not fit the dataset fails before anything is written."""
        episode.validate()
        where = f"episode {episode.task}/{episode.seed}"
        if set(episode.images) != set(self.cameras):
            raise ValueError(
                f"{where}: cameras {sorted(episode.images)}; dataset has {sorted(self.cameras)}"
            )
        for camera, frames in episode.images.items():
            if frames.shape[1:] != (*self.image_size, 3):
                raise ValueError(
                    f"{where}: images.{camera} frames are {frames.shape[1:]}; dataset has "
                    f"{(*self.image_size, 3)}"
                )
        if episode.state.shape[1:] != (len(self.joint_names),):
            raise ValueError(
                f"{where}: state has {episode.state.shape[1:]} columns; dataset has "
                f"{len(self.joint_names)}"
            )
        if set(episode.object_poses) != set(self.object_names):
            raise ValueError(
                f"{where}: object_poses {sorted(episode.object_poses)}; dataset has "
                f"{sorted(self.object_names)}"
            )
        if episode.gripper_contact.shape[1:] != (len(self.arm_names),):
            raise ValueError(
                f"{where}: gripper_contact has {episode.gripper_contact.shape[1:]} columns; arms "
                f"{list(self.arm_names)}"
            )
        if int(round(episode.fps)) != self.fps:
            raise ValueError(f"{where}: fps {episode.fps}; dataset has {self.fps}")
