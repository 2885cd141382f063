"""Every entry point: a user's mistake is one line `error: ...` and exit 2, a failed run exit 1.

The commands run in-process through their `main(argv)`; each case stops before (or right after)
the simulator is built, so the file stays fast.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from switchvla import cli
from switchvla.collect import main as collect
from switchvla.eval.__main__ import main as evaluate
from switchvla.run import main as run

REPO = Path(__file__).resolve().parents[1]
WS1 = REPO / "checkpoints" / "workstation1"


def refused(capsys, code: int, *words: str) -> str:
    """The captured stderr is one `error:` line holding `words`, and no traceback."""
    assert code == cli.EXIT_USAGE
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def scenario(folder: Path, extra: str = "") -> Path:
    path = folder / "gum.yaml"
    path.write_text(f"name: gum\ntasks: [red_gum_to_plate]\nswitches: []\nseed: 2\n{extra}")
    return path


def scripted_run(tmp_path: Path, *more: str) -> list[str]:
    return [
        "--scene", "workstation2", "--policy", "scripted", "--scenario", str(scenario(tmp_path)),
        "--no-video", "--changes-only", "--out", str(tmp_path / "out"), *more,
    ]  # fmt: skip


def scripted_eval(tmp_path: Path, *more: str) -> list[str]:
    return [
        "--scene", "workstation2", "--policy", "scripted", "--scenario", str(scenario(tmp_path)),
        "--videos", "0", "--out", str(tmp_path / "eval"), *more,
    ]  # fmt: skip


# --- numbers on the command line ---------------------------------------------------------------
@pytest.mark.parametrize(
    ("flag", "value", "valid"),
    [("--trials", "0", ">= 1"), ("--trials", "-1", ">= 1"), ("--workers", "0", ">= 1"),
     ("--workers", "-3", ">= 1"), ("--trials", "many", "integers >= 1")],
)  # fmt: skip
def test_eval_refuses_counts_out_of_range(tmp_path, capsys, flag, value, valid):
    code = evaluate(scripted_eval(tmp_path, flag, value))
    refused(capsys, code, flag, valid)
    assert not (tmp_path / "eval").exists()


@pytest.mark.parametrize("flag", ["--workers", "--episodes-per-task"])
def test_collect_refuses_counts_out_of_range(tmp_path, capsys, flag):
    refused(capsys, collect(["--out", str(tmp_path / "d"), flag, "0"]), flag, ">= 1")


@pytest.mark.parametrize("entry", [run, collect])
@pytest.mark.parametrize(("value", "says"), [("0", "> 0"), ("abc", "'abc'"), ("nan", "nan")])
def test_control_rate_is_checked_before_setup(tmp_path, capsys, entry, value, says):
    argv = scripted_run(tmp_path) if entry is run else ["--out", str(tmp_path / "d")]
    refused(capsys, entry([*argv, f"sim.control_hz={value}"]), "sim.control_hz", says)


@pytest.mark.parametrize("entry", [run, evaluate, collect])
def test_a_config_key_typo_is_one_line(tmp_path, capsys, entry):
    argv = {
        run: scripted_run(tmp_path),
        evaluate: scripted_eval(tmp_path),
        collect: ["--out", str(tmp_path / "d")],
    }[entry]
    refused(capsys, entry([*argv, "nonexistent.key=1"]), "nonexistent.key")


@pytest.mark.parametrize(
    ("override", "field"),
    [("controller.velocity_factor=abc", "controller.velocity_factor"),
     ("controller.solver=nope", "controller.solver"),
     ("controller.min_distance.self=-1", "controller.min_distance.self"),
     ("seed=abc", "seed")],
)  # fmt: skip
def test_bad_controller_values_are_one_line(tmp_path, capsys, override, field):
    refused(capsys, run([*scripted_run(tmp_path), override]), field)


@pytest.mark.parametrize("entry", [run, evaluate, collect])
def test_out_naming_a_file_is_refused(tmp_path, capsys, entry):
    taken = tmp_path / "taken.txt"
    taken.write_text("mine\n")
    argv = {
        run: scripted_run(tmp_path),
        evaluate: scripted_eval(tmp_path),
        collect: ["--out", str(tmp_path / "d")],
    }[entry]
    argv[argv.index("--out") + 1] = str(taken)
    refused(capsys, entry(argv), "--out", "is a file")
    assert taken.read_text() == "mine\n"


def test_collect_names_the_valid_tasks(tmp_path, capsys):
    line = refused(capsys, collect(["--out", str(tmp_path / "d"), "--tasks", "fly"]), "--tasks")
    assert "'fly'" in line and "lemon_to_plate" in line


# --- files: datasets, checkpoints, scenarios ----------------------------------------------------
@pytest.fixture
def dataset(tmp_path) -> Path:
    from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset

    episodes = [synthetic_episode("lemon_to_plate", seed=s, length=20) for s in (0, 1)]
    return write_synthetic_dataset(tmp_path / "ds", episodes)


def test_a_second_collect_is_refused_by_the_lock(dataset, capsys):
    from switchvla.data.lerobot_writer import DatasetWriter

    holder = DatasetWriter(dataset)  # another collect has it open
    try:
        code = collect(["--out", str(dataset), "--tasks", "lemon_to_plate"])
    finally:
        holder.close()
    refused(capsys, code, "another DatasetWriter has this dataset open")


def test_a_truncated_data_file_is_one_line(dataset, capsys):
    """Read by `label` (a collect resume refuses this synthetic dataset's spec before reading)."""
    from switchvla.label import main as label

    data = dataset / "data" / "chunk-000" / "file-001.parquet"
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    code = label(["--dataset", str(dataset), "--labeler", "gripper", "--dry-run"])
    assert code == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]  # after the progress bar it had drawn
    assert last.startswith("error: ") and "file-001.parquet: unreadable parquet" in last, err


