"""Task specifications: which arm acts on which target, and where it has to end up.

Tasks are data (`tasks:` in a scene config); their kinds are code: `pick_place` (grasp an
object, put it on the destination object), `slide_open` (pull a sliding door open by its
handle) and `push` (pinch an object's rim and slide it into a zone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from switchvla.sim.scene_config import SceneConfig

KINDS = ("pick_place", "slide_open", "push")


@dataclass(frozen=True)
class TaskSpec:
    name: str
    id: str
    instruction: str
    kind: str
    arm: str
    target: str
    destination: str


def load_tasks(
    raw: list[dict[str, Any]], scene: SceneConfig, arms: tuple[str, ...]
) -> tuple[TaskSpec, ...]:
    """Typed tasks of a scene, each checked against the scene's objects and the robot's arms."""
    tasks = []
    objects = {o.name for o in scene.objects}
    doors = {d.name for d in scene.sliding_doors}
    zones = {z.name for z in scene.zones}
    for entry in raw:
        try:
            task = TaskSpec(**{k: str(v) for k, v in entry.items()})
        except TypeError as error:
            raise ValueError(
                f"scene {scene.name!r}: task {entry.get('name', '?')!r}: {error}"
            ) from None
        where = f"scene {scene.name!r} task {task.name!r}"
        if task.kind not in KINDS:
            raise ValueError(f"{where}: kind {task.kind!r} invalid; valid: {KINDS}")
        if task.arm not in arms:
            raise ValueError(f"{where}: arm {task.arm!r} invalid; valid: {list(arms)}")
        targets = doors if task.kind == "slide_open" else objects
        if task.target not in targets:
            raise ValueError(f"{where}: target {task.target!r} invalid; valid: {sorted(targets)}")
        destinations = {"pick_place": objects, "slide_open": {"open"}, "push": zones}[task.kind]
        if task.destination not in destinations:
            raise ValueError(
                f"{where}: destination {task.destination!r} invalid; valid: {sorted(destinations)}"
            )
        tasks.append(task)
    names = [t.name for t in tasks]
    if len(set(names)) != len(names):
        raise ValueError(f"scene {scene.name!r}: duplicate task names in {names}")
    return tuple(tasks)


def find_task(tasks: tuple[TaskSpec, ...], key: str) -> TaskSpec:
    """A task by name, paper id (R1.1) or exact instruction text."""
    for task in tasks:
        if key in (task.name, task.id, task.instruction):
            return task
    raise ValueError(f"unknown task {key!r}; valid: {[t.name for t in tasks]}")
