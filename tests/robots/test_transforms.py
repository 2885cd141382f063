"""Quaternion yaw: the rotation about the vertical of (w, x, y, z) quaternions, batched."""

from __future__ import annotations

import numpy as np

from robots.transforms import matrix_to_quat_wxyz, quaternion_yaw, rpy_matrix


def test_yaw_of_rotations_made_from_roll_pitch_yaw():
    yaws = np.array([-3.0, -1.2, 0.0, 0.4, 2.9])
    quaternions = np.stack([matrix_to_quat_wxyz(rpy_matrix([0.0, 0.0, y])) for y in yaws])
    assert np.allclose(quaternion_yaw(quaternions), yaws)
    assert np.isclose(quaternion_yaw(-quaternions[1]), yaws[1])  # q and -q: one rotation
    assert quaternion_yaw(quaternions[:, None]).shape == (5, 1)


def test_wrap_angle_gives_the_signed_difference_of_two_headings():
    from robots.transforms import wrap_angle

    turns = wrap_angle([0.1, 2 * np.pi + 0.1, -2 * np.pi - 0.1])
    np.testing.assert_allclose(turns, [0.1, 0.1, -0.1])
    np.testing.assert_allclose(wrap_angle(3.0 - (-3.0)), 6.0 - 2 * np.pi)
