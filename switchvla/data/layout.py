"""Paths of the LeRobotDataset v3.0 layout (names and templates as LeRobot defines them).

The project writes one episode per data file and per video file: episode `e` lives in chunk
`e // chunks_size`, file `e % chunks_size` (LeRobot's own rule for advancing file indices), so
writing an episode never touches another episode's bytes. Datasets LeRobot packed (several
episodes per file) are read and appended to through `meta/episodes/` (`switchvla/data/locate.py`,
`switchvla/data/packed.py`); new episodes go into files of their own.
"""

from __future__ import annotations

import re
from pathlib import Path

CODEBASE_VERSION = "v3.0"
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
SWITCHVLA_PATH = "meta/switchvla.json"
LOCK_PATH = ".switchvla.lock"

CHUNK_FILE_PATTERN = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE_PATTERN + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE_PATTERN + ".mp4"

#: LeRobot's defaults, recorded in info.json (we never append, so they are only advisory).
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
MAX_CHUNKS_SIZE = 1000  # the templates print three digits

_FILE_RE = re.compile(r"chunk-(\d{3})/file-(\d{3})\.(parquet|mp4)$")


def image_key(camera: str) -> str:
    return f"observation.images.{camera}"


def chunk_file(episode_index: int, chunks_size: int) -> tuple[int, int]:
    return episode_index // chunks_size, episode_index % chunks_size


def data_path(root: Path, chunk: int, file: int) -> Path:
    return root / DATA_PATH.format(chunk_index=chunk, file_index=file)


def video_path(root: Path, camera: str, chunk: int, file: int) -> Path:
    return root / VIDEO_PATH.format(video_key=image_key(camera), chunk_index=chunk, file_index=file)


def data_file(root: Path, episode_index: int, chunks_size: int) -> Path:
    """The data file of episode `episode_index` under the project's one-episode-per-file rule."""
    return data_path(root, *chunk_file(episode_index, chunks_size))


def video_file(root: Path, camera: str, episode_index: int, chunks_size: int) -> Path:
    """The video file of episode `episode_index` under the project's one-episode-per-file rule."""
    return video_path(root, camera, *chunk_file(episode_index, chunks_size))


def episode_index_of_file(path: Path, chunks_size: int) -> int | None:
    """The episode a data or video file holds, from its chunk/file name; None for other files."""
    match = _FILE_RE.search(path.as_posix())
    if match is None:
        return None
    return int(match.group(1)) * chunks_size + int(match.group(2))
