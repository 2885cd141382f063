"""The camera views a policy was trained with, as config overrides.

A policy reads images as its training data rendered them: the wrist mount and the top camera it
recorded are rendered again, unless the user set a field of theirs on the command line (theirs
wins, with a warning). One function for a local checkpoint and a served policy alike; it
imports nothing heavy.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from robots.description import CameraMount
from switchvla.config import override_key
from switchvla.sim.scene_config import CameraConfig

log = logging.getLogger(__name__)
WRIST_CAMERA_KEY = "robot.wrist_camera"
TOP_CAMERA_KEY = "scene.top_camera"


def views_as_overrides(
    source: str | Path,
    wrist_camera: dict[str, Any] | None,
    top_camera: dict[str, Any] | None,
    overrides: list[str] | tuple[str, ...],
) -> list[str]:
    """Overrides rendering `wrist_camera` and `top_camera` (None: not recorded), less the
    fields `overrides` set themselves; `source` names the policy in the warning."""
    recorded: list[tuple[str, dict[str, Any], list[str]]] = []
    if wrist_camera is not None:
        mount = CameraMount.from_dict(wrist_camera).overrides()
        recorded.append((WRIST_CAMERA_KEY, wrist_camera, mount))
    if top_camera is not None:
        top = CameraConfig.from_dict(top_camera).overrides()
        recorded.append((TOP_CAMERA_KEY, top_camera, top))
    own = {override_key(item) for item in overrides}
    chosen: list[str] = []
    for key, camera, items in recorded:
        chosen += [item for item in items if override_key(item) not in own]
        kept = sorted(k for k in own if k.startswith(key + "."))
        if kept:
            log.warning(
                "%s was trained with %s %s; rendering with your %s instead",
                source, key, camera, kept,
            )  # fmt: skip
    return chosen
