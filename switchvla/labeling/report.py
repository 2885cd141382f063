"""Label accuracy per task against the ground truth, as a table like the paper's Table 4."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class TaskAccuracy:
    task: str
    episodes: int = 0
    frames: int = 0
    correct: int = 0
    true_positive: int = 0
    labelled_positive: int = 0
    actual_positive: int = 0

    @property
    def accuracy(self) -> float:
        return self.correct / self.frames if self.frames else float("nan")

    def add(self, labels: np.ndarray, truth: np.ndarray) -> None:
        labels, truth = np.asarray(labels).astype(bool), np.asarray(truth).astype(bool)
        if labels.shape != truth.shape:
            raise ValueError(f"labels {labels.shape} and ground truth {truth.shape} differ")
        self.episodes += 1
        self.frames += len(labels)
        self.correct += int((labels == truth).sum())
        self.true_positive += int((labels & truth).sum())
        self.labelled_positive += int(labels.sum())
        self.actual_positive += int(truth.sum())


class AccuracyReport:
    """Accumulates (task, labels, truth) per episode; renders markdown or a JSON-ready dict."""

    def __init__(self, labeler: str) -> None:
        self.labeler = labeler
        self.tasks: dict[str, TaskAccuracy] = {}

    def add(self, task: str, labels: np.ndarray, truth: np.ndarray) -> None:
        self.tasks.setdefault(task, TaskAccuracy(task)).add(labels, truth)

    @property
    def average(self) -> float:
        """Mean of the per-task accuracies (the paper averages over tasks, not frames)."""
        values = [t.accuracy for t in self.tasks.values()]
        return float(np.mean(values)) if values else float("nan")

    def ordered(self) -> list[TaskAccuracy]:
        return [self.tasks[name] for name in sorted(self.tasks)]

    def markdown(self) -> str:
        rows = self.ordered()
        header = "| | " + " | ".join(t.task for t in rows) + " | Average |"
        rule = "|---|" + "---:|" * (len(rows) + 1)
        accuracy = "| accuracy (%) | " + " | ".join(f"{100 * t.accuracy:.1f}" for t in rows)
        frames = "| frames | " + " | ".join(str(t.frames) for t in rows)
        total = sum(t.frames for t in rows)
        title = f"Contact label accuracy of `{self.labeler}` against the simulator's labels"
        return "\n".join(
            [
                title,
                "",
                header,
                rule,
                accuracy + f" | **{100 * self.average:.1f}** |",
                frames + f" | {total} |",
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        def rate(num: int, den: int) -> float | None:
            return num / den if den else None

        return {
            "labeler": self.labeler,
            "average_accuracy": self.average if self.tasks else None,
            "tasks": {
                t.task: {
                    "accuracy": t.accuracy if t.frames else None,
                    "precision": rate(t.true_positive, t.labelled_positive),
                    "recall": rate(t.true_positive, t.actual_positive),
                    "episodes": t.episodes,
                    "frames": t.frames,
                }
                for t in self.ordered()
            },
        }
