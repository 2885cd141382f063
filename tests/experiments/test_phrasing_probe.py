"""The phrasing probe's nearest-task rule: a sentence is nearest to itself, and a query set
made of one task's phrasings scores by where its nearest keys lie."""

from __future__ import annotations

from experiments.phrasing_probe import nearest_task_accuracy


def test_nearest_task_accuracy_counts_own_task_neighbours():
    keys = ["pick up lemon place on plate", "slide open upper cabinet"]
    assert nearest_task_accuracy(keys, [0, 1], keys, [0, 1]) == (1.0, [1.0, 1.0])
    # the same sentences labelled with the other task: every neighbour is "wrong"
    assert nearest_task_accuracy(keys, [1, 0], keys, [0, 1]) == (0.0, [0.0, 0.0])
    overall, per_task = nearest_task_accuracy(
        ["put the lemon on the plate", "open the cabinet"], [0, 1], keys, [0, 1]
    )
    assert overall == 1.0 and per_task == [1.0, 1.0]
