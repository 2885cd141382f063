"""Worker processes that never outlive the job that started them.

A killed collection or evaluation (Ctrl-C, `kill`, a session ending) must not leave spawned
workers running on: each worker watches its parent and exits when it is gone.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time


def exit_with_parent(poll_s: float = 1.0) -> None:
    """Call in a worker's initializer: a daemon thread ends the process once its parent dies.
    Does nothing in a main process (a job started with nohup must outlive its shell)."""
    if multiprocessing.parent_process() is None:
        return
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()
