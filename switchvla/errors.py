"""The errors a user can cause, and the one base every entry point turns into a one-line message.

A `UserError` means the input is wrong (a config value, a checkpoint, a dataset, a scenario file,
a command-line argument), not the program: the command prints `error: <message>` and exits 2,
and shows the traceback only when asked to (`--debug`). Anything else is a bug and keeps its
traceback. Subclasses name the kind of input so callers can catch narrowly; each message names
the file or field and, where there are few, the valid values.

This module imports nothing heavy: every layer (data, policies, eval, sim) may raise these.
"""

from __future__ import annotations


class UserError(Exception):
    """Wrong input that the user can fix; the message says what and where."""


class ConfigError(UserError, ValueError):
    """A configuration value (hydra override, YAML field, CLI number) outside what it may be."""


class ScenarioError(UserError, ValueError):
    """A scenario file or mapping that does not describe a valid trial."""
