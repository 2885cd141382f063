"""The README's results at a glance, generated from the evaluation summaries in `results/`.

    python -m switchvla.eval.table                    # print the markdown tables
    python -m switchvla.eval.table --write README.md  # rewrite the README's block
    python -m switchvla.eval.table --check README.md  # exit 1 if the block is stale

Every measured figure is read from an eval summary (`python -m switchvla.eval ... --json` writes
one; the project keeps them as `results/eval-*.json`): `success[case]` per switch case
(`none`, `early`, `mid`, `late`), `long[sequence]["length_n"]` per length of a long sequence,
`trials` for the trials behind them. Which files make which row is `TABLES` below, the one
place to change when a row is measured again. Only the paper's figures are typed here.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

from switchvla import cli

START = "<!-- results-table:start -->"
END = "<!-- results-table:end -->"
RESULTS_DIR = Path(__file__).resolve().parents[2] / "results"
CASES = ("none", "early", "mid", "late")
#: A row's files by suite: `single` holds the `none` case, `pairwise` the three switch cases,
#: `long` the long sequence.
SUITES = ("single", "pairwise", "long")


@dataclass(frozen=True)
class PaperRow:
    """Figures quoted from the paper (real robots), typed once."""

    label: str
    cases: tuple[str, str, str, str]
    long: str = ""


@dataclass(frozen=True)
class Row:
    """A measured row: the summary file (under the results folder) of each suite it has."""

    label: str
    single: str | None = None
    pairwise: str | None = None
    long: str | None = None
    note: str = ""

    def files(self) -> dict[str, str]:
        named = {"single": self.single, "pairwise": self.pairwise, "long": self.long}
        return {suite: name for suite, name in named.items() if name}


@dataclass(frozen=True)
class Table:
    title: str
    sequence: str  # the long sequence's name in the summaries: LR1, LR2
    paper: tuple[PaperRow, ...] = ()
    rows: tuple[Row, ...] = ()
    notes: tuple[str, ...] = ()


_NOT_DEFAULTS = (
    "the switch columns ran with the current run-time defaults; no switch and {sequence} "
    "ran before the resting filter and the regrasp"
)
_OLDER = (
    "no regrasp file exists: the switch columns are its latest run (resting filter without its "
    "move and lift rules, no regrasp); no switch and {sequence} ran before the resting filter"
)

TABLES: dict[str, Table] = {
    "workstation1": Table(
        title="Workstation 1",
        sequence="LR1",
        paper=(
            PaperRow(
                "SwitchVLA, paper (real robot)",
                ("95.9", "99.3", "95.1", "75.0"),
                "95.6 / 83.3 / 79.2 / 58.3 / 54.2",
            ),
            PaperRow("pi0, paper (real robot)", ("97.9", "50.1", "0.0", "32.0")),
            PaperRow("MT-ACT, paper (real robot)", ("56.3", "0.0", "0.0", "4.9")),
            PaperRow("DP, paper (real robot)", ("93.8", "13.2", "4.8", "13.2")),
        ),
        rows=(
            Row(
                "scripted expert",
                single="eval-ws1-scripted-distinct-single.json",
                pairwise="eval-ws1-scripted-distinct-pairwise.json",
            ),
            Row(
                "**SwitchVLA** (`checkpoints/workstation1`)",
                single="eval-ws1-switchvla-regrasp-distinct-single.json",
                pairwise="eval-ws1-switchvla-regrasp-distinct-pairwise.json",
                long="eval-ws1-switchvla-regrasp-distinct-long.json",
            ),
            Row(
                "vla_base (`checkpoints/workstation1-vla_base-camera`)",
                single="eval-ws1-vla_base-camera-distinct-single.json",
                pairwise="eval-ws1-vla_base-regrasp-distinct-pairwise.json",
                long="eval-ws1-vla_base-camera-distinct-long.json",
                note=_NOT_DEFAULTS,
            ),
            Row(
                "vla_base_contact (`checkpoints/workstation1-vla_base_contact-camera`)",
                single="eval-ws1-vla_base_contact-camera-distinct-single.json",
                pairwise="eval-ws1-vla_base_contact-resting-distinct-pairwise.json",
                long="eval-ws1-vla_base_contact-camera-distinct-long.json",
                note=_OLDER,
            ),
            Row(
                "MT-ACT (`checkpoints/workstation1-mt_act-camera`)",
                single="eval-ws1-mt_act-camera-distinct-single.json",
                pairwise="eval-ws1-mt_act-camera-distinct-pairwise.json",
            ),
            Row(
                "DP (`checkpoints/workstation1-diffusion-camera`)",
                single="eval-ws1-diffusion-camera-distinct-single.json",
                pairwise="eval-ws1-diffusion-camera-distinct-pairwise.json",
            ),
        ),
        notes=(
            "The paper reports one real-robot long-sequence row and does not name its "
            "workstation; it is shown under workstation 1.",
        ),
    ),
    "workstation2": Table(
        title="Workstation 2",
        sequence="LR2",
        paper=(
            PaperRow("SwitchVLA, paper (real robot)", ("100.0", "95.1", "96.5", "94.4")),
            PaperRow("pi0, paper (real robot)", ("100.0", "75.0", "0.0", "64.6")),
            PaperRow("MT-ACT, paper (real robot)", ("50.0", "0.0", "0.0", "0.0")),
            PaperRow("DP, paper (real robot)", ("83.3", "49.3", "0.0", "34.7")),
        ),
        rows=(
            Row(
                "scripted expert",
                single="eval-ws2-scripted-distinct-single.json",
                pairwise="eval-ws2-scripted-distinct-pairwise.json",
            ),
            Row(
                "**SwitchVLA** (`checkpoints/workstation2`)",
                single="eval-ws2-switchvla-regrasp-distinct-single.json",
                pairwise="eval-ws2-switchvla-regrasp-distinct-pairwise.json",
                long="eval-ws2-switchvla-regrasp-distinct-long.json",
            ),
            Row(
                "vla_base (`checkpoints/workstation2-vla_base-camera`)",
                single="eval-ws2-vla_base-camera-distinct-single.json",
                pairwise="eval-ws2-vla_base-regrasp-distinct-pairwise.json",
                long="eval-ws2-vla_base-camera-distinct-long.json",
                note=_NOT_DEFAULTS,
            ),
            Row(
                "vla_base_contact (`checkpoints/workstation2-vla_base_contact-camera`)",
                single="eval-ws2-vla_base_contact-camera-distinct-single.json",
                pairwise="eval-ws2-vla_base_contact-resting-distinct-pairwise.json",
                long="eval-ws2-vla_base_contact-camera-distinct-long.json",
                note=_OLDER,
            ),
            Row(
                "MT-ACT (`checkpoints/workstation2-mt_act-camera`)",
                single="eval-ws2-mt_act-camera-distinct-single.json",
                pairwise="eval-ws2-mt_act-camera-distinct-pairwise.json",
            ),
            Row(
                "DP (`checkpoints/workstation2-diffusion-camera`)",
                single="eval-ws2-diffusion-camera-distinct-single.json",
                pairwise="eval-ws2-diffusion-camera-distinct-pairwise.json",
            ),
        ),
    ),
}


def percent(rate: float) -> str:
    return f"{100.0 * float(rate):.1f}"


def wilson(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % at the default z): unlike the normal
    approximation it stays inside [0, 1] and is not empty at 0 or n successes, where a dozen
    trials leave most of the doubt."""
    if trials < 1:
        raise ValueError(f"a Wilson interval needs at least one trial, got {trials}")
    rate = successes / trials
    scale = 1.0 + z * z / trials
    centre = (rate + z * z / (2 * trials)) / scale
    half = z * (rate * (1 - rate) / trials + z * z / (4 * trials * trials)) ** 0.5 / scale
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_cell(rate: float, trials: int) -> str:
    """'91.7 (65-99)': the rate and its 95 % Wilson interval, in %."""
    low, high = wilson(round(float(rate) * trials), trials)
    return f"{percent(rate)} ({100 * low:.0f}-{100 * high:.0f})"


