"""Evaluation reports: tables in the layout of the paper's Tables 1-3 (markdown and CSV) and a
bar chart of failure causes like its Figure 6."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from switchvla.io_utils import atomic_path
from switchvla.tasks.monitor import FailureCause

CASES = ("none", "early", "mid", "late")
CASE_TITLES = {
    "none": "No Switch",
    "early": "Early Switch",
    "mid": "Mid Switch",
    "late": "Late Switch",
}


def _percent(rate: float | None) -> str:
    return "-" if rate is None else f"{100.0 * rate:.1f}"


def case_table(policy: str, summary: dict) -> tuple[str, list[list[str]]]:
    """Success (%) with no switch and per switch phase (Table 1 layout), then two rows that
    split each switch rate: A reached the switch, and success among the trials that did."""
    header = ["Method", *(CASE_TITLES[c] for c in CASES)]
    rows = [[policy, *(_percent(summary["success"].get(c)) for c in CASES)]]
    for key, title in (
        ("reached_switch", "A reached the switch"),
        ("success_given_reached", "success when A reached it"),
    ):
        rates = summary.get(key) or {}
        if rates:
            rows.append([f"{policy}: {title}", *(_percent(rates.get(c)) for c in CASES)])
    return _markdown(header, rows), [header, *rows]


def pair_table(summary: dict) -> tuple[str, list[list[str]]]:
    """Per pair and phase (Table 7 layout): rows are phases, columns the ordered pairs."""
    per = summary["per_scenario"]
    pairs = sorted({name.split(":")[0] for name in per if "->" in name})
    header = ["Switch Stage", *pairs, "Average"]
    rows = []
    for phase in ("early", "mid", "late"):
        values = [per.get(f"{pair}:{phase}") for pair in pairs]
        known = [v for v in values if v is not None]
        average = sum(known) / len(known) if known else None
        rows.append([phase.title(), *(_percent(v) for v in values), _percent(average)])
    return _markdown(header, rows), [header, *rows]


def long_table(summary: dict) -> tuple[str, list[list[str]]]:
    """Accumulated success per sequence length (Table 2 layout)."""
    lengths = sorted(
        {k for rates in summary["long"].values() for k in rates}, key=lambda k: int(k.split("_")[1])
    )
    letters = "ABCDEFGHIJ"
    titles = [
        "A->B" if int(k.split("_")[1]) == 2 else f"A->...->{letters[int(k.split('_')[1]) - 1]}"
        for k in lengths
    ]
    header = ["Sequence", *titles]
    rows = [
        [name, *(_percent(rates.get(k)) for k in lengths)]
        for name, rates in summary["long"].items()
    ]
    return _markdown(header, rows), [header, *rows]


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def write_csv(path: Path, rows: list[list[str]]) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)


def failure_chart(path: Path, summary: dict, title: str) -> None:
    """Counts of failed trials per cause, every cause of the paper on the axis."""
    causes = [cause.value for cause in FailureCause]
    counts = [summary["failures"].get(cause, 0) for cause in causes]
    figure, axis = plt.subplots(figsize=(6, 3))
    axis.bar(range(len(causes)), counts, color="#c0504d")
    axis.set_xticks(range(len(causes)), [c.replace(" ", "\n") for c in causes], fontsize=8)
    axis.set_ylabel("failed trials")
    axis.set_title(title, fontsize=9)
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png", dpi=110)
    plt.close(figure)
