"""Paraphrases: the shipped phrasebook covers every task, held-out phrasings are never
training phrasings, bad phrasebooks name what is wrong, and every phrasing fits the encoder."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from switchvla.config import load_config
from switchvla.tasks.phrasing import Phrasebook

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("workstation1", "workstation2")


@pytest.fixture(scope="module")
def book() -> Phrasebook:
    return Phrasebook.from_dict(
        yaml.safe_load((ROOT / "configs/phrasing/default.yaml").read_text())
    )


def tasks_of(scene: str):
    return load_config([f"scene={scene}"]).tasks


def words(texts) -> set[str]:
    return {w.strip(",") for t in texts for w in t.split()}


@pytest.mark.parametrize("scene", SCENES)
def test_every_task_has_training_and_held_out_phrasings_apart(book, scene):
    for task in tasks_of(scene):
        train, held_out = book.phrasings(task, "train"), book.phrasings(task, "held_out")
        assert len(train) >= 50 and len(held_out) >= 50, task.name
        assert not set(train) & set(held_out)
        assert task.instruction not in train  # the trainer keeps the canonical row apart
        # A held-out phrasing's verb and frame words never occur in any training phrasing of
        # any task: what the paraphrase suite measures is language the policy never read.
        template_words = words(t for s in book.templates.values() for t in s.held_out)
        frame_words = words(book.frames.held_out)
        trained = words(p for t in tasks_of(scene) for p in book.phrasings(t, "train"))
        novel = (template_words | frame_words) - trained
        assert any(w in novel for w in words([held_out[0]]))
        for phrase in held_out:
            assert set(phrase.replace(",", "").split()) & novel, phrase


def test_held_out_verbs_are_not_training_verbs(book):
    """The first word of each template is its verb (or the verb phrase's first word)."""
    trained = {t.split()[0] for s in book.templates.values() for t in s.train}
    held = {t.split()[0] for s in book.templates.values() for t in s.held_out}
    assert not trained & held


@pytest.mark.parametrize("scene", SCENES)
def test_every_phrasing_fits_the_instruction_length(book, scene):
    """A phrasing cut at max_instruction_tokens would lose its destination: none is."""
    from switchvla.policies.common.language import _load_minilm

    tokenizer, _ = _load_minilm()
    for task in tasks_of(scene):
        texts = book.phrasings(task, "train") + book.phrasings(task, "held_out")
        lengths = [len(ids) for ids in tokenizer(texts)["input_ids"]]
        assert max(lengths) <= 20, (task.name, texts[lengths.index(max(lengths))])


def test_sampling_is_seeded_and_within_the_split(book):
    task = tasks_of("workstation1")[0]
    a, b = book.sample(task, "held_out", 5, seed=3), book.sample(task, "held_out", 5, seed=3)
    assert a == b and len(a) == 5 and set(a) <= set(book.phrasings(task, "held_out"))
    assert book.sample(task, "held_out", 5, seed=4) != a


def test_bad_phrasebooks_name_what_is_wrong(book):
    raw = yaml.safe_load((ROOT / "configs/phrasing/default.yaml").read_text())
    broken = {**raw, "frames": {"train": ["now {}"], "held_out": ["now {}"]}}
    with pytest.raises(ValueError, match=r"frames: \['now \{\}'\] both in train and held_out"):
        Phrasebook.from_dict(broken)
    with pytest.raises(ValueError, match="must hold one"):
        Phrasebook.from_dict({**raw, "frames": {"train": ["now"], "held_out": ["{} ok"]}})
    with pytest.raises(ValueError, match="unknown task kinds"):
        Phrasebook.from_dict({**raw, "templates": {"juggle": raw["templates"]["push"]}})
    with pytest.raises(ValueError, match=r"names\.lemon.*needs exactly the keys"):
        Phrasebook.from_dict({**raw, "names": {**raw["names"], "lemon": ["lemon"]}})
    names = {k: v for k, v in raw["names"].items() if k != "lemon"}
    with pytest.raises(ValueError, match=r"phrasing lacks names\.lemon \(task lemon_to_plate\)"):
        Phrasebook.from_dict({**raw, "names": names}).check(tasks_of("workstation1"))