@pytest.mark.parametrize("entry", [run, evaluate])
def test_a_checkpoint_of_the_other_scene_is_one_line(tmp_path, capsys, entry):
    argv = scripted_run(tmp_path) if entry is run else scripted_eval(tmp_path)
    argv[argv.index("--policy") + 1] = str(WS1)
    refused(capsys, entry(argv), "trained on scene 'workstation1'")


def test_a_truncated_pose_estimator_is_one_line(tmp_path, capsys):
    broken = tmp_path / "ws1"
    shutil.copytree(WS1, broken)
    estimator = broken / "pose_estimator.safetensors"
    estimator.write_bytes(estimator.read_bytes()[:100_000])
    argv = ["--scene", "workstation1", "--policy", str(broken), "--no-video"]
    refused(capsys, run([*argv, "--out", str(tmp_path / "out")]), "pose_estimator.safetensors")


@pytest.mark.parametrize("entry", [run, evaluate])
def test_an_object_the_scene_lacks_is_refused_before_setup(tmp_path, capsys, entry):
    argv = scripted_run(tmp_path) if entry is run else scripted_eval(tmp_path)
    scenario(tmp_path, "object_poses: {banana: [0.5, 0.0, 0.0]}\n")
    refused(capsys, entry(argv), "banana", "sandwich")


# --- the verdict is the exit status ---------------------------------------------------------------
def test_run_exits_1_when_the_demo_fails(tmp_path, capsys):
    assert run([*scripted_run(tmp_path), "criteria.stage_timeout_s=0.5"]) == cli.EXIT_FAILED
    assert "failed" in capsys.readouterr().out


def test_eval_exits_1_when_a_trial_fails(tmp_path):
    code = evaluate([*scripted_eval(tmp_path), "--trials", "1", "criteria.stage_timeout_s=0.5"])
    assert code == cli.EXIT_FAILED
    assert (tmp_path / "eval" / "summary.json").is_file()


# --- the helper itself ------------------------------------------------------------------------
def test_debug_shows_the_traceback(tmp_path, monkeypatch):
    from switchvla.errors import ConfigError

    with pytest.raises(ConfigError, match=r"sim\.control_hz"):
        run([*scripted_run(tmp_path), "sim.control_hz=0", "--debug"])
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    with pytest.raises(cli.UsageError, match="--trials"):
        evaluate(scripted_eval(tmp_path, "--trials", "0"))


def test_bugs_keep_their_traceback_and_help_exits_0(capsys):
    @cli.entry_point
    def broken(argv: list[str]) -> int:
        raise ZeroDivisionError("a bug")

    with pytest.raises(ZeroDivisionError):
        broken([])
    assert run(["--help"]) == cli.EXIT_OK
    assert "--debug" in capsys.readouterr().out


def test_mujoco_warnings_write_no_log_file(tmp_path, monkeypatch, caplog):
    import mujoco

    import switchvla.sim.scene  # noqa: F401  (installs the handler)

    monkeypatch.chdir(tmp_path)
    xml = '<mujoco><worldbody><body><freejoint/><geom size=".1"/></body></worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qpos[:] = np.nan
    with caplog.at_level("WARNING", logger="mujoco"):
        mujoco.mj_step(model, data)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert any("unstable" in record.getMessage() for record in caplog.records)


def test_collect_giving_up_on_failed_seeds_is_exit_1_keeping_what_it_recorded(
    tmp_path, capsys, monkeypatch
):
    """More failed seeds than `--max-failures` is the run's verdict (exit 1, one line), not a
    traceback; the dataset's lock is released, so the same command can resume."""
    import switchvla.collect as module

    monkeypatch.setattr(module, "_record", lambda job: (job, None, "the expert missed"))
    out = tmp_path / "ds"
    argv = ["--scene", "workstation1", "--tasks", "R1.1", "--episodes-per-task", "1",
            "--max-failures", "0", "--out", str(out), "sim.image_height=32",
            "sim.image_width=32"]  # fmt: skip
    assert collect(argv) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    expected = (
        "error: lemon_to_plate: more than 0 failed seeds (last: the expert missed); "
        "the 0 episode(s) recorded are kept"
    )
    assert last == expected, err
