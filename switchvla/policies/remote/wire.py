"""msgpack with numpy arrays: every array travels as {dtype, shape, data} and comes back a
writable C-contiguous copy of the same dtype (byte order included), shape and values (NaN too).

Only plain numeric, boolean and byte-string dtypes travel: an object array would need pickle,
which a server must never run on what a client sends (or the other way round).
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

ARRAY_TAG = "__ndarray__"
_KINDS = "biufcS"  # bool, int, uint, float, complex, bytes


class WireError(ValueError):
    """A message that is not msgpack, or an array entry that does not describe an array."""


def _packable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in _KINDS or value.dtype.fields is not None:
            raise TypeError(f"cannot send a numpy array of dtype {value.dtype}")
        return {
            ARRAY_TAG: True,
            "dtype": value.dtype.str,
            "shape": list(value.shape),
            "data": np.ascontiguousarray(value).tobytes(),
        }
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    raise TypeError(f"cannot send a {type(value).__name__}")


def _array(entry: dict) -> Any:
    if entry.get(ARRAY_TAG) is not True:
        return entry
    try:
        dtype = np.dtype(entry["dtype"])
        shape = tuple(int(n) for n in entry["shape"])
        data = entry["data"]
    except (KeyError, TypeError, ValueError) as error:
        raise WireError(f"bad array entry ({error})") from None
    if dtype.kind not in _KINDS or not isinstance(data, bytes) or min(shape, default=0) < 0:
        raise WireError(f"bad array entry (dtype {dtype}, shape {shape})")
    if len(data) != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise WireError(f"array of shape {shape} and dtype {dtype} sent with {len(data)} bytes")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()


def pack(message: Any) -> bytes:
    """`message` (dicts, lists, numbers, text, bytes, None, numpy arrays) as msgpack bytes."""
    return msgpack.packb(message, default=_packable, use_bin_type=True)


def unpack(data: bytes | str) -> Any:
    """The message `pack` made; a `WireError` for anything else."""
    if not isinstance(data, bytes):
        raise WireError("a text frame, not a msgpack message")
    try:
        return msgpack.unpackb(data, object_hook=_array, raw=False, strict_map_key=False)
    except WireError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException) as error:
        raise WireError(f"not a msgpack message ({error})") from None
