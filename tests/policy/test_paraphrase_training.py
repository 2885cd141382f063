"""Training on paraphrases: each sample's instruction is one of its own task's phrasings with
the configured probability, the held-out batches stay canonical, and probability 0 trains
exactly as before."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.policies import families
from switchvla.training.batches import InstructionTable, TrainingData
from switchvla.training.trainer import compose_config, main, path_limits
from tests.policy.helpers import TASKS
from tests.policy.test_train import command

OBJECTS = ["lemon", "plate"]
PHRASINGS = {
    "lemon_to_plate": ["put the lemon on the plate", "now move the lemon onto the dish"],
    "open_cabinet": ["open the cabinet"],
}


def data(dataset_dir, tmp_path, probability: float, phrasings=PHRASINGS) -> TrainingData:
    config = families.make_config("switchvla", "tiny", observation="state", object_names=OBJECTS)
    limits = path_limits(compose_config(["scene=workstation1"]))
    return TrainingData(
        dataset_dir,
        config,
        limits,
        p_cur=0.7,
        cache_dir=tmp_path / "cache",
        phrasings=phrasings,
        paraphrase_probability=probability,
    )


def test_samples_draw_their_own_tasks_phrasings(dataset_dir, tmp_path):
    training = data(dataset_dir, tmp_path, 0.6)
    table = training.instructions
    assert table.texts[: len(TASKS)] == tuple(t[1] for t in TASKS)  # canonical rows first
    assert len(training.tokens()) == len(TASKS) + 3
    task_of_row = {row: task for task, rows in enumerate(table.rows) for row in rows}
    task_of_row.update({task: task for task in range(len(TASKS))})
    rng = np.random.default_rng(0)
    drawn = []
    for _ in range(20):
        batch = training.sample_batch(rng, 16)
        drawn.extend(batch.l_cur.tolist() + batch.l_pre.tolist())
    paraphrased = [row for row in drawn if row >= len(TASKS)]
    assert paraphrased and len(set(paraphrased)) == 3  # every phrasing gets drawn
    # a phrasing row stands for its own task: lemon's rows come only where lemon was drawn
    lemon_rows = set(table.rows[0].tolist())
    assert {task_of_row[r] for r in lemon_rows} == {0}
    for batch in training.eval_batches(32, 16, seed=0):
        assert batch.l_cur.max() < len(TASKS) and batch.l_pre.max() < len(TASKS)


def test_probability_zero_is_the_canonical_run(dataset_dir, tmp_path):
    plain = data(dataset_dir, tmp_path, 0.0, phrasings=None)
    with_book = data(dataset_dir, tmp_path, 0.0)
    a = plain.sample_batch(np.random.default_rng(5), 32)
    b = with_book.sample_batch(np.random.default_rng(5), 32)
    assert np.array_equal(a.l_cur, b.l_cur) and np.array_equal(a.actions, b.actions)


def test_bad_paraphrase_settings_are_refused(dataset_dir, tmp_path):
    with pytest.raises(ValueError, match=r"paraphrase_probability 1.5: must be in \[0, 1\]"):
        data(dataset_dir, tmp_path, 1.5)
    with pytest.raises(ValueError, match=r"phrasings for \['juggle'\], not tasks of the data"):
        data(dataset_dir, tmp_path, 0.5, phrasings={"juggle": ["juggle the lemon"]})
    with pytest.raises(ValueError, match="no phrasings given"):
        data(dataset_dir, tmp_path, 0.5, phrasings={})
    assert InstructionTable.build(data(dataset_dir, tmp_path, 0.0).tasks, {}, 0.0).rows[0].size == 0


def test_a_run_trains_on_the_phrasebook(dataset_dir, tmp_path):
    """`policy.paraphrase_probability` > 0 phrases the scene's tasks from configs/phrasing."""
    from robots.description import RobotConfig
    from switchvla.errors import ConfigError
    from switchvla.training.trainer import training_phrasings

    raw = compose_config(["scene=workstation1"])
    robot = RobotConfig.from_dict(raw["robot"])
    phrasings = training_phrasings(raw, robot, {t[0] for t in TASKS[:3]})
    assert sorted(phrasings) == sorted(t[0] for t in TASKS[:3])  # the tasks the data holds
    assert "now put the lemon on the dish" in phrasings["lemon_to_plate"]
    raw["phrasing"]["frames"] = {"train": ["{}"], "held_out": ["now"]}
    with pytest.raises(ConfigError, match=r"paraphrase_probability > 0: .*must hold one"):
        training_phrasings(raw, robot, {"lemon_to_plate"})
    run = tmp_path / "run"
    main(
        command(
            dataset_dir, run, 2, "policy.observation=state", "policy.paraphrase_probability=0.5"
        )
    )
    saved = (run / "config.yaml").read_text()
    assert "paraphrase_probability: 0.5" in saved and "phrasing:" in saved
