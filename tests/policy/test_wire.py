"""The packer the policy server and its client speak: arrays come back as they went."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from switchvla.policies.remote.wire import WireError, pack, unpack


@pytest.mark.parametrize(
    "array",
    [
        np.arange(16, dtype=np.float64),
        np.arange(24, dtype=np.float32).reshape(2, 3, 4),
        np.random.default_rng(0).integers(0, 255, (4, 5, 3), dtype=np.uint8),
        np.array([True, False]),
        np.array(3.5),  # 0-d
        np.zeros((0, 7)),  # empty
        np.arange(6, dtype=">i4").reshape(3, 2),  # big-endian
        np.array([1 + 2j], dtype=np.complex64),
        np.array([b"ab", b"c"]),
    ],
    ids=lambda a: f"{a.dtype.str}{list(a.shape)}",
)
def test_an_array_comes_back_with_its_dtype_shape_and_values(array):
    back = unpack(pack({"x": array}))["x"]
    assert back.dtype == array.dtype and back.shape == array.shape
    np.testing.assert_array_equal(back, array)
    assert back.flags.writeable and back.flags.c_contiguous


def test_a_non_contiguous_view_and_nan_survive_inside_nested_messages():
    image = np.arange(2 * 6 * 4 * 3, dtype=np.float32).reshape(2, 6, 4, 3)
    view = image[:, ::2, 1:, ::-1].transpose(0, 2, 1, 3)  # strided, reversed, transposed
    assert not view.flags.c_contiguous
    pose = np.array([0.1, np.nan, -np.inf, np.inf, 0.0, -0.0, 1e-300])
    message = {"images": {"top": view}, "poses": [pose], "step": np.int64(3), "p": np.float32(0.5)}
    back = unpack(pack(message))
    np.testing.assert_array_equal(back["images"]["top"], view)
    np.testing.assert_array_equal(back["poses"][0], pose)  # NaN equals NaN here
    assert np.signbit(back["poses"][0][5])  # -0.0 kept, bit for bit
    assert back["step"] == 3 and back["p"] == 0.5 and isinstance(back["step"], int)


def test_object_arrays_and_unknown_types_are_refused_when_packing():
    with pytest.raises(TypeError, match="dtype object"):
        pack({"x": np.array([{"a": 1}], dtype=object)})
    with pytest.raises(TypeError, match="cannot send a"):
        pack({"x": object()})


def test_a_malformed_array_entry_or_a_non_msgpack_frame_is_a_wire_error():
    tag = "__ndarray__"
    short = msgpack.packb({tag: True, "dtype": "<f8", "shape": [3], "data": b"\0" * 8})
    with pytest.raises(WireError, match="sent with 8 bytes"):
        unpack(short)
    pickled = msgpack.packb({tag: True, "dtype": "|O", "shape": [1], "data": b"\0" * 8})
    with pytest.raises(WireError, match="bad array entry"):
        unpack(pickled)
    with pytest.raises(WireError, match="text frame"):
        unpack("hello")
    with pytest.raises(WireError, match="not a msgpack message"):
        unpack(b"\xc1")
