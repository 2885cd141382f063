"""`python -m switchvla.serve --policy CKPT|scripted --port N [--host 127.0.0.1]`: serve one
policy over a websocket, for `eval` and `run` elsewhere as `--policy ws://HOST:PORT`.

The policy is built here, with this command's scene and hydra overrides (its run-time
additions, e.g. `recovery.regrasp.enabled=false`, are this side's), one instance per
connection (a checkpoint is loaded once and kept for the next connection). Messages and the
protocol version: `switchvla/policies/remote/protocol.py`. `--port 0` picks a free port;
the address served is printed on the first line.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.server import Server, ServerConnection, serve

from switchvla import cli
from switchvla.config import AppConfig, group_choices, load_config
from switchvla.errors import UserError
from switchvla.policies.interface import Policy
from switchvla.policies.remote.client import MAX_MESSAGE_BYTES
from switchvla.policies.remote.protocol import (
    ServedMetadata,
    decode_observation,
    encode_output,
    hello,
)
from switchvla.policies.remote.wire import WireError, pack, unpack

log = logging.getLogger(__name__)


class PolicySource:
    """The served policy's instances: `acquire` one for a connection's reset, `release` it
    when the connection ends (a checkpoint's is kept for the next, the expert's dropped)."""

    def __init__(self, spec: str, config: AppConfig) -> None:
        from switchvla.eval.evaluate import policy_identity

        self.spec, self.config = spec, config
        self.scripted = spec == "scripted"
        self._idle: list[Policy] = []
        self._lock = threading.Lock()
        cameras: list[str] = []
        if not self.scripted:
            first = self._load()
            self._idle.append(first)
            cameras = reads_cameras(first)
        self.metadata = ServedMetadata.for_config(
            config,
            policy=spec if self.scripted else _label(spec),
            identity=policy_identity(spec),
            cameras=cameras,
            views=bool(cameras),
        )

    def _load(self) -> Policy:
        from switchvla.policies.loading import load_policy

        return load_policy(self.spec, self.config)

    def acquire(self, current: Policy | None, seed: int | None) -> Policy:
        if self.scripted:
            from robots.pinocchio_model import RobotKinematics
            from switchvla.expert.policy import ExpertPolicy
            from switchvla.expert.solver import PlacoArmSolver

            if current is None:
                config = self.config
                kinematics = RobotKinematics(
                    config.robot, config.scene.world_from_table, config.scene.obstacles()
                )
                solver = PlacoArmSolver(kinematics)
                current = ExpertPolicy(config.robot, config.scene, config.tasks, solver)
            current.seed = int(seed or 0)  # type: ignore[attr-defined]
            return current
        if current is not None:
            return current
        with self._lock:
            if self._idle:
                return self._idle.pop()
        return self._load()

    def release(self, policy: Policy | None) -> None:
        if policy is not None and not self.scripted:
            with self._lock:
                self._idle.append(policy)


def _label(spec: str) -> str:
    from pathlib import Path

    path = Path(spec)
    return path.parent.name if path.suffix == ".pt" else path.name


def reads_cameras(policy: Any) -> list[str]:
    """The cameras a loaded policy reads: an image policy's, or its pose estimator's."""
    from switchvla.runtime.estimated_poses import EstimatedPoses

    model = getattr(getattr(policy, "policy", policy), "config", None)  # a learned policy's
    rgb = model is not None and getattr(model, "observation", None) == "rgb"
    cameras = list(model.cameras) if rgb else []
    estimator = policy.addition(EstimatedPoses) if hasattr(policy, "addition") else None
    if estimator is not None:
        cameras += [c for c in estimator.reader.config.cameras if c not in cameras]
    return cameras


class PolicyServer:
    """A websocket server of one `PolicySource`; each connection runs in its own thread."""

    def __init__(self, source: PolicySource, host: str = "127.0.0.1", port: int = 0) -> None:
        self.source = source
        self._server: Server = serve(
            self._handle, host, port, max_size=MAX_MESSAGE_BYTES, compression=None
        )
        self.host = host
        self.port = int(self._server.socket.getsockname()[1])

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def serve_forever(self) -> None:
        self._server.serve_forever()

    def start(self) -> threading.Thread:
        """Serve in a daemon thread (tests, benchmarks); `shutdown` stops it."""
        thread = threading.Thread(target=self.serve_forever, daemon=True, name="policy-server")
        thread.start()
        return thread

    def shutdown(self) -> None:
        self._server.shutdown()

    def _handle(self, connection: ServerConnection) -> None:
        policy: Policy | None = None
        try:
            connection.send(pack(hello(self.source.metadata)))
            for data in connection:
                reply, policy = self.answer(data, policy)
                connection.send(pack(reply))
        except ConnectionClosed:
            pass
        finally:
            self.source.release(policy)

    def answer(self, data: Any, policy: Policy | None) -> tuple[dict[str, Any], Policy | None]:
        """The reply to one request, and the connection's policy after it."""
        request_id = None
        try:
            request = unpack(data)
            if not isinstance(request, dict):
                raise WireError("a request is a mapping")
            request_id, kind = request.get("id"), request.get("type")
            started = time.perf_counter()
            if kind == "reset":
                policy = self.source.acquire(policy, request.get("seed"))
                policy.reset()
                return _reply("reset", request_id, started), policy
            if kind == "step":
                if policy is None:
                    raise WireError("a step before the first reset")
                observation = decode_observation(request["observation"])
                output = policy.step(observation, str(request["instruction"]))
                reply = _reply("step", request_id, started)
                return reply | {"output": encode_output(output)}, policy
            raise WireError(f"unknown request type {kind!r}; valid: reset, step")
        except (WireError, UserError, KeyError, TypeError, ValueError) as error:
            log.warning("request %s refused: %s", request_id, error)
            return {"type": "error", "id": request_id, "message": cli.one_line(error)}, policy
        except Exception as error:  # a bug in the served policy: keep the trace here
            log.exception("request %s failed", request_id)
            message = f"{type(error).__name__}: {cli.one_line(error)}"
            return {"type": "error", "id": request_id, "message": message}, policy


