"""Switching scenarios: a task sequence and, per switch, the trigger that sends the next
instruction. Built-in suites: `single`, `pairwise`, `long` (the paper's LR1 and LR2), and
`paraphrase`: `single` and `pairwise` said in held-out phrasings (`switchvla.tasks.phrasing`),
one drawn per scenario and task from the scenario's name, so a rerun says the same words.

A scenario file is parsed into typed values at the boundary, so nothing wrong reaches a trial:
a NaN pose, an object off the table or on the plate, `switches: banana` or a negative time
would otherwise run and be scored as if they meant something. Every refusal is a
`ScenarioError` whose message names the file, the field and, where few, the valid values."""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from switchvla.errors import ScenarioError
from switchvla.sim.placement import placement_problems
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.phrasing import Phrasebook
from switchvla.tasks.spec import TaskSpec, find_task

TRIGGERS = ("early", "mid", "late", "time")

#: The paper's long sequences (appendix, Table 8), by paper task id.
LONG_SEQUENCES = {
    "workstation1": ("LR1", ("R1.1", "R1.3", "R1.2", "R1.1", "R1.2", "R1.4")),
    "workstation2": ("LR2", ("R2.1", "R2.3", "R2.4", "R2.2", "R2.3", "R2.1")),
}


@dataclass(frozen=True)
class Switch:
    trigger: str  # early | mid | late | time
    seconds: float | None = None  # for `time`: seconds after the current task began


@dataclass(frozen=True)
class Scenario:
    name: str
    tasks: tuple[str, ...]  # task names, ids or instructions, in order
    switches: tuple[Switch, ...]  # one per transition: len(tasks) - 1
    instructions: tuple[str | None, ...] = ()  # optional text overrides (paraphrases) per task
    object_poses: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    seed: int | None = None

    @property
    def case(self) -> str:
        """The table column this scenario belongs to: none, early, mid, late, time or long."""
        if not self.switches:
            return "none"
        if len(self.switches) > 1:
            return "long"
        return self.switches[0].trigger

    def resolve(self, tasks: tuple[TaskSpec, ...]) -> tuple[TaskSpec, ...]:
        return tuple(find_task(tasks, key) for key in self.tasks)

    def instruction(self, index: int, task: TaskSpec) -> str:
        if index < len(self.instructions) and self.instructions[index]:
            return str(self.instructions[index])
        return task.instruction


FIELDS = ("name", "tasks", "switches", "instructions", "object_poses", "seed")
_SWITCH_FIELDS = ("trigger", "seconds")


def _fail(where: str, message: str) -> ScenarioError:
    return ScenarioError(f"{where}: {message}")


def _kind(value: Any) -> str:
    """How a wrong value reads in a message: its YAML-ish type and a short repr."""
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


