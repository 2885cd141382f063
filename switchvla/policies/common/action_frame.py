"""Which frame the action chunk is predicted in: absolute joint targets, or targets relative
to the joints at the chunk's start.

With `relative_actions` the arm joints of a chunk are predicted as offsets from the state the
chunk was planned at (the grippers stay absolute: an opening is a width, not a motion). A
policy that has to output an absolute joint configuration must map pixels to all seven joint
angles to within the grasp tolerance; an offset only has to say which way and how far from
where the arm is, and each new chunk starts again from the measured joints. Measured on
workstation1 it did worse than absolute targets (docs/experiments/12-relative-actions.md).
"""

from __future__ import annotations

import numpy as np


def relative_mask(action_dim: int, absolute_dims: list[int] | tuple[int, ...]) -> np.ndarray:
    """(action_dim,) 1.0 where an action is an offset from the state, 0.0 where absolute."""
    mask = np.ones(action_dim)
    for dim in absolute_dims:
        if not 0 <= dim < action_dim:
            raise ValueError(f"absolute action dim {dim} outside [0, {action_dim})")
        mask[dim] = 0.0
    return mask


def mask_of(config) -> np.ndarray | None:
    """A `SwitchVLAConfig`'s relative mask, or None where it predicts absolute targets."""
    if not config.relative_actions:
        return None
    return relative_mask(config.action_dim, config.absolute_action_dims)


def to_relative(actions: np.ndarray, state: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Chunks (..., K, D) of absolute targets -> offsets from `state` (..., D) where masked."""
    return np.asarray(actions) - mask * np.asarray(state)[..., None, :]


def to_absolute(actions: np.ndarray, state: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The inverse of `to_relative`."""
    return np.asarray(actions) + mask * np.asarray(state)[..., None, :]
