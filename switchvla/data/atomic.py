"""Atomic writes inside a dataset: stage in `<root>/.tmp/`, then rename into place.

Temporary files live in one staging folder at the dataset root rather than beside their
targets, because LeRobot globs `data/*/*.parquet` and `meta/episodes/*/*.parquet`: a stray
`.file-000.x.parquet` left by a killed job next to real files would be read as data. The
staging folder is emptied whenever a writer opens the dataset.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

STAGING_DIR = ".tmp"


@contextmanager
def staged_path(root: Path, final: Path) -> Iterator[Path]:
    """Yield a temporary path (suffix of `final`); it becomes `final` only if the block succeeds."""
    staging = root / STAGING_DIR
    staging.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f"{final.stem}.", suffix=final.suffix, dir=staging)
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o644)  # mkstemp creates 0600; datasets are meant to be shared
    try:
        yield tmp
        with open(tmp, "rb") as handle:  # the bytes are on disk before the name points at them
            os.fsync(handle.fileno())
        final.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)


def write_json(root: Path, final: Path, payload: Any) -> None:
    with staged_path(root, final) as tmp:
        tmp.write_text(json.dumps(payload, indent=2, default=jsonable) + "\n")


def jsonable(value: Any) -> Any:
    """`json.dumps` default: numpy arrays and scalars become lists and numbers."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def clear_staging(root: Path) -> int:
    """Remove what killed jobs left in the staging folder; returns how many entries went."""
    staging = root / STAGING_DIR
    if not staging.is_dir():
        return 0
    count = 0
    for entry in staging.iterdir():
        if entry.is_dir():
            shutil.rmtree(entry)
        else:
            entry.unlink()
        count += 1
    return count
