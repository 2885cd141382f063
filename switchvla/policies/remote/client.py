"""`RemotePolicy`: the `Policy` for `--policy ws://HOST:PORT[?timeout_s=T]`.

Each step is one request to the server, timed (`timing_ms`: `round_trip` on the client,
`server` inside the server's policy call, the server policy's own keys as `server.<key>`;
`step` is the round trip, what the loop waited). A reply later than `timeout_s` (default
`DEFAULT_TIMEOUT_S`) makes the step a *hold*: the proposal is the last target the server
sent (the measured joints before the first), which the safety filter checks like any other
(it brakes within its limits), and `info["policy_hold"]` says why. At most one request is in
flight: a step whose predecessor's reply is still out holds without asking again, and a late
reply is dropped when it arrives. A dropped connection is opened again once (the server's
policy starts a new episode: `info["reconnected"]`); a server that is gone, refuses, or
speaks another protocol is a `RemotePolicyError`, one line naming the address.

One connection per address serves a process (`connection_for`), so trials that each build a
`RemotePolicy` reuse it; the server keeps one policy per connection.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np
from websockets.exceptions import ConnectionClosed, WebSocketException
from websockets.sync.client import ClientConnection, connect

from switchvla.policies.interface import PolicyOutput
from switchvla.policies.remote.protocol import (
    RemotePolicyError,
    ServedMetadata,
    decode_output,
    encode_observation,
    read_hello,
)
from switchvla.policies.remote.wire import WireError, pack, unpack
from switchvla.sim.observation import Observation

DEFAULT_TIMEOUT_S = 10.0  # generous: an evaluation waits for a slow policy, it does not race it
OPEN_TIMEOUT_S = 5.0
RESET_TIMEOUT_S = 120.0  # the server may load a checkpoint on a connection's first reset
MAX_MESSAGE_BYTES = 64 * 2**20


class CallTimeout(Exception):
    """No reply within the call's time."""


class ConnectionDropped(Exception):
    """The socket closed under a call."""


@dataclass(frozen=True)
class RemoteAddress:
    url: str  # without the query
    timeout_s: float

    @classmethod
    def parse(cls, spec: str) -> RemoteAddress:
        parts = urlsplit(spec)
        try:
            port = parts.port
        except ValueError:
            port = None
        if parts.scheme not in ("ws", "wss") or not parts.hostname or port is None:
            raise RemotePolicyError(f"--policy {spec}: not ws://HOST:PORT[?timeout_s=T]")
        query = parse_qs(parts.query)
        unknown = sorted(set(query) - {"timeout_s"})
        if unknown:
            raise RemotePolicyError(f"--policy {spec}: unknown options {unknown}; valid: timeout_s")
        try:
            timeout = float(query.get("timeout_s", [DEFAULT_TIMEOUT_S])[-1])
        except ValueError:
            timeout = float("nan")
        if not timeout > 0 or not np.isfinite(timeout):
            raise RemotePolicyError(f"--policy {spec}: timeout_s must be a positive number")
        return cls(parts._replace(query="", fragment="").geturl(), timeout)


class RemoteConnection:
    """One websocket to a policy server: its metadata, and calls matched to their replies."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.socket: ClientConnection | None = None
        self.metadata: ServedMetadata | None = None
        self._next_id = 0
        self._pending: int | None = None  # the id of a request whose reply is still out
        self.open()

    def open(self) -> None:
        """Connect and read the hello; a `RemotePolicyError` when no server of ours answers."""
        self.close()
        try:
            socket = connect(
                self.url,
                open_timeout=OPEN_TIMEOUT_S,
                max_size=MAX_MESSAGE_BYTES,
                compression=None,
                proxy=None,
            ).__enter__()  # a plain connection, closed by `close` (no reconnecting iterator)
        except (OSError, TimeoutError, WebSocketException) as error:
            reason = str(error) or type(error).__name__
            raise RemotePolicyError(f"{self.url}: no policy server answers ({reason})") from None
        try:
            first = unpack(socket.recv(timeout=OPEN_TIMEOUT_S))
        except (TimeoutError, WireError, ConnectionClosed):
            socket.close()
            raise RemotePolicyError(
                f"{self.url} is not a SwitchVLA policy server (no hello within {OPEN_TIMEOUT_S} s)"
            ) from None
        metadata = read_hello(first, self.url)
        if self.metadata is not None and metadata.identity != self.metadata.identity:
            socket.close()
            raise RemotePolicyError(
                f"{self.url} now serves {metadata.identity}, not {self.metadata.identity}"
            )
        self.socket, self.metadata, self._pending = socket, metadata, None

    def close(self) -> None:
        if self.socket is not None:
            self.socket.close()
            self.socket = None

    def call(self, request: dict[str, Any], timeout_s: float) -> dict[str, Any]:
        """The server's reply to `request`; `CallTimeout` after `timeout_s` (an earlier
        request still unanswered uses up the time first), `ConnectionDropped` on a closed
        socket, `RemotePolicyError` for an error reply."""
        if self.socket is None:
            raise ConnectionDropped()
        deadline = time.monotonic() + timeout_s
        try:
            if self._pending is not None:
                self._await(self._pending, deadline)
            self._next_id += 1
            request = {**request, "id": self._next_id}
            self.socket.send(pack(request))
            self._pending = self._next_id
            return self._await(self._next_id, deadline)
        except ConnectionClosed:
            self.socket = None
            raise ConnectionDropped() from None

    def _await(self, wanted: int, deadline: float) -> dict[str, Any]:
        assert self.socket is not None
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise CallTimeout()
            try:
                data = self.socket.recv(timeout=remaining)
            except TimeoutError:
                raise CallTimeout() from None
            try:
                reply = unpack(data)
            except WireError as error:
                raise RemotePolicyError(f"{self.url} sent a bad reply ({error})") from None
            if not isinstance(reply, dict) or reply.get("id") != wanted:
                continue  # the late reply to a call that timed out
            self._pending = None
            if reply.get("type") == "error":
                raise RemotePolicyError(f"{self.url}: the server failed: {reply.get('message')}")
            return reply


_CONNECTIONS: dict[str, RemoteConnection] = {}


def connection_for(url: str) -> RemoteConnection:
    """This process's connection to `url`, opened on first use."""
    connection = _CONNECTIONS.get(url)
    if connection is None or connection.socket is None:
        if connection is not None:
            connection.open()
        else:
            connection = _CONNECTIONS[url] = RemoteConnection(url)
    return connection


