"""What a policy is to the rest of the stack: `reset()` and `step(observation, instruction)`.

A new instruction may arrive at any step: the policy sees it as a changed `instruction`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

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


class Replanning(Protocol):
    """A policy that plans ahead (queued chunks, a fed-back contact) and can be told to drop
    the plan: what a run-time addition that overrides the command needs (the regrasp)."""

    def interrupt(self, *, drop_queued: bool, contact: float | None) -> None:
        """Drop the queued predictions (`drop_queued`) and/or set the contact fed back as
        the next previous contact (`contact`; None leaves it)."""
        ...
