"""Reading a stored trial back when an evaluation resumes.

Trial files are written atomically, so one that is not JSON at all is a torn copy left by an
older writer or a full disk: the trial is simply run again. One that is JSON but not a trial
record (`null`, a list, a record without its verdict, or the record of another trial) was put
there by someone else; running on would crash later in the summary, or mix it into the rates,
so it is refused with the file's path instead.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from switchvla.errors import UserError


class TrialFileError(UserError, ValueError):
    """A file in an evaluation's `trials/` folder that is not the record of its trial."""


#: Fields every stored record holds (what the summary reads), with the types they must have.
FIELDS: dict[str, tuple[type, ...]] = {
    "scenario": (str,),
    "trial": (int,),
    "seed": (int,),
    "case": (str,),
    "tasks": (list,),
    "success": (bool,),
    "accumulated": (list,),
    "failure": (str, type(None)),
    "unsafe_commands_executed": (int,),
    "collisions": (int,),
}


def _fits(value: Any, types: tuple[type, ...]) -> bool:
    if isinstance(value, bool) and bool not in types:
        return False  # JSON true is not a count
    return isinstance(value, types)


def read_trial(path: Path, scenario: str, trial: int) -> dict | None:
    """The record stored at `path` for trial `trial` of `scenario`; None (and the file gone)
    when it is torn. Raises `TrialFileError` naming the file when it holds anything else."""
    advice = "delete it to run that trial again, or use another output folder"
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise TrialFileError(f"trial file {path} unreadable ({error}): {advice}") from None
    try:
        record = json.loads(text)
    except json.JSONDecodeError:
        path.unlink()  # a torn file from a kill: run the trial again
        return None
    if not isinstance(record, dict):
        raise TrialFileError(
            f"trial file {path} holds {type(record).__name__} {text.strip()[:40]!r}, not a trial "
            f"record: {advice}"
        )
    missing = [key for key in FIELDS if key not in record]
    if missing:
        raise TrialFileError(f"trial file {path} lacks fields {missing}: {advice}")
    wrong = [key for key, types in FIELDS.items() if not _fits(record[key], types)]
    if wrong:
        found = {key: record[key] for key in wrong}
        raise TrialFileError(f"trial file {path}: fields of the wrong type {found}: {advice}")
    if "policy" in record and not isinstance(record["policy"], str):
        raise TrialFileError(f"trial file {path}: 'policy' {record['policy']!r} is not text")
    if record["scenario"] != scenario or record["trial"] != trial:
        raise TrialFileError(
            f"trial file {path} holds trial {record['trial']} of scenario "
            f"{record['scenario']!r}, not trial {trial} of {scenario!r}: {advice}"
        )
    return record
