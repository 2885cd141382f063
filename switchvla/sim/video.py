"""MP4 recording of camera images, tiled side by side."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from switchvla.io_utils import atomic_path


def tile(images: dict[str, np.ndarray], order: tuple[str, ...]) -> np.ndarray:
    """The named images side by side, in `order`."""
    return np.concatenate([images[name] for name in order], axis=1)


class VideoRecorder:
    """Collects frames and writes one H.264 MP4 atomically on `save`."""

    def __init__(self, fps: float) -> None:
        self.fps = fps
        self.frames: list[np.ndarray] = []

    def add(self, frame: np.ndarray) -> None:
        self.frames.append(np.ascontiguousarray(frame, dtype=np.uint8))

    def save(self, path: str | Path) -> Path:
        if not self.frames:
            raise ValueError("no frames recorded")
        path = Path(path)
        with atomic_path(path) as tmp:
            # Even sizes keep yuv420p encoders happy; macro_block_size=1 avoids resizing.
            writer = imageio.get_writer(
                tmp,
                format="FFMPEG",
                fps=self.fps,
                codec="libx264",
                quality=7,
                pixelformat="yuv420p",
                macro_block_size=1,
            )
            for frame in self.frames:
                h, w = frame.shape[:2]
                writer.append_data(frame[: h - h % 2, : w - w % 2])
            writer.close()
        return path
