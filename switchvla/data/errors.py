"""The one error a dataset raises for unreadable files, so callers see which file is broken."""

from __future__ import annotations

from pathlib import Path

from switchvla.errors import UserError


class DatasetError(UserError, RuntimeError):
    """A dataset file is missing, truncated, corrupt or inconsistent with the rest of the dataset.

    The message starts with the file's path: a corrupt file deep in a collection run should be
    found (and deleted or re-collected) without reading a pyarrow traceback.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
