"""Held-out episodes: a split by episode, stratified by task, shared by every trainer."""

from __future__ import annotations

import numpy as np


def split_episodes(
    task_of_episode: list[int], holdout_fraction: float, seed: int
) -> tuple[list[int], list[int]]:
    """(train, held-out) episode indices: per task round(fraction * n) held out (at least one
    when the task has two or more episodes, none when it has one)."""
    rng = np.random.default_rng(seed)
    train, held = [], []
    by_task: dict[int, list[int]] = {}
    for episode, task in enumerate(task_of_episode):
        by_task.setdefault(task, []).append(episode)
    for task in sorted(by_task):
        episodes = list(rng.permutation(by_task[task]))
        n_held = 0
        if holdout_fraction > 0 and len(episodes) >= 2:
            n_held = min(max(1, round(holdout_fraction * len(episodes))), len(episodes) - 1)
        held += [int(e) for e in episodes[:n_held]]
        train += [int(e) for e in episodes[n_held:]]
    return sorted(train), sorted(held)
