"""Write `EpisodeRecord`s as a LeRobotDataset v3.0, one episode at a time, crash-safe.

Per episode: each camera's MP4, then the data parquet (whose footer holds the episode's
metadata), each staged and renamed into place; then `meta/` is refreshed. A killed collection
leaves at most a partial next episode (orphan videos, staging files), which the next writer
removes on open before rebuilding `meta/` from the data files: no duplicate, no corrupt file.

    with DatasetWriter(root, DatasetSpec.for_episode(first, robot.command_names)) as writer:
        for task, seed in jobs:
            if not writer.has_episode((task, seed)):
                writer.write_episode(collect(task, seed))
"""

from __future__ import annotations

import fcntl
import json
import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from switchvla.data.atomic import clear_staging, jsonable, staged_path, write_json
from switchvla.data.entry import EpisodeEntry, read_entry, read_table, with_entry
from switchvla.data.episode import EpisodeRecord
from switchvla.data.errors import DatasetError, SpecMismatchError
from switchvla.data.frames import column_array, episode_table, fixed_list
from switchvla.data.info_spec import spec_from_info
from switchvla.data.layout import (
    INFO_PATH,
    LOCK_PATH,
    SWITCHVLA_PATH,
    data_file,
    data_path,
    episode_index_of_file,
    image_key,
    video_file,
    video_path,
)
from switchvla.data.meta import write_meta
from switchvla.data.packed import entry_paths, is_packed, next_files, scan_packed
from switchvla.data.spec import DatasetSpec
from switchvla.data.stats import array_stats, image_stats
from switchvla.data.video_io import DEFAULT_CRF, encode_video

log = logging.getLogger(__name__)

#: Keys of `EpisodeRecord.extras` that the reader fills and the writer stores as columns/fields.
SIM_LABELS_EXTRA = "contact_state_sim"
LABEL_SOURCE_EXTRA = "contact_label"


