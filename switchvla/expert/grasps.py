"""Where and how a parallel gripper takes each kind of target, as grasp-frame poses in the world.

The grasp frame's z axis is the approach direction and its y axis the direction the fingers
close along (the gripper config's `grasp.approach_axis` / `closing_axis` place it in the TCP
frame; the solver converts). Top grasps point z down; the door handle is taken from the front
(z along +x).
"""

from __future__ import annotations

import numpy as np

from robots.transforms import quaternion_yaw, rpy_matrix, wrap_angle
from switchvla.sim.scene_config import ObjectConfig, SlidingDoorConfig


def yaw_of(quaternion_wxyz: np.ndarray) -> float:
    return float(quaternion_yaw(quaternion_wxyz))


def pose(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = position
    return transform


def top_down(yaw: float) -> np.ndarray:
    """TCP pointing down, fingers closing along the horizontal direction at `yaw` + 90 deg."""
    return rpy_matrix([0.0, 0.0, yaw]) @ rpy_matrix([np.pi, 0.0, 0.0])


def closing_yaw(obj: ObjectConfig, object_yaw: float, preferred: float) -> float:
    """Hand yaw that closes the fingers across the object's narrow side, nearest `preferred`.

    Boxes are taken across their local y axis (the configs give the long side as x); round
    objects at any yaw, so the preferred one. Yaw and yaw + pi are the same grasp.
    """
    base = object_yaw if obj.shape == "box" else preferred
    candidates = [base + k * np.pi for k in (-2, -1, 0, 1, 2)]
    return float(min(candidates, key=lambda c: abs(wrap_angle(c - preferred))))


def grasp_height(obj: ObjectConfig, min_height: float) -> float:
    """TCP height above the object's origin for a top grasp: the pads at the object's middle,
    but never so low that the fingertips come near the table: the TCP stays `min_height` (the
    gripper config's `grasp.min_height`) above it."""
    nominal = 0.0
    if obj.shape == "plate":
        _, base_half, rim_height, _ = obj.size
        nominal = base_half + 0.55 * rim_height
    return max(nominal, min_height - obj.half_height)


def plate_rim_point(plate: ObjectConfig, plate_xy: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """The middle of the rim wall on the side of the plate facing `toward` (xy)."""
    radius, _, _, thickness = plate.size
    direction = np.asarray(toward, dtype=float) - plate_xy
    direction /= max(np.linalg.norm(direction), 1e-9)
    return plate_xy + (radius - 0.5 * thickness) * direction


def handle_pose(door: SlidingDoorConfig, door_offset: float, table_height: float) -> np.ndarray:
    """TCP pose grasping the door's vertical handle bar from the front, fingers closing along
    the sliding axis. The approach is +x pitched down by the door's `grasp_pitch`: a Panda
    reaching forward at shoulder height needs its wrist rolled over (joint 5 at its limit)
    to point the hand level, but takes a downward-pitched approach in a relaxed posture."""
    centre = (
        np.asarray(door.closed_xyz)
        + np.asarray(door.handle_offset)
        + door_offset * np.asarray(door.axis)
        + [0.0, 0.0, table_height]
    )
    # Level approach: z (approach) = +x, y (closing) = -world y, x = y cross z = +world z.
    level = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    return pose(rpy_matrix([0.0, door.grasp_pitch, 0.0]) @ level, centre)
