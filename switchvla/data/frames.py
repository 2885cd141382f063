"""Per-frame columns: an `EpisodeRecord`'s arrays <-> one episode's Arrow table.

Vectors are fixed-size lists (what `datasets.Sequence(length=n)` is in Arrow), scalars plain
columns, as LeRobot loads features of shape (n,) and (1,).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from switchvla.data.episode import EpisodeRecord
from switchvla.data.spec import DatasetSpec


def fixed_list(values: np.ndarray, dtype: pa.DataType) -> pa.FixedSizeListArray:
    values = np.asarray(values)
    flat = pa.array(values.reshape(-1), type=dtype)
    return pa.FixedSizeListArray.from_arrays(flat, values.shape[1])


def episode_table(
    episode: EpisodeRecord,
    spec: DatasetSpec,
    *,
    episode_index: int,
    index_from: int,
    task_index: int,
    contact_state_sim: np.ndarray,
) -> pa.Table:
    """The data-file table of one episode; `index` counts frames over the whole dataset."""
    n = episode.length
    frame_index = np.arange(n, dtype=np.int64)
    columns: dict[str, pa.Array] = {
        "observation.state": fixed_list(episode.state, pa.float32()),
        "action": fixed_list(episode.action, pa.float32()),
    }
    if spec.object_names:
        poses = np.concatenate([episode.object_poses[o] for o in spec.object_names], axis=1)
        columns["observation.object_poses"] = fixed_list(poses, pa.float32())
    columns.update(
        {
            "contact_state": pa.array(np.asarray(episode.contact_state, dtype=np.int8)),
            "contact_state_sim": pa.array(np.asarray(contact_state_sim, dtype=np.int8)),
            "phase": pa.array(np.asarray(episode.phase, dtype=np.int8)),
            "gripper_contact": fixed_list(
                np.asarray(episode.gripper_contact, dtype=np.int8), pa.int8()
            ),
            "timestamp": pa.array((frame_index / spec.fps).astype(np.float32)),
            "frame_index": pa.array(frame_index),
            "episode_index": pa.array(np.full(n, episode_index, dtype=np.int64)),
            "index": pa.array(index_from + frame_index),
            "task_index": pa.array(np.full(n, task_index, dtype=np.int64)),
        }
    )
    return pa.table(columns)


def column_array(table: pa.Table, name: str) -> np.ndarray:
    """A column as numpy: (N,) for scalars, (N, D) for (fixed-size or variable) lists."""
    column = table.column(name).combine_chunks()
    if pa.types.is_fixed_size_list(column.type) or pa.types.is_list(column.type):
        flat = pc.list_flatten(column).to_numpy(zero_copy_only=False)
        return flat.reshape(len(column), -1) if len(column) else flat.reshape(0, 0)
    return column.to_numpy(zero_copy_only=False)


def split_object_poses(flat: np.ndarray, object_names: tuple[str, ...]) -> dict[str, np.ndarray]:
    return {name: flat[:, 7 * i : 7 * (i + 1)] for i, name in enumerate(object_names)}
