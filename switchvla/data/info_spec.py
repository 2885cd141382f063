"""A `DatasetSpec` read from LeRobot's `meta/info.json` alone, for datasets lacking ours.

LeRobot's edits (and LeRobot-written datasets) carry no `meta/switchvla.json`; its `features`
still give the cameras, image size, joint names, objects and arms, so frames and videos read
without it. What only our metadata records (scene, camera mounts and views, home poses) is left
unrecorded, and the reader refuses a feature needing it when that feature is asked for.
"""

from __future__ import annotations

from typing import Any

from switchvla.data.errors import DatasetError
from switchvla.data.layout import INFO_PATH, MAX_CHUNKS_SIZE
from switchvla.data.spec import POSE_NAMES, DatasetSpec

IMAGE_PREFIX = "observation.images."
#: The scene of a dataset whose own metadata does not say.
UNKNOWN_SCENE = "unknown"


def _names(feature: dict[str, Any] | None) -> list[str]:
    """A feature's names as LeRobot writes them: a list, or a dict holding one list."""
    names = (feature or {}).get("names")
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    return [str(n) for n in names] if isinstance(names, list) else []


def spec_from_info(info: dict[str, Any]) -> DatasetSpec:
    """The layout `info.json`'s features describe; a DatasetError names what does not fit."""
    features = info.get("features") or {}
    cameras = [
        key[len(IMAGE_PREFIX) :]
        for key, value in features.items()
        if key.startswith(IMAGE_PREFIX) and value.get("dtype") in ("video", "image")
    ]
    sizes = {tuple(features[IMAGE_PREFIX + c]["shape"][:2]) for c in cameras}
    state = features.get("observation.state")
    joints = _names(state) or [f"joint_{i}" for i in range((state or {}).get("shape", [0])[0])]
    poses = _names(features.get("observation.object_poses"))
    objects = list(dict.fromkeys(name.rsplit(".", 1)[0] for name in poses))
    if poses and [f"{o}.{p}" for o in objects for p in POSE_NAMES] != poses:
        objects = []  # not our pose layout: left unread
    arms = _names(features.get("gripper_contact")) or ["left", "right"][: max(1, len(joints))]
    try:
        return DatasetSpec(
            scene=UNKNOWN_SCENE,
            joint_names=tuple(joints),
            cameras=tuple(cameras),
            image_size=sizes.pop() if len(sizes) == 1 else (0, 0),
            object_names=tuple(objects),
            arm_names=tuple(arms),
            fps=int(info.get("fps", 0)),
            robot_type=str(info.get("robot_type") or "unknown"),
            chunks_size=min(int(info.get("chunks_size", MAX_CHUNKS_SIZE)), MAX_CHUNKS_SIZE),
        )
    except (TypeError, ValueError) as error:
        raise DatasetError(
            INFO_PATH, f"features do not describe a readable layout ({error})"
        ) from None
