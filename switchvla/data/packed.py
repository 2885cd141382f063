"""Reopening a dataset whose files hold several episodes (LeRobot's packing, its edits).

Such data files carry no project footer, so the episodes' entries come from `meta/episodes/`
(located with `locate`), and the files they point to are known to be shared. Episodes the
project appends afterwards get files of their own, at the next free file index, and footers
as usual; one whose data file landed after the last `meta/` refresh is picked up from it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from switchvla.data.entry import FOOTER_KEY, EpisodeEntry, read_entry, read_table
from switchvla.data.errors import DatasetError
from switchvla.data.layout import (
    EPISODES_PATH,
    INFO_PATH,
    TASKS_PATH,
    data_path,
    image_key,
    video_path,
)
from switchvla.data.locate import locate
from switchvla.data.spec import DatasetSpec


def has_footer(path: Path) -> bool:
    """Whether a data file carries the project's footer (an unreadable one counts as having it:
    the project's own scan reports it)."""
    try:
        return FOOTER_KEY in (pq.read_schema(path).metadata or {})
    except (OSError, pa.ArrowException):
        return True


def is_packed(root: Path) -> bool:
    """A dataset some of whose data files lack the footer: its episodes are in meta/episodes."""
    if not (root / EPISODES_PATH).is_file():
        return False
    return not all(has_footer(p) for p in (root / "data").glob("chunk-*/file-*.parquet"))


def scan_packed(root: Path, spec: DatasetSpec) -> list[EpisodeEntry]:
    """Entries from meta/episodes, then those of footed data files it does not list yet."""
    info = json.loads((root / INFO_PATH).read_text())
    tasks = read_table(root / TASKS_PATH).to_pandas()
    task_of = dict(zip(tasks.index, tasks["task_index"], strict=True))
    entries = []
    for row in read_table(root / EPISODES_PATH).to_pylist():
        try:
            entries.append(_entry(root, row, spec, info, task_of))
        except (KeyError, TypeError, ValueError) as error:
            raise DatasetError(root / EPISODES_PATH, f"bad episode row ({error})") from None
    listed = {p for e in entries for p in entry_paths(root, e, spec)}
    for path in sorted((root / "data").glob("chunk-*/file-*.parquet")):
        if path not in listed:
            entry = read_entry(path)  # no footer: a file no episode row accounts for
            if entries and entry.dataset_from_index != entries[-1].dataset_to_index:
                raise DatasetError(path, f"starts at frame {entry.dataset_from_index}")
            entries.append(entry)
    for entry in entries:
        for path in entry_paths(root, entry, spec):
            if not path.is_file():
                raise DatasetError(path, f"file of stored episode {entry.episode_index} missing")
    return entries


def entry_paths(root: Path, entry: EpisodeEntry, spec: DatasetSpec) -> list[Path]:
    """The data file, then each camera's video file, of a located entry."""
    files = entry.files or {}
    paths = [data_path(root, *files["data"])]
    return paths + [video_path(root, c, *files[c]) for c in spec.cameras]


def next_files(entries: list[EpisodeEntry], spec: DatasetSpec) -> dict[str, list[int]]:
    """Chunk and file for a new episode: past every file any episode uses, in the last chunk."""
    used = [tuple(f) for e in entries for f in (e.files or {}).values()]
    chunk, file = max(used) if used else (0, -1)
    chunk, file = (chunk, file + 1) if file + 1 < spec.chunks_size else (chunk + 1, 0)
    return {name: [chunk, file] for name in ("data", *spec.cameras)}


def _entry(
    root: Path, row: dict[str, Any], spec: DatasetSpec, info: dict, task_of: dict
) -> EpisodeEntry:
    location = locate(root, row, spec.cameras, spec.fps, info)
    instruction = row["tasks"][0]
    files = {"data": [int(row["data/chunk_index"]), int(row["data/file_index"])]}
    videos = {}
    for camera in spec.cameras:
        key = f"videos/{image_key(camera)}"
        files[camera] = [int(row[f"{key}/chunk_index"]), int(row[f"{key}/file_index"])]
        videos[camera] = [float(row[f"{key}/from_timestamp"]), float(row[f"{key}/to_timestamp"])]
    stats: dict[str, dict[str, list]] = {}
    for name, value in row.items():
        if name.startswith("stats/") and value is not None:
            feature, stat = name[len("stats/") :].rsplit("/", 1)
            stats.setdefault(feature, {})[stat] = value
    return EpisodeEntry(
        episode_index=location.stored_index,
        task=row.get("task_name") or instruction,
        instruction=instruction,
        task_index=int(task_of[instruction]),
        seed=int(row["seed"]) if row.get("seed") is not None else None,
        scene=row.get("scene") or "",
        success=bool(row.get("success", True)),
        length=int(row["length"]),
        dataset_from_index=location.from_index,
        videos=videos,
        stats=stats,
        contact_label=json.loads(row.get("contact_label") or '{"labeler": "sim"}'),
        extras=json.loads(row.get("extras") or "{}"),
        files=files,
    )