def read_summary(results_dir: Path, name: str) -> dict:
    path = Path(results_dir) / name
    if not path.is_file():
        raise FileNotFoundError(f"results table: no summary {path} (named in switchvla.eval.table)")
    with path.open() as file:
        summary = json.load(file)
    for key in ("success", "trials"):
        if key not in summary:
            raise ValueError(f"results table: {path} has no '{key}': not an eval summary")
    return summary


def _per_case(summary: dict, suite: str) -> int:
    """Trials behind one figure: a suite's trials shared by the cases it measured."""
    if suite == "long":
        return int(summary["trials"])
    cases = len(summary["success"]) or 1
    return int(summary["trials"]) // cases


def _long(summary: dict, sequence: str, name: str) -> str:
    lengths = summary.get("long", {}).get(sequence)
    if not lengths:
        raise ValueError(f"results table: {name} has no long-sequence figures for {sequence}")
    ordered = sorted(lengths.items(), key=lambda item: int(item[0].rsplit("_", 1)[-1]))
    return " / ".join(percent(rate) for _, rate in ordered)


def measured_cells(row: Row, table: Table, results_dir: Path) -> list[str]:
    """The row's cells after its label: four cases, the long sequence, trials per case."""
    cases = dict.fromkeys(CASES, "")
    long = ""
    trials = dict.fromkeys(SUITES, "-")
    for suite, name in row.files().items():
        summary = read_summary(results_dir, name)
        if suite == "long":
            long = _long(summary, table.sequence, name)
        else:
            wanted = ("none",) if suite == "single" else CASES[1:]
            for case in wanted:
                if case in summary["success"]:
                    cases[case] = rate_cell(summary["success"][case], _per_case(summary, suite))
        trials[suite] = str(_per_case(summary, suite))
    return [*(cases[c] for c in CASES), long, " / ".join(trials[s] for s in SUITES)]


