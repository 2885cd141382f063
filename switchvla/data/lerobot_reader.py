"""Read a dataset written by `DatasetWriter`: episode metadata, per-frame arrays, videos.

Training wants all frames' low-dimensional columns at once (`arrays`) and images only for the
frames it samples, so nothing decodes video unless asked (`video`, `load_episode`). Every file
is checked as it is opened: a missing, truncated or inconsistent file raises `DatasetError`
naming it.

    dataset = DatasetReader("outputs/data/workstation1")
    arrays = dataset.arrays                          # state, action, contact_state, task_index, ...
    start, stop = dataset.episode_bounds[3]          # frames [start, stop) of episode 3
    record = dataset.load_episode(3)                 # an EpisodeRecord, videos decoded
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from switchvla.data.entry import read_table
from switchvla.data.episode import EpisodeRecord
from switchvla.data.errors import DatasetError
from switchvla.data.frames import column_array, split_object_poses
from switchvla.data.info_spec import spec_from_info
from switchvla.data.layout import (
    CODEBASE_VERSION,
    EPISODES_PATH,
    INFO_PATH,
    SWITCHVLA_PATH,
    TASKS_PATH,
)
from switchvla.data.lerobot_writer import LABEL_SOURCE_EXTRA, SIM_LABELS_EXTRA
from switchvla.data.locate import EpisodeLocation, locate
from switchvla.data.spec import DatasetSpec
from switchvla.data.video_io import decode_video

#: The project's labels: what its collection records beside LeRobot's own columns. A dataset
#: LeRobot wrote lacks them; `FrameArrays` then holds None and `require_columns` names them.
LABEL_COLUMNS = ("contact_state", "contact_state_sim", "phase", "gripper_contact")
ARRAY_COLUMNS = (
    "observation.state",
    "action",
    *LABEL_COLUMNS,
    "task_index",
    "episode_index",
    "frame_index",
    "index",
)
EPISODE_COLUMNS = (
    "episode_index",
    "tasks",
    "length",
    "dataset_from_index",
    "dataset_to_index",
    "data/chunk_index",
    "data/file_index",
)


@dataclass(frozen=True)
class EpisodeInfo:
    index: int
    task: str
    instruction: str
    task_index: int
    seed: int | None  # None: not recorded (a dataset LeRobot wrote or edited)
    scene: str
    success: bool
    length: int
    from_index: int  # first frame in the reader's frame order (`arrays`, `episode_bounds`)
    to_index: int  # one past the last
    extras: dict[str, Any]
    contact_label: dict[str, Any]  # which labeler produced `contact_state`

    @property
    def arm(self) -> str | None:
        return self.extras.get("arm")


@dataclass(frozen=True)
class FrameArrays:
    """Every frame's low-dimensional columns, concatenated over episodes in index order; the
    label columns are None for a dataset that does not record them (one LeRobot wrote)."""

    state: np.ndarray  # (N, D) float32
    action: np.ndarray  # (N, D) float32
    contact_state: np.ndarray | None  # (N,) int8, the current labels
    contact_state_sim: np.ndarray | None  # (N,) int8, the ground truth kept by labeling
    phase: np.ndarray | None  # (N,) int8
    gripper_contact: np.ndarray | None  # (N, n_arms) int8
    object_poses: np.ndarray | None  # (N, 7 * n_objects) float32
    task_index: np.ndarray  # (N,) int64, into `DatasetReader.tasks`
    episode_index: np.ndarray  # (N,) int64
    frame_index: np.ndarray  # (N,) int64

    def __len__(self) -> int:
        return len(self.state)


class DatasetReader:
    """A LeRobotDataset-like view of one dataset folder (episodes committed to meta/info.json).

    Episodes are numbered 0..E-1 in the episodes table's order and their frames laid end to
    end, whatever indices and files LeRobot's edits left them with (`locations` keeps those).
    `meta/switchvla.json` is optional: without it the layout comes from `meta/info.json` and
    what only it records (home poses, camera views) raises `DatasetError` when asked for.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.info = _read_json(self.root / INFO_PATH)
        version = self.info.get("codebase_version")
        if version != CODEBASE_VERSION:
            raise DatasetError(
                self.root / INFO_PATH, f"codebase_version {version!r}, expected v3.0"
            )
        self._sidecar: dict[str, Any] | None = None
        if (self.root / SWITCHVLA_PATH).exists():
            self._sidecar = _read_json(self.root / SWITCHVLA_PATH)
            try:
                self.spec = DatasetSpec.from_dict(self._sidecar["spec"])
            except (KeyError, TypeError, ValueError) as error:
                raise DatasetError(
                    self.root / SWITCHVLA_PATH, f"bad dataset spec ({error})"
                ) from None
        else:
            self.spec = spec_from_info(self.info)
        self.tasks = self._read_tasks(int(self.info.get("total_tasks", 0)))
        self.locations: list[EpisodeLocation] = []
        self.episodes = self._read_episodes(int(self.info.get("total_episodes", 0)))
        self._file_cache: tuple[tuple[Path, tuple[str, ...] | None], pa.Table] | None = None

    # --- the project's own metadata -------------------------------------------------------------
    @property
    def has_project_meta(self) -> bool:
        return self._sidecar is not None

    def project_meta(self, what: str) -> dict[str, Any]:
        """`meta/switchvla.json`, or a DatasetError saying which feature needs it."""
        if self._sidecar is None:
            raise DatasetError(
                self.root / SWITCHVLA_PATH,
                f"file missing: {what} are recorded only there (a dataset written or edited by "
                "LeRobot lacks it)",
            )
        return self._sidecar

    @cached_property
    def home_poses(self) -> dict[str, np.ndarray]:
        """Task -> stored home pose (what `DatasetWriter.write_home_poses` recorded)."""
        stored = self.project_meta("home poses").get("home_poses", {})
        return {k: np.asarray(v, dtype=float) for k, v in stored.items()}

    @property
    def wrist_camera(self) -> dict[str, Any] | None:
        """The wrist cameras' mount the images were rendered with (None: not recorded)."""
        self.project_meta("camera views (wrist camera mount)")
        return self.spec.wrist_camera

    @property
    def top_camera(self) -> dict[str, Any] | None:
        """The top camera the images were rendered with (None: not recorded)."""
        self.project_meta("camera views (top camera)")
        return self.spec.top_camera

    # --- metadata -----------------------------------------------------------------------------
    @property
    def fps(self) -> int:
        return self.spec.fps

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    @property
    def num_frames(self) -> int:
        return self.episodes[-1].to_index if self.episodes else 0

    @cached_property
    def task_names(self) -> list[str]:
        """The task name of each task_index (the name that goes with that instruction)."""
        names = dict.fromkeys(range(len(self.tasks)), "")
        for episode in self.episodes:
            names[episode.task_index] = episode.task
        return [names[i] for i in range(len(self.tasks))]

    @cached_property
    def episode_bounds(self) -> np.ndarray:
        """(E, 2) int64: frames [from, to) of each episode in the dataset-wide frame order."""
        return np.array(
            [[e.from_index, e.to_index] for e in self.episodes], dtype=np.int64
        ).reshape(-1, 2)

    def find_episode(self, task: str, seed: int) -> int | None:
        for episode in self.episodes:
            if episode.task == task and episode.seed == seed:
                return episode.index
        return None

    # --- frames -------------------------------------------------------------------------------
    def episode_table(self, index: int, columns: list[str] | None = None) -> pa.Table:
        """Episode `index`'s rows: those of its data file carrying its stored episode_index."""
        episode, where = self.episodes[index], self.locations[index]
        table = self._file_table(where.data_path, columns)
        if "episode_index" not in table.column_names:
            raise DatasetError(where.data_path, "data file has no episode_index column")
        stored = table.column("episode_index").to_numpy()
        if len(stored) and (stored[0] != where.stored_index or stored[-1] != where.stored_index):
            rows = np.flatnonzero(stored == where.stored_index)
            if len(rows) == 0 or rows[-1] - rows[0] + 1 != len(rows):
                raise DatasetError(
                    where.data_path,
                    f"rows of episode {where.stored_index} are {len(rows)}, not one run",
                )
            table = table.slice(int(rows[0]), len(rows))
        if columns is not None and "episode_index" not in columns:
            table = table.drop_columns(["episode_index"])
        if table.num_rows != episode.length:
            raise DatasetError(
                where.data_path, f"{table.num_rows} rows, meta says {episode.length} frames"
            )
        return table

    def _file_table(self, path: Path, columns: list[str] | None) -> pa.Table:
        """A data file's columns (with episode_index), the last one read kept: episodes
        sharing a file are read in a row."""
        wanted = None if columns is None else tuple(dict.fromkeys([*columns, "episode_index"]))
        key = (path, wanted)
        if self._file_cache is None or self._file_cache[0] != key:
            table = read_table(path, None if wanted is None else list(wanted))
            self._file_cache = (key, table)
        return self._file_cache[1]

    @cached_property
    def missing_labels(self) -> tuple[str, ...]:
        """The project's label columns this dataset's features do not declare."""
        features = self.info.get("features") or {}
        return tuple(c for c in LABEL_COLUMNS if c not in features)

    def require_columns(self, columns: tuple[str, ...], purpose: str) -> None:
        """A DatasetError naming the columns `purpose` needs and this dataset lacks."""
        features = self.info.get("features") or {}
        missing = [c for c in columns if c not in features]
        if missing:
            raise DatasetError(
                self.root / INFO_PATH,
                f"no column {', '.join(missing)}: {purpose} needs them; the project's collection "
                "records them, a dataset LeRobot wrote does not",
            )

    @cached_property
    def arrays(self) -> FrameArrays:
        """All frames' columns (read once, cached); no video is decoded."""
        columns = [c for c in ARRAY_COLUMNS if c not in self.missing_labels]
        if self.spec.object_names:
            columns.append("observation.object_poses")
        parts: dict[str, list[np.ndarray]] = {c: [] for c in columns}
        for episode in self.episodes:
            table = self.episode_table(episode.index, columns)
            for column in columns:
                parts[column].append(column_array(table, column))
            if self.locations[episode.index].stored_index != episode.index:  # renumbered
                parts["episode_index"][-1] = np.full_like(parts["episode_index"][-1], episode.index)
        self._file_cache = None
        n_joints, n_arms = len(self.spec.joint_names), len(self.spec.arm_names)
        empty = {
            "observation.state": np.zeros((0, n_joints), np.float32),
            "action": np.zeros((0, n_joints), np.float32),
            "gripper_contact": np.zeros((0, n_arms), np.int8),
            "observation.object_poses": np.zeros((0, 7 * len(self.spec.object_names)), np.float32),
        }

        def joined(column: str) -> np.ndarray:
            if parts[column]:
                return np.concatenate(parts[column])
            return empty.get(column, np.zeros(0, np.int64))

        def label(column: str) -> np.ndarray | None:
            return None if column in self.missing_labels else joined(column)

        return FrameArrays(
            state=joined("observation.state"),
            action=joined("action"),
            contact_state=label("contact_state"),
            contact_state_sim=label("contact_state_sim"),
            phase=label("phase"),
            gripper_contact=label("gripper_contact"),
            object_poses=joined("observation.object_poses") if self.spec.object_names else None,
            task_index=joined("task_index"),
            episode_index=joined("episode_index"),
            frame_index=joined("frame_index"),
        )

    def __len__(self) -> int:
        return self.num_frames

    def __getitem__(self, index: int) -> dict[str, Any]:
        """One frame's low-dimensional values (no images: use `video`) and its instruction."""
        if not -self.num_frames <= index < self.num_frames:
            raise IndexError(f"frame {index} out of range for {self.num_frames} frames")
        arrays = self.arrays
        item = {
            "observation.state": arrays.state[index],
            "action": arrays.action[index],
            **{
                c: column[index]
                for c in LABEL_COLUMNS
                if (column := getattr(arrays, c)) is not None
            },
            "task_index": arrays.task_index[index],
            "episode_index": arrays.episode_index[index],
            "frame_index": arrays.frame_index[index],
            "task": self.tasks[int(arrays.task_index[index])],
        }
        if arrays.object_poses is not None:
            item["observation.object_poses"] = arrays.object_poses[index]
        return item

    # --- videos and whole episodes ------------------------------------------------------------
    def video(self, index: int, camera: str) -> np.ndarray:
        """(T, H, W, 3) uint8 frames of one camera of one episode (decoded now)."""
        if camera not in self.spec.cameras:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(self.spec.cameras)}")
        segment = self.locations[index].videos[camera]
        return decode_video(
            segment.path,
            self.episodes[index].length,
            (*self.spec.image_size, 3),
            segment.first_frame,
            whole_file=segment.path not in self._shared_videos,
        )

    @cached_property
    def _shared_videos(self) -> set[Path]:
        """Video files holding more than one episode's segment."""
        seen: set[Path] = set()
        shared: set[Path] = set()
        for location in self.locations:
            for segment in location.videos.values():
                (shared if segment.path in seen else seen).add(segment.path)
        return shared

    def load_episode(
        self, index: int, cameras: tuple[str, ...] | list[str] | None = None
    ) -> EpisodeRecord:
        """Episode `index` as an EpisodeRecord; `cameras` limits the videos decoded (None: all).

        `extras` gains the ground-truth labels (`contact_state_sim`) and the label source
        (`contact_label`); the writer takes both back from there if the record is re-written.
        """
        self.require_columns(LABEL_COLUMNS, "a whole episode record (load_episode)")
        episode = self.episodes[index]
        table = self.episode_table(index)
        chosen = self.spec.cameras if cameras is None else tuple(cameras)
        extras = dict(episode.extras)
        extras[SIM_LABELS_EXTRA] = column_array(table, "contact_state_sim").astype(np.int8)
        extras[LABEL_SOURCE_EXTRA] = dict(episode.contact_label)
        poses = (
            split_object_poses(
                column_array(table, "observation.object_poses"), self.spec.object_names
            )
            if self.spec.object_names
            else {}
        )
        return EpisodeRecord(
            scene=episode.scene,
            task=episode.task,
            instruction=episode.instruction,
            seed=episode.seed,
            fps=float(self.spec.fps),
            images={camera: self.video(index, camera) for camera in chosen},
            state=column_array(table, "observation.state"),
            action=column_array(table, "action"),
            contact_state=column_array(table, "contact_state").astype(np.int8),
            object_poses=poses,
            gripper_contact=column_array(table, "gripper_contact").astype(np.int8),
            phase=column_array(table, "phase").astype(np.int8),
            success=episode.success,
            extras=extras,
        )

    # --- opening ------------------------------------------------------------------------------
    def _episode_rows(self) -> tuple[Path, list[dict[str, Any]]]:
        """Every row of `meta/episodes/` (LeRobot may split it over several files), in order."""
        paths = sorted((self.root / "meta/episodes").glob("chunk-*/file-*.parquet"))
        rows: list[dict[str, Any]] = []
        for path in paths or [self.root / EPISODES_PATH]:
            table = read_table(path)
            missing = [c for c in EPISODE_COLUMNS if c not in table.column_names]
            if missing:
                raise DatasetError(path, f"episodes metadata lacks columns {missing}")
            rows.extend(table.to_pylist())
        return (paths[0] if len(paths) == 1 else self.root / "meta/episodes"), rows

    def _read_episodes(self, total: int) -> list[EpisodeInfo]:
        if total == 0:
            return []
        path, all_rows = self._episode_rows()
        if len(all_rows) < total:
            raise DatasetError(
                path,
                f"{len(all_rows)} episodes, info.json says {total}: reopen with DatasetWriter",
            )
        rows = all_rows[:total]  # rows past `total` are not committed yet
        episodes = []
        for i, row in enumerate(rows):
            frames_so_far = episodes[-1].to_index if episodes else 0
            previous = self.locations[-1] if self.locations else None
            stored_from, stored_to = row["dataset_from_index"], row["dataset_to_index"]
            if (
                (previous is not None and row["episode_index"] <= previous.stored_index)
                or stored_to - stored_from != row["length"]
                or (
                    previous is not None and stored_from < previous.from_index + episodes[-1].length
                )
            ):
                raise DatasetError(
                    path,
                    f"row {i} is episode {row['episode_index']} of {row['length']} frames at "
                    f"[{stored_from}, {stored_to}); episodes must follow in order without overlap",
                )
            try:
                self.locations.append(
                    locate(self.root, row, self.spec.cameras, self.spec.fps, self.info)
                )
                episodes.append(
                    EpisodeInfo(
                        index=i,
                        task=row.get("task_name") or row["tasks"][0],
                        instruction=row["tasks"][0],
                        task_index=self._task_index(path, row["tasks"][0]),
                        seed=None if row.get("seed") is None else int(row["seed"]),
                        scene=row.get("scene") or self.spec.scene,
                        success=bool(row.get("success", True)),
                        length=int(row["length"]),
                        from_index=frames_so_far,
                        to_index=frames_so_far + int(row["length"]),
                        extras=json.loads(row.get("extras") or "{}"),
                        contact_label=json.loads(row.get("contact_label") or "{}"),
                    )
                )
            except (ValueError, TypeError, IndexError, KeyError) as error:
                raise DatasetError(path, f"bad row for episode {i} ({error})") from None
        return episodes

    def _read_tasks(self, total: int) -> list[str]:
        if total == 0:
            return []
        path = self.root / TASKS_PATH
        table = read_table(path)
        if "task_index" not in table.column_names or "task" not in table.column_names:
            raise DatasetError(path, f"tasks table has columns {table.column_names}")
        tasks = dict(
            zip(
                table.column("task_index").to_pylist(),
                table.column("task").to_pylist(),
                strict=True,
            )
        )
        if sorted(tasks) != list(range(len(tasks))) or len(tasks) < total:
            raise DatasetError(path, f"task indices {sorted(tasks)}; info.json says {total} tasks")
        return [tasks[i] for i in range(len(tasks))]

    def _task_index(self, path: Path, instruction: str) -> int:
        if instruction not in self.tasks:
            raise DatasetError(path, f"task {instruction!r} is not in {TASKS_PATH}")
        return self.tasks.index(instruction)


def first_actions(episodes, actions: np.ndarray) -> dict[str, list[np.ndarray]]:
    """Each task's demonstrations' first actions, from which its home pose is the mean.

    Demonstrations recorded after a missed grasp (`extras["miss"]`) start beside the object,
    not at home; they are left out unless a task has no other."""
    firsts: dict[str, list[np.ndarray]] = {}
    after_miss: dict[str, list[np.ndarray]] = {}
    for info in episodes:
        rows = after_miss if "miss" in info.extras else firsts
        rows.setdefault(info.task, []).append(actions[info.from_index])
    return {**after_miss, **firsts}


def _read_json(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise DatasetError(path, "file missing")
    try:
        payload = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as error:
        raise DatasetError(path, f"not valid JSON ({error})") from None
    if not isinstance(payload, dict):
        raise DatasetError(path, "not a JSON object")
    return payload
