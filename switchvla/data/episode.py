"""One recorded demonstration, as the collector produces it and the dataset stores it.

Frame t holds the observation at control step t and the action commanded after seeing it
(the safety-filtered absolute joint target executed during step t -> t+1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Phase labels of the task's target object, per frame.
PHASE_PRE_CONTACT, PHASE_IN_CONTACT, PHASE_POST_CONTACT = 0, 1, 2


@dataclass
class EpisodeRecord:
    scene: str
    task: str  # task name, e.g. "lemon_to_plate"
    instruction: str  # the instruction text, e.g. "pick up lemon place on plate"
    seed: int
    fps: float
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8
    state: np.ndarray  # (T, 16) measured joint positions
    action: np.ndarray  # (T, 16) executed joint targets
    contact_state: np.ndarray  # (T,) int8: the acting gripper touches the task's target (sim)
    object_poses: dict[str, np.ndarray]  # object -> (T, 7) position + quaternion (w, x, y, z)
    gripper_contact: np.ndarray  # (T, n_arms) int8: each gripper touches any object
    phase: np.ndarray  # (T,) int8: PHASE_* of the task's target
    success: bool
    extras: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return int(self.state.shape[0])

    def validate(self) -> None:
        """Every per-frame array has the same length and the expected dtype/shape."""
        n = self.length
        checks = {
            "action": self.action.shape == self.state.shape,
            "contact_state": self.contact_state.shape == (n,),
            "gripper_contact": self.gripper_contact.shape[0] == n,
            "phase": self.phase.shape == (n,),
        }
        checks.update(
            {f"images.{k}": v.shape[0] == n and v.dtype == np.uint8 for k, v in self.images.items()}
        )
        checks.update(
            {f"object_poses.{k}": v.shape == (n, 7) for k, v in self.object_poses.items()}
        )
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"episode {self.task}/{self.seed}: inconsistent fields {bad} (T={n})")
