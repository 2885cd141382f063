"""Fuzzed command lines end in a valid parse or one `error:` line with exit 2, never a traceback.

Argument lists are drawn from the real flags, numbers in and out of range, unknown flags and
hydra overrides with typos, and fed to each command's parsing and config composition (the part
before any simulator or model is built).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from switchvla import cli
from switchvla.collect import parse_args as collect_args
from switchvla.config import load_config
from switchvla.eval.__main__ import parse_args as eval_args
from switchvla.label import parse_args as label_args
from switchvla.run import parse_args as run_args

NUMBERS = ["0", "-1", "1", "3", "2.5", "nan", "inf", "-inf", "abc", "", "1e9"]
OVERRIDES = [
    "sim.control_hz=15", "sim.control_hz=0", "sim.control_hz=abc", "sim.control_hz=",
    "sim.physics_dt=-1", "sim.image_height=8", "sim.render=maybe", "nonexistent.key=1",
    "+sim.control_hz=3", "~sim.control_hz", "~sim", "sim.cameras=abc", "seed=abc",
    "controller.velocity_factor=2", "controller.solver=nope", "controller.min_distance=3",
    "controller.limits=[velocity,collision]", "scene=kitchen", "scene=workstation2",
    "robot.arms=3", "criteria.halt_s=x", "sim.control_hz=[", "=1", "sim.control_hz=${oops}",
]  # fmt: skip
SHARED = ["--scene", "--out", "--seed", "--debug-not", "--", "-x", "workstation1", "kitchen"]
FLAGS = {
    "run": ["--policy", "scripted", "--scenario", "--video-scale", "--no-video", "--changes-only"],
    "eval": ["--trials", "--workers", "--videos", "--seed-base", "--layouts", "--cases", "--suite",
             "--policy", "scripted", "--json"],
    "collect": ["--episodes-per-task", "--workers", "--max-failures", "--tasks", "fly", "R1.1",
                "--noise-sigma", "--noise-tau", "--prelude-fraction", "--miss-fraction",
                "--region-scale"],
    "label": ["--dataset", "--labeler", "sim", "human", "--window", "--flip-rate", "--json"],
}  # fmt: skip
PARSERS = {"run": run_args, "eval": eval_args, "collect": collect_args, "label": label_args}


def parse_only(name: str, argv: list[str]) -> int:
    """The command's checks before setup: its arguments, then its composed config."""
    args = PARSERS[name](argv)
    overrides = list(getattr(args, "overrides", None) or [])
    if overrides:
        load_config([f"scene={args.scene}", *overrides])
    return cli.EXIT_OK


def command_lines(name: str):
    words = st.sampled_from(SHARED + FLAGS[name] + NUMBERS + OVERRIDES)
    return st.lists(words, max_size=6)


@pytest.mark.parametrize("name", list(PARSERS))
def test_fuzzed_command_lines_parse_or_fail_in_one_line(name, tmp_path_factory, capsys):
    out = str(tmp_path_factory.mktemp("fuzz") / "out")
    required = {"eval": ["--out", out], "collect": ["--out", out], "label": ["--dataset", out]}

    @settings(
        max_examples=12,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )
    @given(command_lines(name))
    def check(words: list[str]) -> None:
        capsys.readouterr()
        argv = [*required.get(name, []), *words]
        code = cli.run_main(lambda a: parse_only(name, a), argv)  # a traceback fails the test
        err = capsys.readouterr().err
        if code == cli.EXIT_OK:
            return
        assert code == cli.EXIT_USAGE, (argv, code, err)
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)

    check()
    assert not Path(out).exists()  # parsing creates nothing
