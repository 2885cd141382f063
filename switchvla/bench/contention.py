"""A CPU-bound competitor for latency figures: another process busy on a core, started and
stopped by the benchmark itself, so "with a competing process" is one reproducible condition
rather than whatever else the machine happens to run."""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager


def _spin(started, stop) -> None:
    """Busy loop until `stop` is set (checked every few ms, never sleeping in between)."""
    started.set()
    count = 0
    while not stop.is_set():
        for _ in range(20000):
            count += 1


def default_cpu() -> int | None:
    """The last CPU this process may run on ("the second core"), None on a single CPU or where
    affinity cannot be set (not Linux)."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    cpus = sorted(os.sched_getaffinity(0))
    return cpus[-1] if len(cpus) > 1 else None


def other_cpu(busy: int | None) -> int | None:
    """The first CPU this process may run on other than `busy` (None: none, or no affinity)."""
    if busy is None or not hasattr(os, "sched_getaffinity"):
        return None
    free = sorted(os.sched_getaffinity(0) - {busy})
    return free[0] if free else None


@contextmanager
def own_core(cpu: int | None) -> Iterator[int | None]:
    """Pin the calling thread to `cpu` for the block (None: leave it where it is).

    A control loop that shares its core with a CPU-bound process loses a scheduler slice
    (4-7 ms here) whenever the other one is scheduled: the filter's tail under load is that
    preemption, not its own work. Owning a core (here; `taskset -c 0 python -m switchvla.run`
    for a real loop) removes it. Yields the pinned CPU."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield cpu
    finally:
        os.sched_setaffinity(0, before)


@contextmanager
def competing_process(cpu: int | None) -> Iterator[dict]:
    """Run a busy-loop process for the duration of the block, pinned to `cpu` (None: wherever
    the scheduler puts it). Yields what was started: {"cpu": the pinned CPU or None}."""
    context = mp.get_context("spawn")  # a fresh interpreter: no copy of this process's state
    started, stop = context.Event(), context.Event()
    process = context.Process(target=_spin, args=(started, stop), daemon=True)
    process.start()
    pinned = None
    try:
        if cpu is not None and hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(process.pid, {cpu})
            pinned = cpu
        if not started.wait(timeout=30):
            raise RuntimeError("the competing process did not start within 30 s")
        time.sleep(0.05)  # spinning, and the scheduler has placed it
        yield {"cpu": pinned}
    finally:
        stop.set()
        process.join(timeout=5)
        if process.is_alive():
            process.terminate()
            process.join()
