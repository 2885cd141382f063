"""Raw robot data <-> SwitchVLA's tensors: the one place both training and inference use.

The model reads normalised joints, camera frames resized to `config.image_size` (or the
normalised object poses of a state policy) and instruction tokens, and predicts normalised
action chunks, relative to the joints at the chunk's start where `config.relative_actions`.
Training batches (`training/batches.py`) and the run-time policy (`policy_switchvla.py`) go
through this class, so a change of preprocessing cannot reach one and miss the other.
"""

from __future__ import annotations

import numpy as np

from switchvla.policies.common.action_frame import mask_of, to_absolute, to_relative
from switchvla.policies.common.images import resize_frames
from switchvla.policies.common.language import InstructionEncoder, InstructionTokens
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.switchvla.configuration_switchvla import SwitchVLAConfig


class SwitchVLAProcessor:
    """`stats`: "state", "action" (+ "object_poses" for a state policy), shared by reference:
    the trainer may add stats after this is built."""

    def __init__(self, config: SwitchVLAConfig, stats: dict[str, NormStats]) -> None:
        self.config, self.stats = config, stats
        self.relative = mask_of(config)
        self._encoder: InstructionEncoder | None = None

    # --- observations ---------------------------------------------------------------------
    def state(self, joints: np.ndarray) -> np.ndarray:
        """(..., D) joint positions -> normalised."""
        return self.stats["state"].normalize(joints)

    def object_poses(self, poses: np.ndarray) -> np.ndarray:
        """(..., 7 * objects) poses in `config.object_names` order -> normalised."""
        return self.stats["object_poses"].normalize(poses)

    def pose_vector(self, poses: dict[str, np.ndarray]) -> np.ndarray:
        """Named 7-D poses -> one vector in the order the model reads them."""
        return np.concatenate([poses[name] for name in self.config.object_names])

    def images(self, frames: dict[str, np.ndarray]) -> np.ndarray:
        """Camera name -> (H, W, 3) uint8 frame: (cameras, S, S, 3) in the model's order."""
        missing = [c for c in self.config.cameras if c not in frames]
        if missing:
            raise ValueError(
                f"observation lacks cameras {missing} (has {sorted(frames)}); "
                "the policy needs sim.render and these cameras in sim.cameras"
            )
        size = self.config.image_size
        return np.stack([resize_frames(frames[c], size) for c in self.config.cameras])

    def instructions(self, texts: list[str]) -> InstructionTokens:
        """Instruction strings -> tokens of the model's language encoder (built once)."""
        if self._encoder is None:
            self._encoder = InstructionEncoder(self.config)
        return self._encoder(texts)

    # --- actions ----------------------------------------------------------------------------
    def actions_to_model(self, actions: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """(B, K, D) absolute targets and (B, D) joints at each chunk's start -> the model's
        normalised (relative, where configured) targets."""
        if self.relative is not None:
            actions = to_relative(actions, joints, self.relative)
        return self.stats["action"].normalize(actions)

    def actions_from_model(self, normalised: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """(K, D) predicted chunk and the (D,) joints it was planned at -> absolute targets."""
        actions = self.stats["action"].denormalize(normalised)
        if self.relative is not None:
            actions = to_absolute(actions, joints, self.relative)
        return actions
