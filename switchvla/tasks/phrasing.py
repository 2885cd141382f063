"""How people say a task: training and held-out phrasings from templates, names and frames.

A phrasing is `frame.format(template.format(object=name, destination=name))`: a template of the
task's kind (one verb and its construction), names of its target and destination, and a
conversational frame ("now {}", "stop, {} instead"). The lists live in `configs/phrasing/` and
are split in two:

- training phrasings use the `train` templates, names and frames only;
- held-out phrasings use a `held_out` template (a verb never trained on) in a `held_out` frame,
  with any of the object's names; no held-out phrasing is a training phrasing.

Which phrasings a policy trains on is data (the trainer draws one per sample with
`policy.paraphrase_probability`); nothing at run time maps words to tasks: the policy reads the
instruction's sentence features as it reads the canonical one.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from switchvla.tasks.spec import KINDS, TaskSpec

SPLITS = ("train", "held_out")


@dataclass(frozen=True)
class Split:
    """A list of strings in two parts: what training may see and what it never does."""

    train: tuple[str, ...]
    held_out: tuple[str, ...]

    @staticmethod
    def parse(raw: Any, where: str) -> Split:
        if not isinstance(raw, Mapping) or set(raw) != set(SPLITS):
            raise ValueError(f"{where}: needs exactly the keys {list(SPLITS)}, got {raw!r}")
        parts = {}
        for split in SPLITS:
            values = raw[split]
            if (
                not isinstance(values, Sequence)
                or isinstance(values, str)
                or not values
                or not all(isinstance(v, str) and v.strip() for v in values)
            ):
                raise ValueError(f"{where}.{split}: a non-empty list of strings, got {values!r}")
            parts[split] = tuple(" ".join(v.split()) for v in values)
        shared = sorted(set(parts["train"]) & set(parts["held_out"]))
        if shared:
            raise ValueError(f"{where}: {shared} both in train and held_out")
        return Split(**parts)


@dataclass(frozen=True)
class Phrasebook:
    templates: dict[str, Split]  # per task kind
    names: dict[str, Split]  # per object, door or zone
    frames: Split

    @staticmethod
    def from_dict(raw: Mapping[str, Any]) -> Phrasebook:
        where = "phrasing"
        if not isinstance(raw, Mapping):
            raise ValueError(f"{where}: a mapping of templates, names and frames, got {raw!r}")
        unknown = sorted(set(raw) - {"templates", "names", "frames"})
        if unknown:
            raise ValueError(f"{where}: unknown keys {unknown}; valid: templates, names, frames")
        templates = {
            str(kind): Split.parse(value, f"{where}.templates.{kind}")
            for kind, value in dict(raw.get("templates") or {}).items()
        }
        bad = sorted(set(templates) - set(KINDS))
        if bad:
            raise ValueError(f"{where}.templates: unknown task kinds {bad}; valid: {list(KINDS)}")
        for kind, split in templates.items():
            for template in (*split.train, *split.held_out):
                if "{object}" not in template:
                    raise ValueError(f"{where}.templates.{kind}: {template!r} lacks {{object}}")
        names = {
            str(name): Split.parse(value, f"{where}.names.{name}")
            for name, value in dict(raw.get("names") or {}).items()
        }
        frames = Split.parse(raw.get("frames"), f"{where}.frames")
        for frame in (*frames.train, *frames.held_out):
            if frame.count("{}") != 1:
                raise ValueError(f"{where}.frames: {frame!r} must hold one {{}}")
        return Phrasebook(templates, names, frames)

    def check(self, tasks: Sequence[TaskSpec]) -> None:
        """Every task has templates for its kind and names for what it names, or one error
        lists everything missing."""
        missing = []
        for task in tasks:
            if task.kind not in self.templates:
                missing.append(f"templates.{task.kind} (task {task.name})")
            for name in self._named(task):
                if name not in self.names:
                    missing.append(f"names.{name} (task {task.name})")
        if missing:
            raise ValueError(f"phrasing lacks {', '.join(sorted(set(missing)))}")

    @staticmethod
    def _named(task: TaskSpec) -> tuple[str, ...]:
        """The things a phrasing of the task names: its target, and its destination unless
        the destination is a state (a door's `open`)."""
        return (task.target,) if task.kind == "slide_open" else (task.target, task.destination)

    def _phrases(self, task: TaskSpec, templates: Sequence[str], both_names: bool) -> list[str]:
        def names(thing: str) -> tuple[str, ...]:
            split = self.names[thing]
            return (*split.train, *split.held_out) if both_names else split.train

        destinations = names(task.destination) if task.kind != "slide_open" else ("",)
        return [
            template.format(object=target, destination=destination)
            for template in templates
            for target, destination in itertools.product(names(task.target), destinations)
        ]

    def phrasings(self, task: TaskSpec, split: str) -> list[str]:
        """Every phrasing of `task` in `split`, sorted, without duplicates; the training
        phrasings exclude the canonical instruction (the trainer keeps that one apart)."""
        if split not in SPLITS:
            raise ValueError(f"split {split!r}; valid: {list(SPLITS)}")
        self.check([task])
        held_out = split == "held_out"
        templates = self.templates[task.kind]
        phrases = self._phrases(
            task, templates.held_out if held_out else templates.train, both_names=held_out
        )
        frames = self.frames.held_out if held_out else self.frames.train
        result = {frame.format(phrase) for frame in frames for phrase in phrases}
        result.discard(task.instruction)
        return sorted(result)

    def sample(self, task: TaskSpec, split: str, count: int, seed: int | str) -> list[str]:
        """`count` phrasings of `task` drawn without replacement (all if fewer), seeded."""
        every = self.phrasings(task, split)
        if count >= len(every):
            return every
        return sorted(random.Random(f"{seed}:{task.name}:{split}").sample(every, count))
