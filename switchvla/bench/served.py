"""The served loop's step time: the policy behind a local `switchvla.serve` server on
127.0.0.1, driven closed loop through `RemotePolicy` (what `eval --policy ws://...` runs).

`round_trip_ms_*` is what the loop waits per step on the client (pack, send, the server's
call, reply, unpack); `server_ms_*` is the server's time inside the policy call; their
difference is what serving costs over a local step.
"""

from __future__ import annotations

import time

import numpy as np

from switchvla.bench.timing import summary
from switchvla.policies.interface import Policy
from switchvla.policies.remote.protocol import ServedMetadata

INSTRUCTION = "pick up lemon place on plate"


class OneInstance:
    """A policy source that serves one already built policy (one connection at a time)."""

    def __init__(self, policy: Policy, config) -> None:
        from switchvla.serve import reads_cameras

        self.policy = policy
        self.metadata = ServedMetadata.for_config(
            config, policy="bench", identity="bench", cameras=reads_cameras(policy)
        )

    def acquire(self, current: Policy | None, seed: int | None) -> Policy:
        return self.policy

    def release(self, policy: Policy | None) -> None:
        pass


def served_loop(env, policy: Policy, config, steps: int) -> dict:
    """`steps` closed-loop steps of `policy` served on 127.0.0.1: client round trip and
    server-side time per step (median, p99), and the loop's rate."""
    from switchvla.policies.remote.client import RemotePolicy
    from switchvla.serve import PolicyServer

    server = PolicyServer(OneInstance(policy, config), "127.0.0.1", 0)
    server.start()
    try:
        remote = RemotePolicy(server.url)
        observation = env.reset(0)
        remote.reset()
        for _ in range(3):  # warm-up, untimed
            observation = env.step(remote.step(observation, INSTRUCTION).action)
        remote.round_trip_ms.clear()
        remote.server_ms.clear()
        start = time.perf_counter()
        for _ in range(steps):
            observation = env.step(remote.step(observation, INSTRUCTION).action)
        elapsed = time.perf_counter() - start
    finally:
        server.shutdown()
    round_trip = np.asarray(remote.round_trip_ms)
    inside = np.asarray(remote.server_ms)
    return {
        "round_trip_ms_median": float(np.median(round_trip)),
        "round_trip_ms_p99": float(np.percentile(round_trip, 99)),
        "server_ms_median": float(np.median(inside)),
        "server_ms_p99": float(np.percentile(inside, 99)),
        "overhead_ms": summary(round_trip - inside),
        "loop_hz": steps / elapsed,
        "holds": remote.holds,
        "n": int(round_trip.size),
    }
