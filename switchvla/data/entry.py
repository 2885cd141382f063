"""One episode's metadata, stored inside its own data file (the parquet footer).

The data file is the episode's commit point: written last, by rename, after its videos. Its
footer carries everything the aggregate metadata needs (task, seed, length, frame range, video
spans, stats, where the contact labels came from), so the dataset's `meta/` can be rebuilt from
the data files alone after a crash, and a data file on disk means a complete episode.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from switchvla.data.atomic import jsonable
from switchvla.data.errors import DatasetError

FOOTER_KEY = b"switchvla.episode"


@dataclass
class EpisodeEntry:
    episode_index: int
    task: str  # task name: with `seed`, the key the collector resumes by
    instruction: str  # the LeRobot "task" string
    task_index: int
    seed: int | None  # None: not recorded (LeRobot's edits drop it); never matches a key
    scene: str
    success: bool
    length: int
    dataset_from_index: int
    videos: dict[str, list[float]]  # camera -> [from_timestamp, to_timestamp] (s)
    stats: dict[str, dict[str, list]]  # feature -> LeRobot stats
    contact_label: dict[str, Any] = field(default_factory=lambda: {"labeler": "sim"})
    extras: dict[str, Any] = field(default_factory=dict)
    #: "data" and each camera -> [chunk, file] where the episode is stored; None: the project's
    #: one-episode-per-file rule (file `episode_index`). Set for datasets in LeRobot's packing.
    files: dict[str, list[int]] | None = None

    @property
    def key(self) -> tuple[str, int] | None:
        """(task name, seed), the collector's resume key; None where the seed is unknown."""
        return None if self.seed is None else (self.task, self.seed)

    @property
    def dataset_to_index(self) -> int:
        return self.dataset_from_index + self.length

    def to_json(self) -> str:
        fields = asdict(self)
        if fields["files"] is None:  # footers of the project's own layout stay as they were
            del fields["files"]
        return json.dumps(fields, default=jsonable)

    @staticmethod
    def from_json(text: str | bytes) -> EpisodeEntry:
        return EpisodeEntry(**json.loads(text))


def with_entry(table: pa.Table, entry: EpisodeEntry) -> pa.Table:
    metadata = dict(table.schema.metadata or {})
    metadata[FOOTER_KEY] = entry.to_json().encode()
    return table.replace_schema_metadata(metadata)


def read_entry(path: Path) -> EpisodeEntry:
    """The entry in a data file's footer; a truncated or foreign file raises `DatasetError`."""
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowException) as error:
        raise DatasetError(path, f"unreadable parquet data file ({error})") from None
    if FOOTER_KEY not in metadata:
        raise DatasetError(path, f"data file has no {FOOTER_KEY.decode()!r} footer entry")
    try:
        return EpisodeEntry.from_json(metadata[FOOTER_KEY])
    except (ValueError, TypeError) as error:
        raise DatasetError(path, f"corrupt episode footer entry ({error})") from None


def read_table(path: Path, columns: list[str] | None = None) -> pa.Table:
    """A parquet table; any pyarrow failure becomes a `DatasetError` naming the file."""
    if not path.is_file():
        raise DatasetError(path, "file missing")
    try:
        return pq.read_table(path, columns=columns)
    except (OSError, pa.ArrowException, KeyError) as error:
        raise DatasetError(path, f"unreadable parquet file ({error})") from None
