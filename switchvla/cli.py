"""The one error path of every command: a user's mistake is one line and exit status 2.

Every `main` is wrapped by `entry_point`. A known error (a `UserError`, a hydra or OmegaConf
composition error, an argparse error raised through `ArgumentParser`) prints

    error: <what is wrong, naming the flag, field or file>

on stderr and returns `EXIT_USAGE`; anything else is a bug and keeps its traceback. `--debug`
anywhere on the command line (or `SWITCHVLA_DEBUG=1`) shows the traceback of a known error too.
A command's verdict is its exit status: `EXIT_OK` (success), `EXIT_FAILED` (it ran, and what it
judged failed: a failed demo, a failed trial, an unsafe command).

The argparse `type=` helpers here check numbers and output folders while parsing, so a bad value
is refused before any simulator or model is built.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from switchvla.errors import ConfigError, UserError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
DEBUG_FLAG = "--debug"
DEBUG_ENV = "SWITCHVLA_DEBUG"
#: Modules whose exceptions are configuration mistakes (key typos, bad override syntax).
_CONFIG_MODULES = ("hydra.", "omegaconf.")

Main = Callable[[list[str]], int | None]


class UsageError(ConfigError):
    """A command-line argument that is missing, unknown or out of range."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose errors raise `UsageError` instead of printing the usage and exiting, and
    which lists `--debug` (read by `entry_point`) in its help."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.add_argument(DEBUG_FLAG, action="store_true", help="show the traceback of an error")

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def is_known(error: BaseException) -> bool:
    """A mistake in the input (one line, exit 2), rather than a bug (traceback)?"""
    if isinstance(error, UserError):
        return True
    from control.home_poses import UnknownTaskError  # control/ raises no switchvla errors

    if isinstance(error, UnknownTaskError):
        return True
    return any(cls.__module__.startswith(_CONFIG_MODULES) for cls in type(error).__mro__)


def one_line(error: BaseException | str) -> str:
    """The message on one line (hydra's span several), without a leading `error:`."""
    text = str(error).strip()
    if isinstance(error, KeyError) and text.startswith("'") and text.endswith("'"):
        text = text[1:-1]
    text = "; ".join(line.strip() for line in text.splitlines() if line.strip())
    while text.lower().startswith("error:"):
        text = text[len("error:") :].strip()
    return text or type(error).__name__


def debug_requested(argv: list[str]) -> bool:
    return DEBUG_FLAG in argv or os.environ.get(DEBUG_ENV, "") not in ("", "0")


def report(error: BaseException | str) -> int:
    print(f"error: {one_line(error)}", file=sys.stderr, flush=True)
    return EXIT_USAGE


def run_main(body: Main, argv: list[str] | None = None) -> int:
    """Run `body(argv)` (argv without `--debug`) and turn known errors into one line, exit 2."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = debug_requested(argv)
    argv = [arg for arg in argv if arg != DEBUG_FLAG]
    try:
        return int(body(argv) or EXIT_OK)
    except SystemExit as exit_:
        # `--help` (0), a sub-command's own status, or an older `SystemExit("error: ...")`.
        if exit_.code is None or isinstance(exit_.code, int):
            return int(exit_.code or EXIT_OK)
        if debug:
            raise
        return report(str(exit_.code))
    except Exception as error:
        if debug or not is_known(error):
            raise
        return report(error)


def entry_point(body: Main) -> Callable[[list[str] | None], int]:
    """Decorate a command's `main(argv)`: see `run_main`."""

    @functools.wraps(body)
    def main(argv: list[str] | None = None) -> int:
        return run_main(body, argv)

    return main


# --- argparse types --------------------------------------------------------------------------
def integer(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer >= `minimum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not an integer; valid: integers >= {minimum}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is out of range; valid: >= {minimum}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def number(
    low: float | None = None, high: float | None = None, *, open_low: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite float in [low, high] ((low, high] with `open_low`)."""
    rule = " and ".join(
        part
        for part in (
            None if low is None else f"{'>' if open_low else '>='} {low:g}",
            None if high is None else f"<= {high:g}",
        )
        if part
    )
    valid = f"finite numbers {rule}".strip()

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; valid: {valid}") from None
        below = low is not None and (value <= low if open_low else value < low)
        if not math.isfinite(value) or below or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text} is out of range; valid: {valid}")
        return value

    parse.__name__ = valid
    return parse


def folder(text: str) -> Path:
    """An argparse type: a folder to create or reuse, refused when it or a parent is a file."""
    path = Path(text)
    for part in (path, *path.parents):
        if part.exists() and not part.is_dir():
            raise argparse.ArgumentTypeError(f"{part} is a file, not a folder")
    return path