def _number(value: Any, where: str, field: str) -> float:
    """A finite real number (YAML int or float; not a bool, not a string)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise _fail(where, f"{field} must be a number, got {_kind(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise _fail(where, f"{field} must be finite, got {value!r}")
    return number


def _switch(raw: Any, where: str, field: str) -> Switch:
    if isinstance(raw, str):
        raw = {"trigger": raw}
    elif isinstance(raw, numbers.Real) and not isinstance(raw, (bool, np.bool_)):
        raw = {"trigger": "time", "seconds": raw}
    if not isinstance(raw, dict) or "trigger" not in raw:
        raise _fail(
            where,
            f"{field} must be a trigger name {list(TRIGGERS)}, seconds, or "
            f"{{trigger: ..., seconds: ...}}; got {_kind(raw)}",
        )
    unknown = sorted(str(k) for k in set(raw) - set(_SWITCH_FIELDS))
    if unknown:
        raise _fail(where, f"{field} has unknown fields {unknown}; valid: {list(_SWITCH_FIELDS)}")
    trigger = raw["trigger"]
    if not isinstance(trigger, str) or trigger not in TRIGGERS:
        raise _fail(where, f"{field}.trigger {trigger!r} invalid; valid: {list(TRIGGERS)}")
    seconds = raw.get("seconds")
    if trigger != "time":
        if seconds is not None:
            raise _fail(where, f"{field}.seconds is only read by trigger 'time', not {trigger!r}")
        return Switch(trigger=trigger)
    if seconds is None:
        raise _fail(where, f"{field}: trigger 'time' needs positive 'seconds'")
    value = _number(seconds, where, f"{field}.seconds")
    if value <= 0:
        raise _fail(where, f"{field}: trigger 'time' needs positive 'seconds', got {seconds!r}")
    return Switch(trigger=trigger, seconds=value)


def _tasks(raw: Any, tasks: tuple[TaskSpec, ...], where: str) -> tuple[str, ...]:
    if not isinstance(raw, list) or not raw:
        raise _fail(where, f"'tasks' must be a non-empty list of task names, got {_kind(raw)}")
    valid = [t.name for t in tasks]
    for i, key in enumerate(raw):
        if not isinstance(key, str):
            raise _fail(
                where, f"tasks[{i}] must be a task name, id or instruction, got {_kind(key)}"
            )
        try:
            find_task(tasks, key)
        except ValueError:
            raise _fail(where, f"tasks[{i}]: unknown task {key!r}; valid: {valid}") from None
    return tuple(raw)


def _list(raw: Any, where: str, field: str) -> list:
    if not isinstance(raw, list):
        raise _fail(where, f"'{field}' must be a list, got {_kind(raw)}")
    return raw


def _instructions(raw: Any, count: int, where: str) -> tuple[str | None, ...]:
    entries = _list(raw, where, "instructions")
    if entries and len(entries) != count:
        raise _fail(
            where,
            f"'instructions' must have one entry (or null) per task: {count}, got {len(entries)}",
        )
    for i, text in enumerate(entries):
        if text is not None and not isinstance(text, str):
            raise _fail(where, f"instructions[{i}] must be text or null, got {_kind(text)}")
    return tuple(entries)


def _object_poses(
    raw: Any, scene: SceneConfig | None, where: str
) -> dict[str, tuple[float, float, float]]:
    if not isinstance(raw, dict):
        raise _fail(
            where,
            f"'object_poses' must be a mapping of object name to [x, y, yaw], got {_kind(raw)}",
        )
    valid = None if scene is None else [o.name for o in scene.objects]
    poses: dict[str, tuple[float, float, float]] = {}
    for name, pose in raw.items():
        if not isinstance(name, str) or (valid is not None and name not in valid):
            known = "" if valid is None else f"; valid: {valid}"
            raise _fail(where, f"object_poses: unknown object {name!r}{known}")
        field = f"object_poses.{name}"
        if not isinstance(pose, list) or len(pose) != 3:
            raise _fail(where, f"{field} must be [x, y, yaw] (m, m, rad), got {_kind(pose)}")
        x, y, yaw = (_number(v, where, f"{field}[{i}]") for i, v in enumerate(pose))
        poses[name] = (x, y, yaw)
    if scene is not None:
        for name, reason in placement_problems(scene, poses):
            raise _fail(where, f"object_poses.{name} {reason}")
    return poses


def _seed(raw: Any, where: str) -> int | None:
    if raw is None:
        return None
    if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, numbers.Integral) or raw < 0:
        raise _fail(where, f"'seed' must be a whole number >= 0, got {_kind(raw)}")
    return int(raw)


def parse_scenario(
    raw: Any,
    tasks: tuple[TaskSpec, ...],
    name: str = "scenario",
    scene: SceneConfig | None = None,
    where: str | None = None,
) -> Scenario:
    """A scenario from a YAML mapping, every field checked: the tasks against the scene's,
    every number finite, and, given the `scene`, every fixed object pose on its table and
    clear of the others (`switchvla.sim.placement`). `where` (the file) starts each message;
    a wrong field raises `ScenarioError` naming it."""
    where = where or name
    if not isinstance(raw, dict):
        raise _fail(where, f"a scenario is a mapping with 'tasks' and 'switches', got {_kind(raw)}")
    unknown = sorted(str(k) for k in set(raw) - set(FIELDS))
    if unknown:
        raise _fail(where, f"unknown fields {unknown}; valid: {list(FIELDS)}")
    title = raw.get("name", name)
    if not isinstance(title, str) or not title.strip():
        raise _fail(where, f"'name' must be non-empty text, got {_kind(title)}")
    sequence = _tasks(raw.get("tasks"), tasks, where)
    switches = _list(raw.get("switches", []), where, "switches")
    if len(switches) != len(sequence) - 1:
        raise _fail(
            where,
            f"{len(sequence)} tasks need {len(sequence) - 1} switches, got {len(switches)}",
        )
    return Scenario(
        name=title,
        tasks=sequence,
        switches=tuple(_switch(s, where, f"switches[{i}]") for i, s in enumerate(switches)),
        instructions=_instructions(raw.get("instructions", []), len(sequence), where),
        object_poses=_object_poses(raw.get("object_poses", {}), scene, where),
        seed=_seed(raw.get("seed"), where),
    )


def load_scenario_file(
    path: str | Path, tasks: tuple[TaskSpec, ...], scene: SceneConfig | None = None
) -> Scenario:
    """The scenario in a YAML file; messages start with the file's path."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario file {path} not found")
    where = f"scenario file {path}"
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise _fail(where, f"not valid YAML ({error})") from None
    except (OSError, UnicodeDecodeError) as error:
        raise _fail(where, f"unreadable ({error})") from None
    return parse_scenario(raw, tasks, name=path.stem, scene=scene, where=where)


