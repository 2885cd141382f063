"""Per-task home poses: where an "advance" to a task starts from.

The home pose of a task is the mean first action of its demonstrations (SwitchVLA, sec. 3.4).
The paper interpolates linearly towards it; `advance_path` uses a minimum-jerk path instead,
as fast as the joint limits allow, so advance targets are smooth and pass the safety filter.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from control.trajectory import JointPath, PathLimits, minimum_jerk_path


class UnknownTaskError(KeyError):
    """A task without a home pose; the message lists the known tasks."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "unknown task"


class HomePoses:
    """Home command vectors by task name, with the limits their advance paths respect."""

    def __init__(self, poses: Mapping[str, np.ndarray], limits: PathLimits | None = None) -> None:
        checked: dict[str, np.ndarray] = {}
        size = None
        for task, pose in poses.items():
            vector = np.asarray(pose, dtype=float)
            if vector.ndim != 1 or not np.all(np.isfinite(vector)):
                raise ValueError(f"home pose of task {task!r} must be a finite vector")
            if size is not None and vector.size != size:
                raise ValueError(
                    f"home pose of task {task!r} has {vector.size} values, the others {size}"
                )
            size = vector.size
            checked[str(task)] = vector
        self.poses = checked
        self.limits = limits

    @staticmethod
    def from_episodes(
        first_actions: Mapping[str, Iterable[np.ndarray]], limits: PathLimits | None = None
    ) -> HomePoses:
        """Mean of each task's demonstrations' first actions ({task: [action, ...]})."""
        poses = {}
        for task, actions in first_actions.items():
            stacked = np.asarray(list(actions), dtype=float)
            if stacked.ndim != 2 or stacked.shape[0] == 0:
                raise ValueError(f"task {task!r} needs at least one first action (a 1-D vector)")
            poses[task] = stacked.mean(axis=0)
        return HomePoses(poses, limits)

    @property
    def tasks(self) -> list[str]:
        return sorted(self.poses)

    def __getitem__(self, task: str) -> np.ndarray:
        if task not in self.poses:
            raise UnknownTaskError(f"no home pose for task {task!r}; known tasks: {self.tasks}")
        return self.poses[task].copy()

    def __contains__(self, task: object) -> bool:
        return task in self.poses

    def advance_path(
        self, q_now: np.ndarray, task: str, limits: PathLimits | None = None
    ) -> JointPath:
        """Minimum-jerk path from `q_now` to `task`'s home pose (`.targets` are the commands)."""
        limits = limits or self.limits
        if limits is None:
            raise ValueError("advance_path needs PathLimits (give them to HomePoses or here)")
        return minimum_jerk_path(np.asarray(q_now, dtype=float), self[task], limits)

    # --- persistence -----------------------------------------------------------------------------
    def to_json(self) -> str:
        return json.dumps({task: self.poses[task].tolist() for task in self.tasks}, indent=2)

    def save(self, path: str | Path) -> None:
        """Write atomically: a temp file in the same folder, then rename over `path`."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(handle, "w") as file:
                file.write(self.to_json())
                file.flush()
                os.fsync(file.fileno())
            os.replace(temp, path)
        except BaseException:
            Path(temp).unlink(missing_ok=True)
            raise

    @staticmethod
    def load(path: str | Path, limits: PathLimits | None = None) -> HomePoses:
        raw = json.loads(Path(path).read_text())
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: expected a JSON object of task -> home pose")
        return HomePoses({task: np.asarray(v, dtype=float) for task, v in raw.items()}, limits)
