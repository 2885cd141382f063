"""The safety filter in the simulator's closed loop: measured joints are always a state the
filter trusts, even under hostile targets, so it never faults there."""

from __future__ import annotations

import json

from switchvla.bench import safety


def test_hostile_chunks_in_the_closed_loop_never_trip_a_filter_fault(capsys):
    status = safety.main(["--json", "--chunks", "14", "--reset-every", "7", "--seed", "1"])
    result = json.loads(capsys.readouterr().out)
    assert result["steps"] == 14 * 15 and result["held_steps"] > 0  # hostile: it did hold
    assert result["filter_faults"] == 0
    assert status == 0
