"""`eval --policy ws://...`: a policy served on 127.0.0.1 gives the trials the local policy
gives on the same seeds; a late server holds the robot through the filter and the report
says so; a server that is gone, or of another kind or protocol, is one error line."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from websockets.sync.server import serve

from switchvla.config import load_config
from switchvla.eval.__main__ import main as eval_main
from switchvla.policies.interface import PolicyOutput
from switchvla.policies.remote.client import RemotePolicy
from switchvla.policies.remote.protocol import RemotePolicyError, ServedMetadata
from switchvla.policies.remote.wire import pack
from switchvla.serve import PolicyServer, PolicySource, served_config

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def evaluate(
    policy: str, scene: str, scenario: Path, out: Path, *overrides: str, trials: int = 2
) -> list[dict]:
    argv = ["--scene", scene, "--policy", policy, "--scenario", str(scenario)]
    argv += ["--trials", str(trials)]
    argv += ["--videos", "0", "--out", str(out), "--json", *overrides]
    assert eval_main(argv) in (0, 1)
    return [json.loads(p.read_text()) for p in sorted(out.glob("trials/*/*.json"))]


def outcome(record: dict) -> tuple:
    stages = [(s["task"], s["reached"], s["switch_step"], s["success"]) for s in record["stages"]]
    return record["seed"], record["success"], record["failure"], record["steps"], stages


def scenario_file(folder: Path, text: str) -> Path:
    path = folder / "scenario.yaml"
    path.write_text(text)
    return path


@pytest.fixture
def served():
    servers = []

    def start(source) -> PolicyServer:
        server = PolicyServer(source)
        server.start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.shutdown()


def test_a_served_expert_gives_the_local_trials_on_the_same_seeds(tmp_path, served, capsys):
    server = served(PolicySource("scripted", served_config("scripted", "workstation2", [])))
    scenario = scenario_file(
        tmp_path, "name: gum\ntasks: [red_gum_to_plate, tissue_to_plate]\nswitches: [mid]\n"
    )
    local = evaluate("scripted", "workstation2", scenario, tmp_path / "local")
    remote = evaluate(server.url, "workstation2", scenario, tmp_path / "remote")
    assert [outcome(r) for r in remote] == [outcome(r) for r in local]
    assert all(r["stages"][0]["switch_step"] for r in remote)  # the switch happened
    assert [s["behavior"] for s in remote[0]["log"]] == [s["behavior"] for s in local[0]["log"]]
    assert remote[0]["policy"] == "served scripted"
    summary = json.loads((tmp_path / "remote" / "summary.json").read_text())
    assert summary["policy_holds"] == 0 and summary["policy"].startswith("scripted@ws://")
    # the run's speed: trials it ran, their wall time and the median trial's
    speed = summary["throughput"]
    assert speed["trials_run"] == len(remote) and speed["wall_s"] > 0
    assert speed["trials_per_minute"] == pytest.approx(60 * len(remote) / speed["wall_s"], rel=0.01)
    assert 0 < speed["trial_wall_s_median"] <= speed["wall_s"]


@pytest.mark.slow
def test_a_served_checkpoint_gives_the_local_trials_step_for_step(tmp_path, served):
    """The shipped camera policy: images, joints and poses cross the wire unchanged, its views
    come from the served metadata, and every step's decision matches the local one."""
    shipped = str(ROOT / "checkpoints" / "workstation1")
    source = PolicySource(shipped, served_config(shipped, "workstation1", []))
    assert source.metadata.cameras and source.metadata.wrist_camera is not None
    server = served(source)
    task = load_config(["scene=workstation1"]).tasks[0].name
    scenario = scenario_file(tmp_path, f"name: one\ntasks: [{task}]\nswitches: []\n")
    short = "criteria.stage_timeout_s=2"
    local = evaluate(shipped, "workstation1", scenario, tmp_path / "local", short, trials=1)
    remote = evaluate(server.url, "workstation1", scenario, tmp_path / "remote", short, trials=1)
    assert [outcome(r) for r in remote] == [outcome(r) for r in local]
    for mine, theirs in zip(remote, local, strict=True):
        for a, b in zip(mine["log"], theirs["log"], strict=True):
            for key in ("behavior", "contact_probability", "target_offset_m"):
                assert a[key] == b[key], (key, a["step"])
            assert a["target_estimate_error_m"] == b["target_estimate_error_m"]


class SlowStill:
    """Holds still (proposes the measured joints), sleeping `delay_s` on every third step."""

    def __init__(self, delay_s: float) -> None:
        self.delay_s, self.steps = delay_s, 0

    def reset(self) -> None:
        self.steps = 0

    def step(self, observation, instruction) -> PolicyOutput:
        self.steps += 1
        if self.steps % 3 == 0:
            time.sleep(self.delay_s)
        action = np.array(observation.joint_positions, copy=True)
        return PolicyOutput(action, 0, 0.0, {"step": 0.1}, {"n": self.steps})


class SlowSource:
    def __init__(self, config, delay_s: float) -> None:
        self.delay_s = delay_s
        self.metadata = ServedMetadata.for_config(config, "slow", "slow", cameras=[])

    def acquire(self, current, seed):
        return current or SlowStill(self.delay_s)

    def release(self, policy) -> None:
        pass


