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
from switchvla.policies.common.images import frame_cache_bytes, resize_frames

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


class StackedFrames:
    """The frame caches of several datasets indexed as one (N, cameras, S, S, 3) array."""

    def __init__(self, parts: list[np.ndarray]) -> None:
        if not parts or any(p.shape[1:] != parts[0].shape[1:] for p in parts):
            raise ValueError(f"frame caches of shapes {[p.shape for p in parts]} do not stack")
        self.parts = parts
        self.offsets = np.cumsum([0] + [len(p) for p in parts]).astype(np.int64)
        self.shape = (int(self.offsets[-1]), *parts[0].shape[1:])
        self.dtype = parts[0].dtype

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, index) -> np.ndarray:
        """Frames at an integer index array (read in the order given, best sorted)."""
        index = np.asarray(index, dtype=np.int64)
        if index.ndim != 1:
            raise TypeError("StackedFrames takes a 1-D array of frame indices")
        if len(index) and (index.min() < 0 or index.max() >= len(self)):
            raise IndexError(f"frame index out of range for {len(self)} frames")
        part_of = np.searchsorted(self.offsets, index, side="right") - 1
        out = np.empty((len(index), *self.shape[1:]), dtype=self.dtype)
        for k, part in enumerate(self.parts):
            chosen = part_of == k
            if chosen.any():
                out[chosen] = part[index[chosen] - self.offsets[k]]
        return out


def open_frame_caches(
    readers: list[DatasetReader] | tuple[DatasetReader, ...],
    cameras: list[str],
    size: int,
    folder: str | Path,
    *,
    build: bool = True,
    progress: bool = True,
) -> np.ndarray | StackedFrames:
    """`open_frame_cache` for one dataset (the same file as always) or for each of several
    (in `folder/dataset<i>`), stacked in the union's frame order."""
    if len(readers) == 1:
        return open_frame_cache(readers[0], cameras, size, folder, build=build, progress=progress)
    return StackedFrames(
        [
            open_frame_cache(
                reader, cameras, size, Path(folder) / f"dataset{i}", build=build, progress=progress
            )
            for i, reader in enumerate(readers)
        ]
    )
