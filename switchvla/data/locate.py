"""Where an episode's rows and video frames are, from its row of `meta/episodes/` (LeRobot v3.0).

LeRobot packs several episodes into one data file and one video file per camera, and its
edits (deleting, merging episodes) move them between files; only the episodes table says where
each one is: `data/chunk_index` + `data/file_index` name its data file, the `episode_index`
column of that file picks its rows, and `videos/<key>/{chunk,file}_index` with
`from_timestamp` name its video file and the first frame of its segment there. A dataset the
project wrote (one episode per file, from_timestamp 0) is the special case.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from switchvla.data.layout import DATA_PATH, VIDEO_PATH, image_key


@dataclass(frozen=True)
class VideoSegment:
    path: Path
    first_frame: int  # the episode's first frame in the (shared) video file


@dataclass(frozen=True)
class EpisodeLocation:
    stored_index: int  # the `episode_index` the data file's rows carry
    data_path: Path
    from_index: int  # `dataset_from_index` as stored (may have gaps after LeRobot's edits)
    videos: dict[str, VideoSegment]  # camera -> segment


def locate(
    root: Path,
    row: dict[str, Any],
    cameras: tuple[str, ...],
    fps: int,
    info: dict[str, Any],
) -> EpisodeLocation:
    """The location an episodes-table row gives; KeyError/TypeError for a missing entry."""
    data_template = info.get("data_path") or DATA_PATH
    video_template = info.get("video_path") or VIDEO_PATH
    data_path = root / data_template.format(
        chunk_index=int(row["data/chunk_index"]), file_index=int(row["data/file_index"])
    )
    videos = {}
    for camera in cameras:
        key = image_key(camera)
        path = root / video_template.format(
            video_key=key,
            chunk_index=int(row[f"videos/{key}/chunk_index"]),
            file_index=int(row[f"videos/{key}/file_index"]),
        )
        start = float(row.get(f"videos/{key}/from_timestamp") or 0.0)
        videos[camera] = VideoSegment(path, int(round(start * fps)))
    return EpisodeLocation(
        stored_index=int(row["episode_index"]),
        data_path=data_path,
        from_index=int(row["dataset_from_index"]),
        videos=videos,
    )
