"""The documented commands run and print what they promise."""

import json
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, timeout=300, check=False
    )


def one_task_scenario(folder: Path, name: str, task: str) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\ntasks: [{task}]\nswitches: []\nseed: 2\n")
    return path


def mp4_frames(path: Path) -> list:
    reader = imageio.get_reader(str(path), format="FFMPEG")
    return [frame for frame in reader]  # list(reader) asks len(): inf for an MP4 stream


def test_doctor_reports_backend_scenes_and_fk_agreement():
    result = run("switchvla.doctor", "--json", "--fk-samples", "50")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["render_backend"] == "egl"
    assert set(report["scenes"]) >= {"workstation1", "workstation2"}
    assert all(scene["ok"] for scene in report["scenes"].values())
    assert report["fk_max_error_m"] <= 1e-3 and report["fk_max_error_rad"] <= 1e-2


def test_run_scripted_writes_an_annotated_video_and_a_summary(tmp_path: Path):
    scenario = one_task_scenario(tmp_path, "one", "red_gum_to_plate")
    out = tmp_path / "out"
    result = run(
        "switchvla.run",
        "--scene",
        "workstation2",
        "--policy",
        "scripted",
        "--scenario",
        str(scenario),
        "--changes-only",
        "--video-scale",
        "1",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    assert str(out) in result.stdout
    assert "forward" in result.stdout  # per-step decisions are printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is True and summary["stages"][0]["task"] == "red_gum_to_plate"
    assert summary["unsafe_commands_executed"] == 0 and summary["collisions"] == 0
    assert len(summary["behaviors"]) == summary["steps"] > 0
    frames = mp4_frames(out / "demo.mp4")
    assert len(frames) == summary["steps"]
    assert frames[0].shape[1] == 3 * 128 and frames[0].shape[0] > 128  # cameras + banner


def test_run_names_a_missing_checkpoint(tmp_path: Path):
    result = run("switchvla.run", "--scene", "workstation1", "--policy", str(tmp_path / "none"))
    assert result.returncode != 0
    assert "no such checkpoint" in result.stderr


def test_run_rejects_an_unknown_scene():
    result = run("switchvla.run", "--scene", "kitchen")
    assert result.returncode == 2
    assert "valid: ['workstation1', 'workstation2']" in result.stderr


def test_bench_sim_prints_the_real_time_factor():
    result = run("switchvla.bench", "sim", "--json", "--steps", "10")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    for key in ("real_time_factor", "physics_step_ms_median", "image_ms_median"):
        assert report[key] > 0


def test_bench_lists_its_suites():
    result = run("switchvla.bench", "--help")
    assert result.returncode == 0
    assert "sim" in result.stdout and "safety" in result.stdout


def test_eval_writes_tables_logs_annotated_videos_and_resumes(tmp_path: Path):
    scenario = one_task_scenario(tmp_path, "gum", "red_gum_to_plate")
    out = tmp_path / "eval"
    args = (
        "switchvla.eval",
        "--scene",
        "workstation2",
        "--policy",
        "scripted",
        "--scenario",
        str(scenario),
        "--trials",
        "2",
        "--videos",
        "1",
        "--out",
        str(out),
        "--json",
    )
    result = run(*args)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["trials"] == 2 and summary["success"] == {"none": 1.0}
    assert summary["unsafe_commands_executed"] == 0 and summary["collisions"] == 0
    logs = sorted((out / "trials" / "gum").glob("*.json"))
    assert len(logs) == 2
    log = json.loads(logs[0].read_text())["log"]
    assert {"behavior", "contact_probability", "filter_active"} <= set(log[0])
    assert (out / "table_cases.md").is_file() and (out / "failures.png").is_file()
    frames = mp4_frames(out / "videos" / "gum-000.mp4")
    assert len(frames) == len(log) and frames[0].shape[0] > 128  # cameras + banner
    stamp = logs[0].stat().st_mtime_ns
    again = run(*args)  # everything is on disk: nothing runs again
    assert again.returncode == 0 and json.loads(again.stdout)["trials"] == 2
    assert logs[0].stat().st_mtime_ns == stamp
