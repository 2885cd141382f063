"""What the environment returns each control step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Observation:
    """Images for the policy, joint positions for policy and controller, privileged state for
    labels and checks (never given to the policy in the `rgb` setting).

    - `images`: camera name -> (H, W, 3) uint8
    - `joint_positions`: (16,) measured, in the command order of the robot config
    - `object_poses`: object name -> (7,) position (m) and quaternion (w, x, y, z), world frame
    - `articulations`: joint name -> position (e.g. the sliding door's opening in m)
    - `gripper_contacts`: arm name -> names of the objects its fingers touch
    """

    step: int
    time_s: float
    images: dict[str, np.ndarray]
    joint_positions: np.ndarray
    object_poses: dict[str, np.ndarray]
    articulations: dict[str, float]
    gripper_contacts: dict[str, frozenset[str]]
    info: dict[str, object] = field(default_factory=dict)
