"""Several datasets read as one: the training set of a policy that covers more than one scene.

One policy for both workstations trains on both scenes' demonstrations. Each dataset stays as
it was collected; this view numbers episodes, frames and tasks in one sequence, the way a
single dataset would (dataset after dataset), so the trainer reads one folder or several the
same way. Tasks are identified by name: the same task in two datasets (two collections of one
scene) is one task, and each task belongs to one scene, so the sampler can keep switches
within a scene.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from switchvla.data.lerobot_reader import DatasetReader, EpisodeInfo, FrameArrays
from switchvla.data.spec import DatasetSpec

#: One policy acts on one robot at one rate and sees images of one size from one wrist mount.
SHARED_FIELDS = ("joint_names", "arm_names", "fps", "image_size", "wrist_camera")


def dataset_roots(value: str | Path | Sequence[str | Path]) -> list[Path]:
    """`dataset=DIR` or `dataset=[DIR,DIR]` -> folders; none or a repeated one is an error."""
    roots = [Path(value)] if isinstance(value, (str, Path)) else [Path(v) for v in value]
    if not roots:
        raise ValueError("dataset: give at least one dataset folder")
    resolved = [root.resolve() for root in roots]
    if len(set(resolved)) != len(resolved):
        raise ValueError(f"dataset: a folder is listed twice in {[str(r) for r in roots]}")
    return roots


class DatasetUnion:
    """The readers of several datasets with the attributes the trainer reads from one."""

    def __init__(self, readers: Sequence[DatasetReader]) -> None:
        if not readers:
            raise ValueError("a dataset union needs at least one dataset")
        self.readers = tuple(readers)
        first = self.readers[0]
        for reader in self.readers[1:]:
            for field in SHARED_FIELDS:
                if getattr(reader.spec, field) != getattr(first.spec, field):
                    raise ValueError(
                        f"dataset {reader.root} has {field} {getattr(reader.spec, field)}, "
                        f"{first.root} has {getattr(first.spec, field)}: datasets trained "
                        f"together must agree on {list(SHARED_FIELDS)}"
                    )
        self.top_cameras  # noqa: B018 -- two views of one scene fail here, not mid-training
        self._check_robots()
        self.tasks: list[str] = []  # instructions by union task index
        self.task_names: list[str] = []
        self.task_scenes: list[str] = []
        self._task_maps = [self._add_tasks(reader) for reader in self.readers]

    @classmethod
    def open(cls, value: str | Path | Sequence[str | Path]) -> DatasetUnion:
        return cls([DatasetReader(root) for root in dataset_roots(value)])

    def _add_tasks(self, reader: DatasetReader) -> np.ndarray:
        """Local task index -> union task index; a name with two instructions or two scenes
        is an error (the policy would be told one task two ways)."""
        mapping = []
        for name, instruction in zip(reader.task_names, reader.tasks, strict=True):
            if name in self.task_names:
                k = self.task_names.index(name)
                if (self.tasks[k], self.task_scenes[k]) != (instruction, reader.spec.scene):
                    raise ValueError(
                        f"task {name!r} is {instruction!r} in scene {reader.spec.scene!r} "
                        f"({reader.root}) but {self.tasks[k]!r} in {self.task_scenes[k]!r}"
                    )
            else:
                k = len(self.task_names)
                self.task_names.append(name)
                self.tasks.append(instruction)
                self.task_scenes.append(reader.spec.scene)
            mapping.append(k)
        return np.asarray(mapping, dtype=np.int64)

    # --- metadata -----------------------------------------------------------------------------
    @property
    def roots(self) -> list[Path]:
        return [reader.root for reader in self.readers]

    @property
    def scenes(self) -> list[str]:
        """The scenes in the order the datasets introduce them."""
        return list(dict.fromkeys(reader.spec.scene for reader in self.readers))

    @cached_property
    def top_cameras(self) -> dict[str, dict]:
        """Scene -> the top camera its images were rendered with, for the scenes whose datasets
        record one; two datasets of one scene with different top cameras are an error."""
        cameras: dict[str, dict] = {}
        for reader in self.readers:
            camera, scene = reader.spec.top_camera, reader.spec.scene
            if camera is None:
                continue
            if cameras.setdefault(scene, camera) != camera:
                raise ValueError(
                    f"dataset {reader.root} has top_camera {camera}, another {scene} dataset "
                    f"{cameras[scene]}: datasets trained together must agree on each scene's view"
                )
        return cameras

    def _check_robots(self) -> None:
        """Datasets trained together come from one robot: the identities they record must
        agree (the joint names already do; mounts and gripper units must too)."""
        recorded = [r for r in self.readers if r.spec.identity is not None]
        for reader in recorded[1:]:
            first = recorded[0]
            differences = first.spec.identity.differences(reader.spec.identity)
            if differences:
                raise ValueError(
                    f"dataset {reader.root} was recorded on another robot than {first.root} "
                    f"({', '.join(name for name, _, _ in differences)} differ): datasets "
                    "trained together must come from one robot"
                )

    @cached_property
    def spec(self) -> DatasetSpec:
        """The first dataset's spec, with the cameras all share and the objects if all agree;
        its robot identity only when every dataset records it (else not recorded)."""
        specs = [reader.spec for reader in self.readers]
        cameras = tuple(c for c in specs[0].cameras if all(c in s.cameras for s in specs))
        if not cameras:
            raise ValueError(f"datasets {[str(r) for r in self.roots]} share no camera")
        same_objects = all(s.object_names == specs[0].object_names for s in specs)
        return replace(
            specs[0],
            scene="+".join(self.scenes),
            cameras=cameras,
            object_names=specs[0].object_names if same_objects else (),
            robot=specs[0].robot if all(s.robot is not None for s in specs) else None,
        )

    @cached_property
    def frame_offsets(self) -> np.ndarray:
        """(datasets + 1,) the union frame index where each dataset starts, and the total."""
        return np.cumsum([0] + [reader.num_frames for reader in self.readers]).astype(np.int64)

    @cached_property
    def episodes(self) -> list[EpisodeInfo]:
        episodes: list[EpisodeInfo] = []
        for reader, tasks, offset in zip(
            self.readers, self._task_maps, self.frame_offsets[:-1], strict=True
        ):
            for episode in reader.episodes:
                episodes.append(
                    replace(
                        episode,
                        index=len(episodes),
                        task_index=int(tasks[episode.task_index]),
                        from_index=int(offset) + episode.from_index,
                        to_index=int(offset) + episode.to_index,
                    )
                )
        return episodes

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    @property
    def num_frames(self) -> int:
        return int(self.frame_offsets[-1])

    @cached_property
    def episode_bounds(self) -> np.ndarray:
        return np.array(
            [[e.from_index, e.to_index] for e in self.episodes], dtype=np.int64
        ).reshape(-1, 2)

    def require_columns(self, columns: tuple[str, ...], purpose: str) -> None:
        """A DatasetError from the first dataset lacking a column `purpose` needs."""
        for reader in self.readers:
            reader.require_columns(columns, purpose)

    @cached_property
    def home_poses(self) -> dict[str, np.ndarray]:
        """Each task's stored home pose, from the first dataset that stores it."""
        poses: dict[str, np.ndarray] = {}
        for reader in self.readers:
            for name, pose in reader.home_poses.items():
                poses.setdefault(name, pose)
        return poses

    @cached_property
    def arrays(self) -> FrameArrays:
        """Every dataset's frame columns, concatenated, with episode and task renumbered."""
        parts = [reader.arrays for reader in self.readers]
        starts = np.cumsum([0] + [reader.num_episodes for reader in self.readers])[:-1]

        columns = {
            f.name: _joined([getattr(part, f.name) for part in parts])
            for f in fields(FrameArrays)
            if f.name != "object_poses"
        }
        poses = [part.object_poses for part in parts]
        columns["object_poses"] = np.concatenate(poses) if self.spec.object_names else None
        columns["task_index"] = np.concatenate(
            [tasks[part.task_index] for tasks, part in zip(self._task_maps, parts, strict=True)]
        )
        columns["episode_index"] = np.concatenate(
            [part.episode_index + start for start, part in zip(starts, parts, strict=True)]
        )
        return FrameArrays(**columns)


def _joined(parts: list[np.ndarray | None]) -> np.ndarray | None:
    """Concatenated columns; None where any dataset lacks the column (labels LeRobot lacks)."""
    return None if any(p is None for p in parts) else np.concatenate(parts)
