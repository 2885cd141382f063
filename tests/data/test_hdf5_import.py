"""LIBERO / robomimic HDF5 demonstrations -> a dataset, contact labels from the gripper."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from switchvla.data.errors import DatasetError
from switchvla.data.hdf5_import import ImportOptions, import_hdf5
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.synthetic import JOINT_NAMES

NAMES = {
    "libero": ("agentview_rgb", "eye_in_hand_rgb", "joint_states", "gripper_states"),
    "robomimic": (
        "agentview_image",
        "robot0_eye_in_hand_image",
        "robot0_joint_pos",
        "robot0_gripper_qpos",
    ),
}
LENGTH, GRASP = 30, (10, 20)


def write_demo_file(path: Path, naming: str, demos: tuple[int, ...] = (0, 1)) -> None:
    top, wrist, joints, gripper = NAMES[naming]
    with h5py.File(path, "w") as file:
        data = file.create_group("data")
        if naming == "libero":
            info = {
                "problem_name": "libero_tabletop_manipulation",
                "language_instruction": "put the bowl on the plate",
            }
            data.attrs["problem_info"] = json.dumps(info)
        for n in demos:
            demo = data.create_group(f"demo_{n}")
            if naming == "robomimic":
                demo.attrs["lang"] = "lift the cube"
            width = np.full(LENGTH, 0.04)
            width[GRASP[0] - 2 : GRASP[0]] = (0.03, 0.02)
            width[GRASP[0] : GRASP[1]] = 0.02
            actions = np.zeros((LENGTH, 7))
            actions[:, -1] = -1.0
            actions[GRASP[0] - 2 : GRASP[1], -1] = 1.0
            obs = demo.create_group("obs")
            obs[joints] = np.linspace(0, 1, LENGTH)[:, None] * np.arange(1, 8) + n
            obs[gripper] = np.stack([width, -width], axis=1)
            frames = np.zeros((LENGTH, 32, 32, 3), np.uint8)
            frames[:, :16] = 200
            obs[top] = frames
            obs[wrist] = frames[:, ::-1]
            demo["actions"] = actions


@pytest.mark.parametrize("naming", ["libero", "robomimic"])
def test_import_converts_demos(tmp_path, naming):
    source = tmp_path / "put_the_bowl_on_the_plate_demo.hdf5"
    write_demo_file(source, naming, demos=(0, 2, 10))
    options = ImportOptions(joint_names=JOINT_NAMES, arm="right", flip_images=True)
    assert import_hdf5([source], tmp_path / "ds", options) == 3

    reader = DatasetReader(tmp_path / "ds")
    assert reader.spec.cameras == ("top", "right_wrist") and reader.fps == 20
    assert [e.seed for e in reader.episodes] == [0, 2, 10]  # natural demo order
    instruction = "put the bowl on the plate" if naming == "libero" else "lift the cube"
    assert reader.tasks == [instruction]
    record = reader.load_episode(1)
    assert record.extras["arm"] == "right"
    np.testing.assert_allclose(
        record.state[:, 7:14], np.linspace(0, 1, LENGTH)[:, None] * np.arange(1, 8) + 2, rtol=1e-6
    )
    np.testing.assert_allclose(record.state[:, 15][GRASP[0]], 0.02)
    assert np.all(record.state[:, 14] == np.float32(0.04))  # the idle arm's gripper: open
    np.testing.assert_allclose(record.action[:-1, :14], record.state[1:, :14])  # next state
    expected = np.zeros(LENGTH, np.int8)
    expected[GRASP[0] : GRASP[1]] = 1
    np.testing.assert_array_equal(record.contact_state, expected)
    assert record.phase.tolist() == [0] * 10 + [1] * 10 + [2] * 10
    assert record.images["top"][0, -1, 0, 0] > 150  # turned 180 degrees: bright rows last
    assert reader.episodes[0].contact_label["labeler"] == "gripper"

    assert import_hdf5([source], tmp_path / "ds", options) == 3  # re-run: no duplicates


def test_import_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(b"not hdf5")
    options = ImportOptions(joint_names=JOINT_NAMES)
    with pytest.raises(DatasetError, match=r"bad\.hdf5"):
        import_hdf5([bad], tmp_path / "ds", options)
    partial = tmp_path / "partial.hdf5"
    with h5py.File(partial, "w") as file:
        file.create_group("data/demo_0/obs")
        file["data/demo_0/actions"] = np.zeros((3, 7))
    with pytest.raises(DatasetError, match=r"partial.hdf5: demo_0/obs has none of"):
        import_hdf5([partial], tmp_path / "ds", options)
