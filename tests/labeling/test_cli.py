"""`python -m switchvla.label`: labels written atomically, resumable, reported per task."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from switchvla.data.lerobot_reader import DatasetReader
from switchvla.data.synthetic import synthetic_episode, write_synthetic_dataset
from switchvla.label import main

from .fake_vlm import serve_fake_vlm


@pytest.fixture
def dataset(tmp_path) -> Path:
    episodes = [
        synthetic_episode("lemon_to_plate", 0, 150, segment=(40, 100), task_id="R1.1"),
        synthetic_episode("lemon_to_plate", 1, 150, segment=(40, 100), task_id="R1.1"),
        synthetic_episode("coke_to_plate", 2, 120, arm="left", segment=(40, 80), task_id="R1.2"),
    ]
    return write_synthetic_dataset(tmp_path / "ds", episodes)


def truth(root: Path) -> np.ndarray:
    return DatasetReader(root).arrays.contact_state_sim


def test_report_of_the_ground_truth_is_perfect(dataset, capsys):
    assert main(["--dataset", str(dataset), "--labeler", "sim", "--report"]) == 0
    out = capsys.readouterr().out
    assert "| | R1.1 | R1.2 | Average |" in out
    assert "| accuracy (%) | 100.0 | 100.0 | **100.0** |" in out


def test_labels_replace_contact_state_and_keep_the_truth(dataset, capsys):
    before = truth(dataset)
    args = ["--dataset", str(dataset), "--labeler", "noisy_oracle", "--flip-rate", "1"]
    assert main([*args, "--window", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["labeler"] == "noisy_oracle" and set(report["tasks"]) == {"R1.1", "R1.2"}
    assert report["tasks"]["R1.1"]["frames"] == 300 and report["average_accuracy"] < 0.5

    reader = DatasetReader(dataset)
    np.testing.assert_array_equal(reader.arrays.contact_state_sim, before)
    assert not np.array_equal(reader.arrays.contact_state, before)
    assert reader.episodes[0].contact_label["labeler"] == "noisy_oracle"
    assert reader.episodes[0].contact_label["flip_rate"] == 1.0
    stats = json.loads((dataset / "meta/stats.json").read_text())
    np.testing.assert_allclose(stats["contact_state"]["mean"], [reader.arrays.contact_state.mean()])
    assert not any((dataset / ".tmp").iterdir())

    # The same settings again: every episode is skipped, nothing is rewritten.
    data = dataset / "data/chunk-000/file-000.parquet"
    stamp = data.stat().st_mtime_ns
    assert main([*args, "--window", "1"]) == 0
    assert "3 episodes already labelled" in capsys.readouterr().err
    assert data.stat().st_mtime_ns == stamp

    # Other settings relabel from the kept truth, not from the previous labels.
    assert main(["--dataset", str(dataset), "--labeler", "gripper", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["average_accuracy"] == 1.0
    np.testing.assert_array_equal(DatasetReader(dataset).arrays.contact_state, before)


def test_resume_after_an_interrupted_labeling_run(dataset, capsys):
    args = ["--dataset", str(dataset), "--labeler", "noisy_oracle", "--flip-rate", "0"]
    assert main(args) == 0
    first = pq.read_table(dataset / "data/chunk-000/file-000.parquet")
    # Simulate a kill after episode 0: episode 1 and 2 still carry the old labels' source.
    meta = json.loads(first.schema.metadata[b"switchvla.episode"])
    assert meta["contact_label"]["labeler"] == "noisy_oracle"
    table = pq.read_table(dataset / "data/chunk-000/file-002.parquet")
    metadata = dict(table.schema.metadata)
    entry = json.loads(metadata[b"switchvla.episode"])
    entry["contact_label"] = {"labeler": "sim"}
    metadata[b"switchvla.episode"] = json.dumps(entry).encode()
    pq.write_table(
        table.replace_schema_metadata(metadata), dataset / "data/chunk-000/file-002.parquet"
    )
    assert main(args) == 0  # reopening rebuilds meta/ from the data files
    assert "2 episodes already labelled" in capsys.readouterr().err
    assert DatasetReader(dataset).episodes[2].contact_label["labeler"] == "noisy_oracle"


def test_vlm_through_the_cli_against_the_fake_server(dataset, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FAKE_VLM_KEY", "sk-test")
    with serve_fake_vlm() as fake:
        settings = {"endpoint": fake.url, "api_key_env": "FAKE_VLM_KEY", "window": 1}
        settings["allow_insecure_http"] = True  # the fake server speaks plain http
        (tmp_path / "vlm.yaml").write_text(yaml.safe_dump(settings))
        config = ["--config", str(tmp_path / "vlm.yaml")]
        assert main(["--dataset", str(dataset), "--labeler", "vlm", *config, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["average_accuracy"] > 0.9
    assert len(fake.requests) == 4 + 4 + 3


def test_errors_and_help_from_the_command_line(tmp_path, dataset):
    def run(*args: str) -> subprocess.CompletedProcess:
        command = [sys.executable, "-m", "switchvla.label", *args]
        return subprocess.run(command, capture_output=True, text=True, timeout=60, check=False)

    shown = run("--help")
    assert (
        shown.returncode == 0 and "--flip-rate" in shown.stdout and "noisy_oracle" in shown.stdout
    )
    wrong = run("--dataset", str(dataset), "--labeler", "human")
    assert wrong.returncode == 2
    assert "invalid choice: 'human'" in wrong.stderr and "noisy_oracle" in wrong.stderr
    missing = run("--dataset", str(tmp_path / "nothing"), "--labeler", "sim")
    assert missing.returncode == 2 and "not a dataset" in missing.stderr
    assert missing.stderr.startswith("error: ") and len(missing.stderr.splitlines()) == 1
    assert not (tmp_path / "nothing").exists()  # a mistyped path creates nothing
