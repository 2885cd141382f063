"""The tasks a policy was trained on, in dataset task_index order (light: no torch)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskTable:
    """Tasks in dataset task_index order: name (e.g. lemon_to_plate) and instruction text."""

    names: list[str]
    instructions: list[str]

    def to_list(self) -> list[dict[str, str]]:
        return [
            {"name": n, "instruction": i}
            for n, i in zip(self.names, self.instructions, strict=True)
        ]

    @staticmethod
    def from_list(raw: list[dict[str, str]]) -> TaskTable:
        return TaskTable([t["name"] for t in raw], [t["instruction"] for t in raw])
