"""What a policy is to the rest of the stack: `reset()` and `step(observation, instruction)`.

A new instruction may arrive at any step: the policy sees it as a changed `instruction`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from switchvla.sim.observation import Observation

BEHAVIORS = ("forward", "rollback", "advance")


@dataclass
class PolicyOutput:
    action: np.ndarray  # (16,) absolute joint targets
    behavior: int  # index into BEHAVIORS
    contact_probability: float  # predicted contact of the acting gripper with the target
    timing_ms: dict[str, float] = field(default_factory=dict)
    info: dict = field(default_factory=dict)


class Policy(Protocol):
    def reset(self) -> None: ...

    def step(self, observation: Observation, instruction: str) -> PolicyOutput: ...


class PolicyWrapper:
    """A policy around another (`self.policy`) that adds one thing at run time. Attributes
    not in `_OWN` are the wrapped policy's, read and set: `wrapper.l_pre = x` sets the wrapped
    policy's state, as tools and tests do on a bare policy."""

    _OWN: tuple[str, ...] = ("policy",)

    def __getattr__(self, name: str) -> Any:
        if name in self._OWN:  # not set yet (copy, unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.policy, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in self._OWN:
            object.__setattr__(self, name, value)
        else:
            setattr(self.policy, name, value)
