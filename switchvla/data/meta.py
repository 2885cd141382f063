"""The aggregate `meta/` of a LeRobot v3.0 dataset, rebuilt from the episodes' entries.

Written file by file, each atomically, `info.json` last: a reader trusts `info.json`'s
`total_episodes` and ignores anything newer, so a crash between two of these writes leaves a
consistent (at most one episode stale) dataset, which the next writer refreshes from disk.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from switchvla.data.atomic import jsonable, staged_path, write_json
from switchvla.data.entry import EpisodeEntry
from switchvla.data.errors import DatasetError
from switchvla.data.layout import (
    CODEBASE_VERSION,
    DATA_FILES_SIZE_IN_MB,
    DATA_PATH,
    EPISODES_PATH,
    INFO_PATH,
    STATS_PATH,
    TASKS_PATH,
    VIDEO_FILES_SIZE_IN_MB,
    VIDEO_PATH,
    chunk_file,
    image_key,
)
from switchvla.data.spec import DatasetSpec
from switchvla.data.stats import aggregate_stats, keep_existing


def task_indices(entries: Sequence[EpisodeEntry]) -> dict[str, int]:
    """Instruction -> task_index, checked to be one-to-one over the episodes."""
    tasks: dict[str, int] = {}
    for entry in entries:
        known = tasks.setdefault(entry.instruction, entry.task_index)
        if known != entry.task_index:
            raise DatasetError(
                INFO_PATH,
                f"instruction {entry.instruction!r} has task_index {known} and {entry.task_index}",
            )
    if sorted(tasks.values()) != list(range(len(tasks))):
        raise DatasetError(
            INFO_PATH, f"task indices {sorted(tasks.values())} are not 0..{len(tasks) - 1}"
        )
    return tasks


def info_dict(spec: DatasetSpec, entries: Sequence[EpisodeEntry], n_tasks: int) -> dict[str, Any]:
    total = len(entries)
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": spec.robot_type,
        "total_episodes": total,
        "total_frames": sum(e.length for e in entries),
        "total_tasks": n_tasks,
        "chunks_size": spec.chunks_size,
        "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
        "fps": spec.fps,
        "splits": {"train": f"0:{total}"} if total else {},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "features": spec.features(),
    }


def episodes_table(spec: DatasetSpec, entries: Sequence[EpisodeEntry]) -> pa.Table:
    rows = []
    for entry in entries:
        files = entry.files or {}
        chunk, file = files.get("data") or chunk_file(entry.episode_index, spec.chunks_size)
        row: dict[str, Any] = {
            "episode_index": entry.episode_index,
            "tasks": [entry.instruction],
            "length": entry.length,
            "data/chunk_index": chunk,
            "data/file_index": file,
            "dataset_from_index": entry.dataset_from_index,
            "dataset_to_index": entry.dataset_to_index,
        }
        for camera in spec.cameras:
            key = image_key(camera)
            start, stop = entry.videos[camera]
            v_chunk, v_file = files.get(camera) or (chunk, file)
            row[f"videos/{key}/chunk_index"] = v_chunk
            row[f"videos/{key}/file_index"] = v_file
            row[f"videos/{key}/from_timestamp"] = float(start)
            row[f"videos/{key}/to_timestamp"] = float(stop)
        row["meta/episodes/chunk_index"] = 0
        row["meta/episodes/file_index"] = 0
        for feature, stats in entry.stats.items():
            for name, value in stats.items():
                row[f"stats/{feature}/{name}"] = value
        row.update(
            {
                "task_name": entry.task,
                "seed": entry.seed,
                "success": entry.success,
                "scene": entry.scene,
                "contact_label": json.dumps(entry.contact_label, default=jsonable),
                "extras": json.dumps(entry.extras, default=jsonable),
            }
        )
        rows.append(row)
    return pa.Table.from_pylist(rows)


def write_meta(root: Path, spec: DatasetSpec, entries: Sequence[EpisodeEntry]) -> None:
    """Rewrite episodes, tasks, stats, then info.json, from the complete episodes' entries."""
    tasks = task_indices(entries)
    if entries:
        table = episodes_table(spec, entries)
        with staged_path(root, root / EPISODES_PATH) as tmp:
            pq.write_table(table, tmp)
        ordered = sorted(tasks, key=tasks.__getitem__)
        frame = pd.DataFrame(
            {"task_index": [tasks[t] for t in ordered]}, index=pd.Index(ordered, name="task")
        )
        with staged_path(root, root / TASKS_PATH) as tmp:
            frame.to_parquet(tmp)
        stats = keep_existing(aggregate_stats(e.stats for e in entries), _old_stats(root))
        write_json(root, root / STATS_PATH, stats)
    write_json(root, root / INFO_PATH, info_dict(spec, entries, len(tasks)))


def _old_stats(root: Path) -> dict[str, Any]:
    """The stats.json being replaced ({} if none or unreadable: it is rebuilt anyway)."""
    try:
        old = json.loads((root / STATS_PATH).read_text())
    except (OSError, ValueError):
        return {}
    return old if isinstance(old, dict) else {}