class DatasetWriter:
    """Appends episodes to a dataset folder; reopening it resumes where a killed run stopped."""

    def __init__(
        self, root: str | Path, spec: DatasetSpec | None = None, *, crf: int = DEFAULT_CRF
    ) -> None:
        self.root = Path(root)
        if spec is None and not (self.root / SWITCHVLA_PATH).is_file():
            raise ValueError(f"{self.root} is not a dataset yet: pass a DatasetSpec to create it")
        self.root.mkdir(parents=True, exist_ok=True)
        self.crf = crf
        self._lock = _acquire_lock(self.root / LOCK_PATH)
        try:
            self._sidecar = _load_sidecar(self.root)
            self.spec = _resolve_spec(self.root, self._sidecar, spec)
            if self._sidecar is None:
                self._sidecar = {"spec": self.spec.to_dict(), "home_poses": {}}
                write_json(self.root, self.root / SWITCHVLA_PATH, self._sidecar)
            removed = clear_staging(self.root)
            self._packed = is_packed(self.root)
            if self._packed:
                self.entries = scan_packed(self.root, self.spec)
                removed += _remove_unlisted(self.root, self.spec, self.entries)
            else:
                self.entries = _scan_complete(self.root, self.spec)
                removed += _remove_orphans(self.root, self.spec, len(self.entries))
            if removed:
                log.info("%s: removed %d leftovers of an interrupted write", self.root, removed)
            self._keys = {e.key: e.episode_index for e in self.entries if e.key is not None}
            self.refresh_meta()
        except BaseException:
            self.close()
            raise

    # --- queries ------------------------------------------------------------------------------
    @property
    def num_episodes(self) -> int:
        return len(self.entries)

    @property
    def num_frames(self) -> int:
        return self.entries[-1].dataset_to_index if self.entries else 0

    def has_episode(self, key: tuple[str, int]) -> bool:
        """Whether the episode of (task name, seed) is complete on disk."""
        return (str(key[0]), int(key[1])) in self._keys

    def episode_index(self, key: tuple[str, int]) -> int | None:
        return self._keys.get((str(key[0]), int(key[1])))

    # --- writing ------------------------------------------------------------------------------
    def write_episode(self, episode: EpisodeRecord) -> int:
        """Store one episode atomically and refresh `meta/`; returns its episode index.

        An episode whose (task, seed) is already stored is not written again: its index is
        returned, so re-running a collection never duplicates.
        """
        self.spec.check_episode(episode)
        existing = self.episode_index((episode.task, episode.seed))
        if existing is not None:
            log.info("episode %s/%s already stored as %d", episode.task, episode.seed, existing)
            return existing
        index = self.entries[-1].episode_index + 1 if self.entries else 0
        files = next_files(self.entries, self.spec) if self._packed else None
        extras = dict(episode.extras)
        sim_labels = np.asarray(extras.pop(SIM_LABELS_EXTRA, episode.contact_state), dtype=np.int8)
        if sim_labels.shape != (episode.length,):
            raise ValueError(f"extras[{SIM_LABELS_EXTRA!r}] must have shape ({episode.length},)")
        contact_label = dict(extras.pop(LABEL_SOURCE_EXTRA, {"labeler": "sim"}))
        plain_extras = _plain_extras(extras, episode)  # fails before any file is written
        tasks = {e.instruction: e.task_index for e in self.entries}
        task_index = tasks.get(episode.instruction, len(tasks))
        table = episode_table(
            episode,
            self.spec,
            episode_index=index,
            index_from=self.num_frames,
            task_index=task_index,
            contact_state_sim=sim_labels,
        )
        duration = episode.length / self.spec.fps
        stats = _table_stats(table)
        for camera in self.spec.cameras:
            frames = episode.images[camera]
            with staged_path(self.root, self._video_path(camera, index, files)) as tmp:
                encode_video(frames, tmp, self.spec.fps, self.crf)
            stats[image_key(camera)] = image_stats(frames)
        entry = EpisodeEntry(
            episode_index=index,
            task=episode.task,
            instruction=episode.instruction,
            task_index=task_index,
            seed=int(episode.seed),
            scene=episode.scene,
            success=bool(episode.success),
            length=episode.length,
            dataset_from_index=self.num_frames,
            videos={camera: [0.0, duration] for camera in self.spec.cameras},
            stats=stats,
            contact_label=contact_label,
            extras=plain_extras,
            files=files,
        )
        self._write_data(entry, table)
        self.entries.append(entry)
        self._keys[(entry.task, int(episode.seed))] = index
        self.refresh_meta()
        return index

    def replace_columns(
        self,
        episode_index: int,
        columns: Mapping[str, np.ndarray],
        contact_label: Mapping[str, Any] | None = None,
    ) -> None:
        """Overwrite per-frame columns of one stored episode (e.g. new contact labels), atomically.

        Shapes and dtypes stay those of the dataset; stats and, when given, the label source
        are updated in the episode's entry. Call `refresh_meta()` once after a batch.
        """
        entry = self.entries[episode_index]
        path = self._data_path(entry)
        if self._packed:
            raise DatasetError(path, "columns of a dataset in LeRobot's packing cannot be replaced")
        table = read_table(path)
        for name, values in columns.items():
            if name not in table.column_names or name in ("index", "episode_index", "frame_index"):
                raise ValueError(
                    f"column {name!r} cannot be replaced; columns: {table.column_names}"
                )
            old_type = table.schema.field(name).type
            values = np.asarray(values)
            if pa.types.is_fixed_size_list(old_type):
                fits = values.shape == (entry.length, old_type.list_size)
                new = fixed_list(values, old_type.value_type) if fits else None
            else:
                fits = values.shape == (entry.length,)
                new = pa.array(values, type=old_type) if fits else None
            if new is None:
                raise ValueError(
                    f"column {name!r}: {values.shape} does not fit {entry.length} frames"
                )
            table = table.set_column(table.column_names.index(name), name, new)
        entry.stats.update({k: v for k, v in _table_stats(table).items() if k in columns})
        if contact_label is not None:
            entry.contact_label = dict(contact_label)
        self._write_data(entry, table)

    def write_home_poses(self, poses: Mapping[str, Sequence[float]]) -> None:
        """Store each task's home pose (values in `joint_names` order) in meta/switchvla.json."""
        n = len(self.spec.joint_names)
        clean = {}
        for task, pose in poses.items():
            values = [float(v) for v in pose]
            if len(values) != n or not np.all(np.isfinite(values)):
                raise ValueError(
                    f"home pose of task {task!r}: {len(values)} values, need {n} finite"
                )
            clean[str(task)] = values
        self._sidecar["home_poses"] = clean
        write_json(self.root, self.root / SWITCHVLA_PATH, self._sidecar)

    def refresh_meta(self) -> None:
        write_meta(self.root, self.spec, self.entries)

    def close(self) -> None:
        if self._lock is not None:
            self._lock.close()  # releases the flock
            self._lock = None

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _data_path(self, entry: EpisodeEntry) -> Path:
        if entry.files is not None:
            return data_path(self.root, *entry.files["data"])
        return data_file(self.root, entry.episode_index, self.spec.chunks_size)

    def _video_path(self, camera: str, index: int, files: dict[str, list[int]] | None) -> Path:
        if files is not None:
            return video_path(self.root, camera, *files[camera])
        return video_file(self.root, camera, index, self.spec.chunks_size)

    def _write_data(self, entry: EpisodeEntry, table: pa.Table) -> None:
        path = self._data_path(entry)
        with staged_path(self.root, path) as tmp:
            pq.write_table(with_entry(table, entry), tmp)


# --- opening a dataset ---------------------------------------------------------------------------
def _acquire_lock(path: Path):
    handle = open(path, "a+")  # noqa: SIM115 - held open for the writer's lifetime
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise DatasetError(path, "another DatasetWriter has this dataset open") from None
    return handle


def _load_sidecar(root: Path) -> dict[str, Any] | None:
    path = root / SWITCHVLA_PATH
    if not path.exists():
        return None
    try:
        sidecar = json.loads(path.read_text())
        DatasetSpec.from_dict(sidecar["spec"])
    except (ValueError, KeyError, TypeError) as error:
        raise DatasetError(path, f"corrupt dataset spec ({error})") from None
    sidecar.setdefault("home_poses", {})
    return sidecar


