"""`bench control --json` reports the filter step's latency idle and with a competing process
it starts itself (timings are the bench's to judge, never a test's)."""

from __future__ import annotations

import json

from switchvla.bench import control


def test_the_control_bench_reports_idle_and_competing_latency(capsys):
    argv = ["--json", "--steps", "12", "--chunks", "1", "--ik", "1", "--latency-steps", "20"]
    assert control.main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    for condition in ("", "competing_"):
        for figure in ("median", "p99", "max"):
            assert result[f"filter_step_{condition}ms_{figure}"] > 0
    latency = result["filter_latency"]
    for condition in ("idle", "competing"):
        run = latency[condition]
        assert run["n"] == 20 and run["median_ms"] <= run["p99_ms"] <= run["max_ms"]
        assert 0 <= run["preempted_fraction"] <= 1 and run["cpu_p99_ms"] > 0
    assert latency["targets_p99_ms"] == {"idle": 2.0, "competing": 5.0}
    assert set(latency["within_targets"]) == {"idle", "competing"}


def test_the_timed_filter_owns_a_core_the_competitor_does_not_use_and_gives_it_back():
    """On a machine with two or more CPUs the filter's thread runs pinned to a CPU other than
    the competitor's during the measurement, and its affinity is restored afterwards."""
    import os

    import pytest

    from switchvla.bench.contention import other_cpu, own_core

    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one CPU: nothing to pin apart")
    before = os.sched_getaffinity(0)
    busy = max(before)
    cpu = other_cpu(busy)
    assert cpu is not None and cpu != busy and cpu in before
    with own_core(cpu) as pinned:
        assert pinned == cpu and os.sched_getaffinity(0) == {cpu}
    assert os.sched_getaffinity(0) == before
