"""MuJoCo's warnings go to Python logging instead of `MUJOCO_LOG.TXT` in the working directory.

MuJoCo's default warning handler appends every warning (an unstable simulation, a too-small
contact buffer) to `MUJOCO_LOG.TXT` in whatever folder the command runs in, and prints it. The
handler installed here logs it on the `mujoco` logger, so it shows on stderr (or where the
command routes its logs) and writes no file. Importing `switchvla.sim.scene` installs it.
"""

from __future__ import annotations

import logging

import mujoco

log = logging.getLogger("mujoco")


def _warn(message: str) -> None:
    log.warning("MuJoCo: %s", message.strip())


def route_warnings() -> None:
    """Install the logging handler (once per process; MuJoCo's handler is process-global)."""
    if mujoco.get_mju_user_warning() is not _warn:
        mujoco.set_mju_user_warning(_warn)
