"""Run-time additions around any policy, composed through two explicit hooks.

An `Addition` sees each step twice: `observe` before the policy (it may replace what the
policy sees, e.g. object poses read off the images) and `act` after it (it may change the
command or ask the policy to drop its plan, e.g. reopen an empty grasp). `ComposedPolicy`
calls every addition's `observe` in order, the policy, then every `act` in order, and is
itself a `Policy`. Nothing is forwarded implicitly: the learned policy is `.policy`, an
addition is `.addition(Kind)`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TypeVar

from switchvla.policies.interface import Policy, PolicyOutput
from switchvla.sim.observation import Observation

A = TypeVar("A", bound="Addition")


class Addition:
    """One thing added at run time; the defaults leave the step as it was."""

    #: The key of this addition's time in `PolicyOutput.timing_ms` (ms spent in `observe`).
    name: str = "addition"

    def reset(self) -> None:
        """A new episode starts."""

    def observe(self, observation: Observation, recorded: Observation) -> Observation:
        """What the policy sees: `observation` as the additions before this one left it.
        `recorded` is the environment's observation, for diagnostics only (it holds the
        simulator's privileged state)."""
        return observation

    def act(
        self, observation: Observation, instruction: str, output: PolicyOutput, policy: Policy
    ) -> PolicyOutput:
        """The output after the policy (`observation`: what the policy saw)."""
        return output


class ComposedPolicy:
    """`policy` with `additions` around it, applied in order."""

    def __init__(self, policy: Policy, additions: Sequence[Addition]) -> None:
        self.policy = policy
        self.additions = tuple(additions)

    def addition(self, kind: type[A]) -> A | None:
        """The first addition of type `kind`, or None."""
        return next((a for a in self.additions if isinstance(a, kind)), None)

    def reset(self) -> None:
        self.policy.reset()
        for addition in self.additions:
            addition.reset()

    def observed(self, recorded: Observation) -> tuple[Observation, dict[str, float]]:
        """What the policy sees this step and each `observe` hook's time in ms (the hooks
        keep state within an episode: one call a frame)."""
        seen, timing = recorded, {}
        for addition in self.additions:
            started = time.perf_counter()
            seen = addition.observe(seen, recorded)
            timing[addition.name] = timing.get(addition.name, 0.0) + (
                time.perf_counter() - started
            ) * 1e3
        return seen, timing

    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        seen, timing = self.observed(observation)
        output = self.policy.step(seen, instruction)
        for addition in self.additions:
            output = addition.act(seen, instruction, output, self.policy)
        output.timing_ms.update(timing)
        output.timing_ms["step"] = output.timing_ms.get("step", 0.0) + sum(timing.values())
        return output
