"""The open-loop probe: TCP errors near the grasp under the task's own instruction and under
the other tasks of the same arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from experiments import probe
from experiments.probe import ProbeSettings, TcpProbe
from switchvla.config import load_config
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.training.splits import split_episodes

CHECKPOINT = Path(__file__).resolve().parents[2] / "checkpoints" / "workstation1"
WS1 = load_config(["scene=workstation1"])


def test_errors_are_measured_against_the_demonstration_per_instruction(dataset_dir, monkeypatch):
    """A stand-in predictor that returns the demonstration's own action for the task's own
    instruction and that action shifted for a rival's: "own" reads 0, the rival the shift."""
    reader = DatasetReader(dataset_dir)
    ahead, shift = 3, 0.1
    own = {e.instruction: e.task for e in reader.episodes}
    current: dict = {}

    def fake_predict(policy, obs, instruction, ahead_, seed):
        action = current["episode"].action[obs.step + ahead_].astype(float)
        return action if own[instruction] == current["task"] else action + shift

    load_episode = reader.load_episode

    def remember(index, cameras=None):
        episode = load_episode(index, cameras)
        current.update(episode=episode, task=episode.task)
        return episode

    monkeypatch.setattr(probe, "predicted_action", fake_predict)
    monkeypatch.setattr(reader, "load_episode", remember)
    settings = ProbeSettings(episodes_per_task=1, before=(5, 2, 99), ahead=ahead)
    result = TcpProbe(None, WS1, settings).run(reader)
    assert set(result) == {t.name for t in WS1.tasks}
    own = {"own", "own_xy", "follow_x", "follow_y"}
    assert set(result["lemon_to_plate"]["frames_before_5"]) <= {*own, "under coke_to_plate"}
    assert set(result["open_cabinet"]["frames_before_2"]) <= {*own, "under cookie_to_plate"}
    assert all("frames_before_99" not in rows for rows in result.values())  # before frame 0
    for rows in result.values():
        for row in rows.values():
            assert row["own"] == row["own_xy"] == pytest.approx(0.0, abs=1e-9)
            assert "under" in " ".join(row)
            rival = next(v for k, v in row.items() if k not in own)
            assert rival > 0.01  # 0.1 rad on every joint moves the TCP by centimetres


def test_the_shipped_checkpoint_is_probed_end_to_end(dataset_dir, capsys):
    assert probe.main(
        ["--policy", str(CHECKPOINT), "--dataset", str(dataset_dir), "--episodes-per-task",
         "1", "--before", "5", "--ahead", "4"]
    ) == 0  # fmt: skip
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 4 and all("frames_before_5" in line and " cm" in line for line in lines)
    values = [float(cell.split()[-2]) for line in lines for cell in line.split(":")[1].split(",")]
    assert np.isfinite(values).all() and min(values) >= 0.0


def test_bad_settings_name_the_flag(capsys):
    with pytest.raises(SystemExit):
        probe.main(["--policy", "p", "--dataset", "d", "--episodes-per-task", "0"])
    assert "--episodes-per-task must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        probe.main(["--policy", "p", "--dataset", "d", "--split", "held-out",
                    "--holdout-fraction", "1.5"])  # fmt: skip
    assert "--holdout-fraction must lie in (0, 1)" in capsys.readouterr().err


def test_follow_slope_tells_following_from_going_to_the_mean():
    demonstrated = np.array([0.40, 0.43, 0.46, 0.49])
    assert probe.follow_slope(demonstrated, demonstrated) == pytest.approx(1.0)
    assert probe.follow_slope(demonstrated, np.full(4, 0.47)) == pytest.approx(0.0)
    halfway = demonstrated.mean() + 0.5 * (demonstrated - demonstrated.mean()) + 0.01
    assert probe.follow_slope(demonstrated, halfway) == pytest.approx(0.5)  # a bias: no effect
    points = [(np.array([x, 0.2, 0.1]), np.array([x, 0.3, 0.1])) for x in demonstrated]
    assert probe.follow_slopes(points) == {"follow_x": pytest.approx(1.0)}  # y: no spread
    assert probe.follow_slopes(points[:2]) == {}


@pytest.mark.parametrize("split", ["training", "held-out"])
def test_a_split_probes_only_that_side_of_the_trainers_split(dataset_dir, monkeypatch, split):
    reader = DatasetReader(dataset_dir)
    train, held = split_episodes([e.task_index for e in reader.episodes], 0.2, 0)
    assert train and held and not set(train) & set(held)
    loaded: list[int] = []
    load_episode = reader.load_episode

    def remember(index, cameras=None):
        loaded.append(index)
        return load_episode(index, cameras)

    monkeypatch.setattr(reader, "load_episode", remember)
    monkeypatch.setattr(probe, "predicted_action", lambda p, obs, i, ahead, s: obs.joint_positions)
    settings = ProbeSettings(episodes_per_task=5, before=(2,), split=split)
    TcpProbe(None, WS1, settings).run(reader)
    expected = train if split == "training" else held
    assert sorted(loaded) == sorted(reader.episodes[k].index for k in expected)
