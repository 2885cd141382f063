"""The README's results at a glance are generated: the block between its markers is exactly what
`python -m switchvla.eval.table` prints, and every measured figure comes from a summary file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from switchvla.eval import table
from switchvla.eval.table import END, START, Row, Table, embed, embedded, main, render, wilson

ROOT = Path(__file__).resolve().parents[2]


def test_the_readme_block_is_what_the_command_prints():
    printed = subprocess.run(
        [sys.executable, "-m", "switchvla.eval.table"], cwd=ROOT, check=True,
        capture_output=True, text=True,
    ).stdout
    assert printed == render()
    assert embedded((ROOT / "README.md").read_text()) == printed, (
        "README.md's results block is stale: python -m switchvla.eval.table --write README.md"
    )


def test_the_readme_stays_a_users_page_of_at_most_300_lines():
    """Experiment history goes to docs/experiments/, not into the README."""
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 300, f"README.md has {len(lines)} lines; move detail to docs/"


def test_every_file_the_spec_names_is_in_results():
    for spec in table.TABLES.values():
        for row in spec.rows:
            for name in row.files().values():
                assert (ROOT / "results" / name).is_file(), name


def _summary(success: dict, trials: int, long: dict | None = None) -> dict:
    return {"policy": "p", "scene": "workstation1", "success": success, "long": long or {},
            "trials": trials}


@pytest.fixture
def tiny(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    (results / "single.json").write_text(json.dumps(_summary({"none": 0.75}, 4)))
    pairwise = _summary({"early": 1.0, "mid": 2 / 3, "late": 0.0}, 9)
    (results / "pairwise.json").write_text(json.dumps({**pairwise, "collisions": 1}))
    (results / "long.json").write_text(json.dumps(_summary(
        {}, 2, {"LR1": {"length_10": 0.0, "length_2": 0.5, "length_3": 0.5}}
    )))
    spec = {"ws": Table(title="WS", sequence="LR1", rows=(
        Row("mine", single="single.json", pairwise="pairwise.json", long="long.json"),
        Row("single only", single="single.json"),
    ))}
    return results, spec


def test_the_figures_come_from_the_files(tiny):
    results, spec = tiny
    lines = render(results, spec).splitlines()
    assert lines[0].startswith("| WS | No switch | Early | Mid | Late | LR1 per length |")
    # 0.75 of 4 trials; 9 pairwise trials over 3 cases; lengths in numeric order (2, 3, 10)
    assert lines[2] == ("| mine | 75.0 (30-95) | 100.0 (44-100) | 66.7 (21-94) | 0.0 (0-56) "
                        "| 50.0 / 50.0 / 0.0 | 4 / 3 / 2 |")
    assert lines[3] == "| single only | 75.0 (30-95) |  |  |  |  | 4 / - / - |"
    assert lines[5].startswith("Over the 19 trials of the measured rows: 0 unsafe commands "
                               "executed, 1 collisions.")
    assert "`single.json`, `pairwise.json`, `long.json`" in lines[6]


def test_a_changed_file_changes_the_table(tiny):
    results, spec = tiny
    (results / "single.json").write_text(json.dumps(_summary({"none": 0.5}, 6)))
    row = render(results, spec).splitlines()[2]
    assert row.startswith("| mine | 50.0 (19-81) | 100.0 (44-100) |")


def test_a_missing_file_is_named(tiny):
    results, spec = tiny
    (results / "long.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"long\.json"):
        render(results, spec)


def test_write_rewrites_only_the_block(tiny, tmp_path, monkeypatch, capsys):
    results, spec = tiny
    monkeypatch.setattr(table, "TABLES", spec)
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\n\nbefore\n{START}\nold table\n{END}\nafter\n")
    assert main(["--results", str(results), "--check", str(readme)]) == 1
    assert main(["--results", str(results), "--write", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith(f"# Title\n\nbefore\n{START}\n| WS |")
    assert text.endswith(f"\n{END}\nafter\n")
    assert embedded(text) == render(results, spec)
    assert main(["--results", str(results), "--check", str(readme)]) == 0
    assert embed(text, render(results, spec)) == text


def test_a_document_without_markers_is_refused():
    with pytest.raises(ValueError, match="results-table:start"):
        embedded("# no block here\n")


def test_wilson_intervals_match_their_closed_forms():
    """At 0 and n successes the Wilson bounds are z^2 / (n + z^2) and n / (n + z^2)."""
    z2 = 1.959964**2
    low, high = wilson(0, 12)
    assert low == 0.0 and abs(high - z2 / (12 + z2)) < 1e-12
    low, high = wilson(12, 12)
    assert high == 1.0 and abs(low - 12 / (12 + z2)) < 1e-12
    low, high = wilson(6, 12)  # symmetric about one half
    assert abs((low + high) / 2 - 0.5) < 1e-12 and 0.25 < low < 0.26
    with pytest.raises(ValueError, match="at least one trial"):
        wilson(0, 0)