def _reply(kind: str, request_id: Any, started: float) -> dict[str, Any]:
    return {"type": kind, "id": request_id, "server_ms": (time.perf_counter() - started) * 1e3}


def served_config(spec: str, scene: str, overrides: list[str]) -> AppConfig:
    """The config the policy is built with: as `eval` composes it for a local run."""
    from switchvla.eval.evaluate import policy_overrides

    brought = policy_overrides(spec, overrides, scene)
    render = "false" if spec == "scripted" else "true"
    return load_config([f"scene={scene}", f"sim.render={render}", *brought, *overrides])


def default_scene(spec: str) -> str:
    """A checkpoint's only scene, else workstation1."""
    if spec != "scripted":
        from switchvla.policies.checkpoint import read_checkpoint, resolve_checkpoint

        scenes = read_checkpoint(resolve_checkpoint(spec)).scenes
        if len(scenes) == 1:
            return scenes[0]
    return "workstation1"


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(prog="python -m switchvla.serve", description=__doc__)
    parser.add_argument("--policy", required=True, help="'scripted' or a checkpoint path")
    parser.add_argument("--port", type=cli.integer(0), required=True, help="0: a free port")
    parser.add_argument("--host", default="127.0.0.1", help="0.0.0.0 serves other machines")
    parser.add_argument("--scene", default=None, help="default: the checkpoint's only scene")
    parser.add_argument("overrides", nargs="*", help="hydra overrides for the served policy")
    args = parser.parse_args(argv)
    scene = args.scene or default_scene(args.policy)
    if scene not in group_choices("scene"):
        parser.error(f"unknown scene {scene!r}; valid: {group_choices('scene')}")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    source = PolicySource(args.policy, served_config(args.policy, scene, args.overrides))
    try:
        server = PolicyServer(source, args.host, args.port)
    except OSError as error:
        raise UserError(f"--host {args.host} --port {args.port}: cannot listen ({error})") from None
    print(f"serving {source.metadata.policy} on {scene} at {server.url}", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        server.shutdown()
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
