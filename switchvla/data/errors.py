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


class SpecMismatchError(DatasetError, ValueError):
    """A dataset reopened to append with a spec (layout or recording) other than its own.

    Appending would mix episodes made differently under one `meta/` that describes only the
    first kind; the message lists every differing field with the dataset's and the new value.
    Also a `ValueError`, as reopening with another spec was before it had its own class.
    """

    def __init__(self, path: str | Path, differences: list[tuple[str, object, object]]) -> None:
        self.differences = differences
        listed = "; ".join(
            f"{name}: {old!r} in the dataset, {new!r} now" for name, old, new in differences
        )
        super().__init__(
            path,
            f"the dataset was recorded with another spec; differing fields: {listed} "
            "(append with the dataset's settings, or write a new dataset)",
        )