def test_a_late_reply_holds_the_robot_through_the_filter_and_the_report_says_so(
    tmp_path, served, capsys
):
    config = load_config(["scene=workstation2", "sim.render=false"])
    server = served(SlowSource(config, delay_s=0.4))
    policy = RemotePolicy(f"{server.url}?timeout_s=0.15", seed=0)
    from switchvla.sim.env import WorkstationEnv

    env = WorkstationEnv.from_config(config)
    observation = env.reset(0)
    policy.reset()
    first, second = (policy.step(observation, "x") for _ in range(2))
    assert "policy_hold" not in first.info and first.info["n"] == 1
    held = policy.step(observation, "x")  # the server sleeps on its third step
    assert held.info["policy_hold"].endswith("within 0.15 s: holding the last target")
    np.testing.assert_array_equal(held.action, second.action)  # the last target it sent
    env.step(held.action)  # the filter checks a hold as any proposal
    assert env.last_filter_report is not None and not env.last_filter_report.fault
    again = policy.step(observation, "x")  # its predecessor is still out: no new request
    assert "policy_hold" in again.info
    time.sleep(0.4)
    late = policy.step(observation, "x")  # the late reply is dropped, this one answered
    assert "policy_hold" not in late.info and late.info["n"] == 4
    assert late.timing_ms["round_trip"] >= late.timing_ms["server"] >= 0
    assert policy.holds == 2
    env.close()

    scenario = scenario_file(tmp_path, "name: still\ntasks: [red_gum_to_plate]\nswitches: []\n")
    argv = ["--scene", "workstation2", "--policy", f"{server.url}?timeout_s=0.15"]
    argv += ["--scenario", str(scenario), "--trials", "1", "--videos", "0"]
    argv += ["--out", str(tmp_path / "eval"), "criteria.stage_timeout_s=1"]
    assert eval_main(argv) == 1  # holding still is a halt
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["policy_holds"] > 0 and summary["unsafe_commands_executed"] == 0
    assert f"steps held for a late policy reply: {summary['policy_holds']}" in out
    log = json.loads(next((tmp_path / "eval").glob("trials/*/000.json")).read_text())["log"]
    assert sum(bool(step["policy_hold"]) for step in log) == summary["policy_holds"]


def test_a_server_that_is_gone_is_one_error_line(tmp_path, served, capsys):
    scenario = scenario_file(tmp_path, "name: gum\ntasks: [red_gum_to_plate]\nswitches: []\n")
    url = f"ws://127.0.0.1:{free_port()}"
    argv = ["--scene", "workstation2", "--policy", url, "--scenario", str(scenario)]
    assert eval_main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {url}: no policy server answers") and "\n" not in err

    config = load_config(["scene=workstation2", "sim.render=false"])
    server = served(SlowSource(config, delay_s=0.0))
    policy = RemotePolicy(server.url)
    policy.reset()
    server.shutdown()  # gone mid-run: the reconnect fails, one message names the address
    with pytest.raises(RemotePolicyError, match=f"{server.url}: no policy server answers"):
        policy.reset()


def test_another_protocol_version_or_another_server_is_refused_by_name(tmp_path):
    def other_protocol(connection) -> None:
        connection.send(pack({"type": "hello", "server": "switchvla-policy", "protocol": 99}))
        time.sleep(0.5)

    def not_ours(connection) -> None:
        connection.send("hello")
        time.sleep(0.5)

    for handler, message in (
        (other_protocol, "speaks policy protocol 99, this client 1"),
        (not_ours, "is not a SwitchVLA policy server"),
    ):
        with serve(handler, "127.0.0.1", 0) as server:
            threading.Thread(target=server.serve_forever, daemon=True).start()
            url = f"ws://127.0.0.1:{server.socket.getsockname()[1]}"
            with pytest.raises(RemotePolicyError, match=message):
                RemotePolicy(url)
            server.shutdown()


def test_a_bad_address_is_refused_before_connecting():
    for spec, message in (
        ("ws://127.0.0.1", "not ws://HOST:PORT"),
        ("ws://127.0.0.1:9?timeout=1", "unknown options"),
        ("ws://127.0.0.1:9?timeout_s=-1", "timeout_s must be a positive number"),
    ):
        with pytest.raises(RemotePolicyError, match=message):
            RemotePolicy(spec)


def test_the_serve_command_serves_run_and_refuses_a_bad_checkpoint_in_one_line(tmp_path):
    import subprocess
    import sys

    from switchvla.run import main as run_main

    command = [sys.executable, "-m", "switchvla.serve", "--policy", "scripted", "--port", "0"]
    server = subprocess.Popen(
        [*command, "--scene", "workstation2"], stdout=subprocess.PIPE, text=True
    )
    try:
        first = server.stdout.readline()
        assert first.startswith("serving scripted on workstation2 at ws://127.0.0.1:"), first
        url = first.split(" at ")[1].strip()
        scenario = scenario_file(
            tmp_path, "name: gum\ntasks: [red_gum_to_plate]\nswitches: []\nseed: 2\n"
        )
        argv = ["--scene", "workstation2", "--policy", url, "--scenario", str(scenario)]
        argv += ["--no-video", "--out", str(tmp_path / "run"), "sim.render=false"]
        assert run_main(argv) == 0
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
        assert summary["success"] and summary["policy"] == url and summary["policy_holds"] == 0
    finally:
        server.terminate()
        server.wait(timeout=30)
    bad = subprocess.run(
        [*command[:4], str(tmp_path / "none"), "--port", "0"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert bad.stderr.startswith("error: ") and "none" in bad.stderr


def test_the_policy_bench_reports_the_served_round_trip_and_server_time():
    from switchvla.bench.served import served_loop
    from switchvla.sim.env import WorkstationEnv

    config = load_config(["scene=workstation2", "sim.render=false"])
    env = WorkstationEnv.from_config(config)
    figures = served_loop(env, SlowStill(0.0), config, steps=6)
    env.close()
    assert figures["n"] == 6 and figures["holds"] == 0 and figures["loop_hz"] > 0
    assert figures["round_trip_ms_median"] >= figures["server_ms_median"] >= 0
    assert figures["round_trip_ms_p99"] >= figures["round_trip_ms_median"]
