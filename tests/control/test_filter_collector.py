"""The filter step keeps Python's cyclic garbage collector out: it leaves no cyclic garbage,
and no collection starts inside it (a full one costs time in proportion to the whole heap)."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from control.safety_filter import SafetyFilter


@pytest.fixture()
def steps(kinematics, robot, near_command):
    """50 steps of both arms pushed into each other: rows, QPs and reports with reasons."""
    filt = SafetyFilter(kinematics)
    filt.reset(near_command)
    proposal = near_command.copy()
    proposal[0] -= 0.3
    proposal[7] += 0.3

    def run() -> None:
        current = near_command
        for _ in range(50):
            current, report = filt.filter(current, proposal)
            assert report.active is not None  # the lazily worked-out parts too

    return run


def test_filter_steps_leave_no_cyclic_garbage(steps):
    gc.collect()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        steps()
        assert gc.collect() == 0
    finally:
        if was_enabled:
            gc.enable()


def test_no_collection_starts_inside_a_filter_step(steps, monkeypatch):
    inside, collections = [False], []
    original = SafetyFilter.filter

    def step(self, current, proposal):  # no tuple of arguments: nothing allocated before
        inside[0] = True
        try:
            return original(self, current, proposal)
        finally:
            inside[0] = False

    def record(phase: str, info: dict) -> None:
        if phase == "start":
            collections.append(inside[0])

    monkeypatch.setattr(SafetyFilter, "filter", step)
    threshold = gc.get_threshold()
    gc.callbacks.append(record)
    gc.set_threshold(1)  # any allocation would start a collection
    try:
        steps()
    finally:
        gc.set_threshold(*threshold)
        gc.callbacks.remove(record)
    assert collections and not any(collections)  # collections ran, none inside a step


def test_a_filter_step_leaves_the_collector_as_it_found_it(kinematics, robot):
    filt = SafetyFilter(kinematics)
    filt.reset(robot.home_command)
    assert gc.isenabled()
    filt.filter(robot.home_command, robot.home_command)
    assert gc.isenabled()
    gc.disable()
    try:
        filt.filter(robot.home_command, np.full(16, np.nan))
        assert not gc.isenabled()
    finally:
        gc.enable()