def served_metadata(spec: str) -> ServedMetadata:
    connection = connection_for(RemoteAddress.parse(spec).url)
    assert connection.metadata is not None
    return connection.metadata


class RemotePolicy:
    """A served policy behind the `Policy` interface; see the module docstring. `seed` goes
    with every reset (a policy that draws, e.g. the scripted expert, draws as it would here)."""

    def __init__(self, spec: str, seed: int | None = None) -> None:
        self.address = RemoteAddress.parse(spec)
        self.connection = connection_for(self.address.url)
        assert self.connection.metadata is not None
        self.metadata: ServedMetadata = self.connection.metadata
        self.seed = seed
        self.round_trip_ms: list[float] = []
        self.server_ms: list[float] = []
        self.holds = 0
        self._last: PolicyOutput | None = None

    def reset(self) -> None:
        self._last = None
        try:
            self._call({"type": "reset", "seed": self.seed}, RESET_TIMEOUT_S)
        except CallTimeout:
            raise RemotePolicyError(
                f"{self.address.url}: no reply to reset within {RESET_TIMEOUT_S:g} s"
            ) from None

    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        started = time.perf_counter()
        request = {
            "type": "step",
            "instruction": instruction,
            "observation": encode_observation(observation, self.metadata.cameras),
        }
        try:
            reply, reconnected = self._call(request, self.address.timeout_s)
        except CallTimeout:
            return self._hold(observation, started)
        round_trip = (time.perf_counter() - started) * 1e3
        try:
            output = decode_output(reply["output"])
            server = float(reply.get("server_ms", float("nan")))
        except (KeyError, TypeError, ValueError) as error:
            raise RemotePolicyError(f"{self.address.url} sent a bad step reply ({error})") from None
        self.round_trip_ms.append(round_trip)
        self.server_ms.append(server)
        output.timing_ms = {f"server.{key}": v for key, v in output.timing_ms.items()} | {
            "server": server,
            "round_trip": round_trip,
            "step": round_trip,
        }
        if reconnected:
            output.info["reconnected"] = True
        self._last = output
        return output

    def _call(self, request: dict[str, Any], timeout_s: float) -> tuple[dict[str, Any], bool]:
        """The reply, and whether the connection had to be opened again for it."""
        try:
            return self.connection.call(request, timeout_s), False
        except ConnectionDropped:
            pass
        self.connection.open()  # a RemotePolicyError when the server is gone
        try:
            if request["type"] == "step":  # the server's policy is new: a new episode there
                self.connection.call({"type": "reset", "seed": self.seed}, RESET_TIMEOUT_S)
            return self.connection.call(request, timeout_s), True
        except ConnectionDropped:
            raise RemotePolicyError(
                f"{self.address.url}: the policy server dropped the connection again"
            ) from None

    def _hold(self, observation: Observation, started: float) -> PolicyOutput:
        """Keep the last target (the measured joints before any); the filter checks it."""
        self.holds += 1
        last = self._last
        target = last.action if last is not None else observation.joint_positions
        waited = (time.perf_counter() - started) * 1e3
        return PolicyOutput(
            action=np.array(target, copy=True),
            behavior=last.behavior if last is not None else 0,
            contact_probability=last.contact_probability if last is not None else 0.0,
            timing_ms={"step": waited, "round_trip": waited},
            info={
                "policy_hold": f"no reply from {self.address.url} within "
                f"{self.address.timeout_s:g} s: holding the last target"
            },
        )
