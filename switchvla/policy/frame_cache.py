"""Every frame of every camera, decoded once and resized to the model's size, in one uint8 file.

Decoding an MP4 per training sample is far too slow; decoding each episode once and keeping
the resized uint8 frames is cheap: the file is memory-mapped, so DDP ranks on one machine
share one copy through the page cache, and a resumed run does not decode again.

Memory: frames x cameras x S x S x 3 bytes. The 200-episode dataset (about 42,000 frames at
~210 per episode) with 3 cameras needs 1.5 GB at 64x64, 3.5 GB at 96x96, 6.2 GB at 128x128
and 19 GB at 224x224: the CPU config uses 64x64.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from switchvla.data.lerobot_reader import DatasetReader
from switchvla.io_utils import atomic_path, write_json
from switchvla.policy.images import frame_cache_bytes, resize_frames

log = logging.getLogger(__name__)


def cache_identity(reader: DatasetReader, cameras: list[str], size: int) -> dict:
    """What the cache was built from; a different dataset or size means a rebuild."""
    return {
        "dataset": str(Path(reader.root).resolve()),
        "num_frames": reader.num_frames,
        "episode_lengths": [e.length for e in reader.episodes],
        "cameras": list(cameras),
        "size": int(size),
    }


def cache_paths(folder: Path, cameras: list[str], size: int) -> tuple[Path, Path]:
    stem = f"frames_{size}px_{'-'.join(cameras)}"
    return folder / f"{stem}.npy", folder / f"{stem}.json"


def open_frame_cache(
    reader: DatasetReader,
    cameras: list[str],
    size: int,
    folder: str | Path,
    *,
    build: bool = True,
    progress: bool = True,
) -> np.ndarray:
    """(N, cameras, S, S, 3) uint8, memory-mapped read-only; built first if missing or stale.

    `build=False` (the non-zero DDP ranks) only opens what rank 0 built.
    """
    folder = Path(folder)
    data_path, meta_path = cache_paths(folder, cameras, size)
    identity = cache_identity(reader, cameras, size)
    if not _is_current(data_path, meta_path, identity):
        if not build:
            raise FileNotFoundError(f"frame cache {data_path} missing or stale (rank 0 builds it)")
        _build(reader, cameras, size, data_path, meta_path, identity, progress)
    frames = np.load(data_path, mmap_mode="r")
    expected = (reader.num_frames, len(cameras), size, size, 3)
    if frames.shape != expected or frames.dtype != np.uint8:
        raise ValueError(f"{data_path}: shape {frames.shape} {frames.dtype}, expected {expected}")
    return frames


def _is_current(data_path: Path, meta_path: Path, identity: dict) -> bool:
    if not (data_path.is_file() and meta_path.is_file()):
        return False
    try:
        return json.loads(meta_path.read_text()) == identity
    except (OSError, ValueError):
        return False


def _build(
    reader: DatasetReader,
    cameras: list[str],
    size: int,
    data_path: Path,
    meta_path: Path,
    identity: dict,
    progress: bool,
) -> None:
    shape = (reader.num_frames, len(cameras), size, size, 3)
    gigabytes = frame_cache_bytes(shape[0], shape[1], size) / 1e9
    log.info("decoding %d frames x %d cameras into %s (%.2f GB)", *shape[:2], data_path, gigabytes)
    meta_path.unlink(missing_ok=True)
    with atomic_path(data_path) as tmp:
        frames = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=shape)
        episodes = tqdm(reader.episodes, desc="decoding videos", disable=not progress)
        for episode in episodes:
            start, stop = episode.from_index, episode.to_index
            for c, camera in enumerate(cameras):
                frames[start:stop, c] = resize_frames(reader.video(episode.index, camera), size)
        frames.flush()
        del frames
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
    write_json(meta_path, identity)