#: What `meta/info.json` records of a spec, checked when a dataset without our sidecar (one
#: LeRobot wrote or edited) is reopened to append.
INFO_FIELDS = ("joint_names", "cameras", "image_size", "object_names", "arm_names", "fps")


def _resolve_spec(root: Path, sidecar: dict | None, spec: DatasetSpec | None) -> DatasetSpec:
    if sidecar is None:
        if spec is None:  # the constructor checks first; a sidecar removed since then lands here
            raise DatasetError(root / SWITCHVLA_PATH, "dataset spec missing")
        if (root / INFO_PATH).is_file():
            _check_against_info(root, spec)
        return spec
    stored = DatasetSpec.from_dict(sidecar["spec"])
    if spec is not None and (differences := stored.mismatches(spec)):
        raise SpecMismatchError(root / SWITCHVLA_PATH, differences)
    return stored  # a dataset keeps its spec: fields it did not record stay unrecorded


def _check_against_info(root: Path, spec: DatasetSpec) -> None:
    """Episodes appended to a dataset we did not write must have its layout: the fields and
    the feature columns its `meta/info.json` declares (a SpecMismatchError lists those that
    differ)."""
    info = json.loads((root / INFO_PATH).read_text())
    stored = spec_from_info(info)
    differences = [
        (name, getattr(stored, name), getattr(spec, name))
        for name in INFO_FIELDS
        if getattr(stored, name) != getattr(spec, name)
    ]
    declared, ours = set(info.get("features") or {}), set(spec.features())
    if declared != ours:
        differences.append(("features", sorted(declared - ours), sorted(ours - declared)))
    if differences:
        raise SpecMismatchError(root / INFO_PATH, differences)


def _scan_complete(root: Path, spec: DatasetSpec) -> list[EpisodeEntry]:
    """Entries of the episodes whose data file exists, checked to be 0..N-1 with their videos."""
    found = sorted(
        (i, p)
        for p in (root / "data").glob("chunk-*/file-*.parquet")
        if (i := episode_index_of_file(p, spec.chunks_size)) is not None
    )
    entries: list[EpisodeEntry] = []
    for expected, (index, path) in enumerate(found):
        if index != expected:
            missing = data_file(root, expected, spec.chunks_size)
            raise DatasetError(missing, f"episode {expected} missing while {path} exists")
        entry = read_entry(path)
        if entry.episode_index != index:
            raise DatasetError(path, f"footer says episode {entry.episode_index}, file is {index}")
        frames_so_far = entries[-1].dataset_to_index if entries else 0
        if entry.dataset_from_index != frames_so_far:
            raise DatasetError(
                path, f"starts at frame {entry.dataset_from_index}, expected {frames_so_far}"
            )
        for camera in spec.cameras:
            video = video_file(root, camera, index, spec.chunks_size)
            if not video.is_file():
                raise DatasetError(video, f"video of stored episode {index} missing")
        entries.append(entry)
    return entries


def _remove_orphans(root: Path, spec: DatasetSpec, n_complete: int) -> int:
    """Delete videos of episodes whose data file never landed (a write killed half way), and
    hidden temporary files beside the data (LeRobot's `*/*.parquet` globs would read them)."""
    removed = 0
    for folder in ("data", "meta/episodes", "videos"):
        for path in (root / folder).glob("**/.*"):
            if path.is_file():
                path.unlink()
                removed += 1
    for path in (root / "videos").glob("*/chunk-*/file-*.mp4"):
        index = episode_index_of_file(path, spec.chunks_size)
        if index is not None and index >= n_complete:
            path.unlink()
            removed += 1
    return removed


def _remove_unlisted(root: Path, spec: DatasetSpec, entries: list[EpisodeEntry]) -> int:
    """Packed datasets: delete hidden temporaries and the videos no stored episode uses (those of
    a write killed before its data file landed); a file any listed episode is in stays."""
    removed = _remove_orphans(root, spec, n_complete=1 << 62)  # hidden files only
    kept = {p for e in entries for p in entry_paths(root, e, spec)}
    for path in (root / "videos").glob("*/chunk-*/file-*.mp4"):
        if path not in kept:
            path.unlink()
            removed += 1
    return removed


def _table_stats(table: pa.Table) -> dict[str, dict[str, list]]:
    return {name: array_stats(column_array(table, name)) for name in table.column_names}


def _plain_extras(extras: dict[str, Any], episode: EpisodeRecord) -> dict[str, Any]:
    """Extras as stored: JSON values only (small arrays become lists); anything else is refused."""
    where = f"episode {episode.task}/{episode.seed}"
    plain = {}
    for key, value in extras.items():
        if isinstance(value, np.ndarray) and value.size > 4096:
            raise ValueError(
                f"{where}: extras[{key!r}] is a {value.shape} array; extras are episode metadata, "
                "per-frame data belongs in a feature"
            )
        try:
            plain[str(key)] = json.loads(json.dumps(value, default=jsonable))
        except (TypeError, ValueError) as error:
            raise ValueError(
                f"{where}: extras[{key!r}] is not JSON-serialisable ({error})"
            ) from None
    return plain
