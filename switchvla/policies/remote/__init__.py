"""A policy that runs in another process, environment or machine, reached over a websocket.

`python -m switchvla.serve` serves any policy (`server`); `RemotePolicy` (`client`) is the
`Policy` that `eval` and `run` build for `--policy ws://HOST:PORT`. Messages are msgpack with
numpy arrays packed by `wire`; their shapes and the protocol version are in `protocol`.
"""

from __future__ import annotations

SCHEMES = ("ws://", "wss://")


def is_remote(spec: str | object) -> bool:
    """Is this `--policy` value the address of a policy server?"""
    return isinstance(spec, str) and spec.startswith(SCHEMES)