def render_table(table: Table, results_dir: Path = RESULTS_DIR) -> str:
    header = [
        table.title,
        "No switch",
        "Early",
        "Mid",
        "Late",
        f"{table.sequence} per length",
        "trials per case (none / switch / long)",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for paper in table.paper:
        lines.append("| " + " | ".join([paper.label, *paper.cases, paper.long, ""]) + " |")
    for row in table.rows:
        lines.append(
            "| " + " | ".join([row.label, *measured_cells(row, table, results_dir)]) + " |"
        )
    summaries = [
        read_summary(results_dir, name) for row in table.rows for name in row.files().values()
    ]
    trials = sum(int(summary["trials"]) for summary in summaries)
    unsafe = sum(int(summary.get("unsafe_commands_executed", 0)) for summary in summaries)
    collisions = sum(int(summary.get("collisions", 0)) for summary in summaries)
    lines.append("")
    lines.append(
        f"Over the {trials} trials of the measured rows: {unsafe} unsafe commands "
        f"executed, {collisions} collisions. Files (`results/`):"
    )
    # Rows without a note share one line, so that a row costs the README one table line.
    plain = [row for row in table.rows if not row.note]
    if plain:
        lines.append("- " + "; ".join(f"{_plain(row.label)}: {_files(row)}" for row in plain) + ".")
    for row in table.rows:
        if row.note:
            note = row.note.format(sequence=table.sequence)
            lines.append(f"- {_plain(row.label)}: {_files(row)}; {note}.")
    lines.extend(f"- {note}" for note in table.notes)
    return "\n".join(lines) + "\n"


def _files(row: Row) -> str:
    return ", ".join(f"`{name}`" for name in row.files().values())


def _plain(label: str) -> str:
    return label.replace("**", "").split(" (", 1)[0]


def render(results_dir: Path = RESULTS_DIR, tables: dict[str, Table] | None = None) -> str:
    """Every table, as the README embeds it between START and END."""
    tables = TABLES if tables is None else tables
    return "\n".join(render_table(table, results_dir) for table in tables.values())


def _block_span(text: str, source: str) -> tuple[int, int]:
    start, end = text.find(START), text.find(END)
    if start < 0 or end < 0 or end < start:
        raise ValueError(f"{source}: needs the markers {START!r} and then {END!r}")
    return start + len(START), end


def embedded(text: str, source: str = "README") -> str:
    """The generated block as it stands in a document (without its marker lines)."""
    begin, end = _block_span(text, source)
    return text[begin:end].strip("\n") + "\n"


def embed(text: str, block: str, source: str = "README") -> str:
    """The document with its block between the markers replaced by `block`."""
    begin, end = _block_span(text, source)
    return text[:begin] + "\n" + block.strip("\n") + "\n" + text[end:]


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.eval.table",
        description="Print the results-at-a-glance tables made from results/*.json eval "
        f"summaries; --write FILE rewrites the block between {START} and {END}.",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=RESULTS_DIR,
        help="folder of eval summaries (default: the repository's results/)",
    )
    action = parser.add_mutually_exclusive_group()
    action.add_argument(
        "--write", type=Path, metavar="FILE", help="rewrite FILE's block between the markers"
    )
    action.add_argument(
        "--check", type=Path, metavar="FILE", help="exit 1 if FILE's block differs from the tables"
    )
    args = parser.parse_args(argv)
    block = render(args.results)
    if args.write:
        text = args.write.read_text()
        updated = embed(text, block, str(args.write))
        if updated != text:
            args.write.write_text(updated)
        print(f"{args.write}: results block {'rewritten' if updated != text else 'up to date'}")
        return 0
    if args.check:
        if embedded(args.check.read_text(), str(args.check)) != block:
            print(
                f"{args.check}: the results block is stale; run python -m switchvla.eval.table "
                f"--write {args.check}",
                file=sys.stderr,
            )
            return 1
        print(f"{args.check}: results block up to date")
        return 0
    sys.stdout.write(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