SUITES = ("single", "pairwise", "long", "paraphrase")
PARAPHRASE = ":paraphrase"


def paraphrased(
    scenarios: list[Scenario], tasks: tuple[TaskSpec, ...], book: Phrasebook
) -> list[Scenario]:
    """Each scenario with a held-out phrasing per task, drawn from its name and position."""
    out = []
    for scenario in scenarios:
        specs = scenario.resolve(tasks)
        said = tuple(
            book.sample(task, "held_out", 1, seed=f"{scenario.name}:{index}")[0]
            for index, task in enumerate(specs)
        )
        out.append(replace(scenario, name=scenario.name + PARAPHRASE, instructions=said))
    return out


def builtin_suite(
    suite: str, scene: str, tasks: tuple[TaskSpec, ...], book: Phrasebook | None = None
) -> list[Scenario]:
    """The scenarios of a built-in suite; `paraphrase` needs the phrasebook `book`."""
    if suite == "paraphrase":
        if book is None:
            raise ValueError("the paraphrase suite needs a phrasebook (configs/phrasing)")
        book.check(tasks)
        plain = builtin_suite("single", scene, tasks) + builtin_suite("pairwise", scene, tasks)
        return paraphrased(plain, tasks, book)
    if suite == "single":
        return [Scenario(name=t.id, tasks=(t.name,), switches=()) for t in tasks]
    if suite == "pairwise":
        return [
            Scenario(
                name=f"{a.id}->{b.id}:{phase}", tasks=(a.name, b.name), switches=(Switch(phase),)
            )
            for phase in ("early", "mid", "late")
            for a, b in itertools.permutations(tasks, 2)
        ]
    if suite == "long":
        if scene not in LONG_SEQUENCES:
            raise ValueError(f"no long sequence for scene {scene!r}; known: {list(LONG_SEQUENCES)}")
        name, ids = LONG_SEQUENCES[scene]
        sequence = tuple(find_task(tasks, i).name for i in ids)
        return [Scenario(name=name, tasks=sequence, switches=tuple(Switch("mid") for _ in ids[1:]))]
    raise ValueError(f"unknown suite {suite!r}; valid: {list(SUITES)}")
