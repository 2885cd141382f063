"""H.264 MP4 per camera and episode (imageio-ffmpeg), and decoding it back with checks."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from switchvla.data.errors import DatasetError

#: x264 constant rate factor: 0 lossless, 23 the default; 17 is visually lossless at 128².
DEFAULT_CRF = 17


def encode_video(frames: np.ndarray, path: Path, fps: int, crf: int = DEFAULT_CRF) -> None:
    """Write (T, H, W, 3) uint8 frames as H.264/yuv420p; `path` should be a staging path."""
    writer = imageio.get_writer(
        path,
        format="FFMPEG",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,  # never resize: the spec keeps sizes even
        quality=None,
        ffmpeg_log_level="error",
        ffmpeg_params=["-crf", str(crf), "-preset", "veryfast", "-movflags", "+faststart"],
    )
    try:
        for frame in frames:
            writer.append_data(np.ascontiguousarray(frame, dtype=np.uint8))
    finally:
        writer.close()


def decode_video(
    path: Path,
    expected_frames: int,
    frame_shape: tuple[int, int, int],
    first_frame: int = 0,
    whole_file: bool = True,
) -> np.ndarray:
    """An episode's frames: `expected_frames` from `first_frame` on (its segment of a video
    file several episodes share); a missing, truncated or wrong-sized file is a DatasetError.

    The reader is iterated (its `len()` is inf for ffmpeg streams), frames before the segment
    are skipped (exact, unlike seeking by time) and it stops after the segment. A file holding
    only this episode (`whole_file`) must end with it: a frame more is an error too.
    """
    if not path.is_file():
        raise DatasetError(path, "video file missing")
    frames: list[np.ndarray] = []
    try:
        reader = imageio.get_reader(path, format="FFMPEG")
        try:
            for position, frame in enumerate(reader):
                if position < first_frame:
                    continue
                frames.append(frame)
                if len(frames) > expected_frames or (
                    not whole_file and len(frames) == expected_frames
                ):
                    break
        finally:
            reader.close()
    except (OSError, RuntimeError, ValueError, IndexError, StopIteration) as error:
        raise DatasetError(path, f"cannot decode video ({str(error).splitlines()[0]})") from None
    if len(frames) != expected_frames:
        where = f" from frame {first_frame}" if first_frame else ""
        raise DatasetError(
            path, f"video has {len(frames)} frames{where}, the episode {expected_frames}"
        )
    if frames[0].shape != frame_shape:
        raise DatasetError(path, f"video frames are {frames[0].shape}, expected {frame_shape}")
    return np.stack(frames)
