"""A run's learning curves: `metrics.csv` (one row per evaluation) and `metrics.png`.

Both are rewritten whole and atomically at each evaluation. On resume the rows after the
checkpoint's step are dropped, so a killed run never shows figures of weights it lost.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from switchvla.io_utils import atomic_path

PLOTS = (
    ("loss", ["train_loss", "train_action", "eval_flow_loss"], True),
    (
        "held-out action error (normalised MSE)",
        [
            "eval_action_mse",
            "eval_action_mse_forward",
            "eval_action_mse_rollback",
            "eval_action_mse_advance",
        ],
        True,
    ),
    (
        "held-out accuracy",
        ["eval_contact_acc", "eval_behavior_acc", "eval_contact_acc_switch_flipped"],
        False,
    ),
    ("training throughput (samples/s)", ["samples_per_s"], False),
)


class MetricsLog:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.csv_path = self.folder / "metrics.csv"
        self.png_path = self.folder / "metrics.png"
        self.rows: list[dict[str, float]] = []

    def resume(self, step: int) -> None:
        """Keep the rows up to `step` from an earlier run in this folder."""
        if not self.csv_path.is_file():
            return
        with open(self.csv_path, newline="") as handle:
            rows = [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(handle)]
        self.rows = [r for r in rows if r.get("step", math.inf) <= step]

    def append(self, row: dict[str, float]) -> None:
        self.rows.append(dict(row))
        self.write()

    def write(self) -> None:
        columns: list[str] = []
        for row in self.rows:
            columns += [k for k in row if k not in columns]
        with atomic_path(self.csv_path) as tmp, open(tmp, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            for row in self.rows:
                writer.writerow({k: row.get(k, "") for k in columns})
        self.plot()

    def plot(self) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots(1, len(PLOTS), figsize=(5 * len(PLOTS), 3.6))
        for axis, (title, keys, log_scale) in zip(axes, PLOTS, strict=True):
            for key in keys:
                points = [(r["step"], r[key]) for r in self.rows if isinstance(r.get(key), float)]
                if points:
                    axis.plot(*zip(*points, strict=True), marker=".", label=key)
            axis.set_title(title, fontsize=10)
            axis.set_xlabel("step")
            if log_scale and axis.lines:
                axis.set_yscale("log")
            if axis.lines:
                axis.legend(fontsize=7)
            axis.grid(alpha=0.3)
        figure.tight_layout()
        with atomic_path(self.png_path) as tmp:
            figure.savefig(tmp, dpi=90, format="png")
        plt.close(figure)


def _number(value: str) -> float | str:
    try:
        return float(value)
    except (TypeError, ValueError):
        return value
