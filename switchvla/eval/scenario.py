"""Switching scenarios: a task sequence and, per switch, the trigger that sends the next
instruction. Built-in suites: `single`, `pairwise`, `long` (the paper's LR1 and LR2)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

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


def _switch(raw: Any, where: str) -> Switch:
    if isinstance(raw, str):
        raw = {"trigger": raw}
    if isinstance(raw, (int, float)):
        raw = {"trigger": "time", "seconds": float(raw)}
    if not isinstance(raw, dict) or "trigger" not in raw:
        raise ValueError(f"{where}: a switch is a trigger name, seconds, or {{trigger: ...}}")
    trigger = raw["trigger"]
    if trigger not in TRIGGERS:
        raise ValueError(f"{where}: trigger {trigger!r} invalid; valid: {list(TRIGGERS)}")
    seconds = raw.get("seconds")
    if trigger == "time" and (seconds is None or float(seconds) <= 0):
        raise ValueError(f"{where}: trigger 'time' needs positive 'seconds'")
    return Switch(trigger=trigger, seconds=None if seconds is None else float(seconds))


def parse_scenario(
    raw: dict[str, Any], tasks: tuple[TaskSpec, ...], name: str = "scenario"
) -> Scenario:
    """A scenario from a YAML mapping, checked against the scene's tasks."""
    if not isinstance(raw, dict):
        raise ValueError(f"{name}: a scenario is a mapping with 'tasks' and 'switches'")
    unknown = set(raw) - {"name", "tasks", "switches", "instructions", "object_poses", "seed"}
    if unknown:
        raise ValueError(f"{name}: unknown fields {sorted(unknown)}")
    sequence = raw.get("tasks")
    if not sequence or not isinstance(sequence, list):
        raise ValueError(f"{name}: 'tasks' must be a non-empty list of task names")
    for key in sequence:
        find_task(tasks, str(key))  # names the valid tasks on a typo
    switches = raw.get("switches", [])
    if len(switches) != len(sequence) - 1:
        raise ValueError(
            f"{name}: {len(sequence)} tasks need {len(sequence) - 1} switches, got {len(switches)}"
        )
    instructions = tuple(raw.get("instructions", ()))
    if instructions and len(instructions) != len(sequence):
        raise ValueError(f"{name}: 'instructions' must have one entry (or null) per task")
    poses = {str(k): tuple(float(x) for x in v) for k, v in raw.get("object_poses", {}).items()}
    for key, value in poses.items():
        if len(value) != 3:
            raise ValueError(f"{name}: object_poses.{key} must be [x, y, yaw]")
    return Scenario(
        name=str(raw.get("name", name)),
        tasks=tuple(str(t) for t in sequence),
        switches=tuple(_switch(s, f"{name} switch {i + 1}") for i, s in enumerate(switches)),
        instructions=instructions,
        object_poses=poses,
        seed=raw.get("seed"),
    )


def load_scenario_file(path: str | Path, tasks: tuple[TaskSpec, ...]) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario file {path} not found")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"scenario file {path}: not valid YAML ({error})") from None
    return parse_scenario(raw, tasks, name=path.stem)


SUITES = ("single", "pairwise", "long")


def builtin_suite(suite: str, scene: str, tasks: tuple[TaskSpec, ...]) -> list[Scenario]:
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
