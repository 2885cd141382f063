"""The shipped default checkpoints (one per workstation): their cards' claims hold, and each
drives its robot closed loop.

The closed-loop check is short (a few seconds of the scene's first task): the policy must
start the task under its first instruction (forward, the acting gripper moving towards its
object), and the filter must have executed nothing unsafe with no collision recorded by MuJoCo.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.eval.runner import run_trial, tcp_locator
from switchvla.eval.scenario import parse_scenario
from switchvla.policies.interface import BEHAVIORS
from switchvla.policies.loading import camera_overrides, load_policy
from switchvla.runtime.resting_filter import RestingFilter
from switchvla.sim.env import WorkstationEnv

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("workstation1", "workstation2")


@pytest.mark.parametrize("scene", SCENES)
def test_the_shipped_checkpoint_has_its_card_and_held_out_curves(scene):
    shipped = ROOT / "checkpoints" / scene
    for name in ("policy.pt", "MODEL_CARD.md", "config.yaml", "metrics.csv", "metrics.png"):
        assert (shipped / name).is_file(), name
    with (shipped / "metrics.csv").open() as file:
        rows = list(csv.DictReader(file))
    first, last = rows[0], rows[-1]
    assert float(last["eval_action_mse"]) < float(first["eval_action_mse"])
    assert float(last["eval_contact_acc"]) >= 0.9
    assert float(last["eval_behavior_acc"]) >= 0.9


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES)
def test_the_shipped_checkpoint_starts_its_task_safely(scene):
    shipped = ROOT / "checkpoints" / scene
    views = camera_overrides(shipped)  # the wrist mount it was trained on, as eval and run do
    config = load_config([f"scene={scene}", "criteria.stage_timeout_s=5", *views])
    env = WorkstationEnv.from_config(config)
    policy = load_policy(shipped, config, device="cpu")
    scenario = parse_scenario(
        {"tasks": [config.tasks[0].name], "switches": []}, config.tasks, name="short"
    )
    task = scenario.resolve(config.tasks)[0]
    locate = tcp_locator(env)
    start = env.reset(11)
    target = np.asarray(start.object_poses[task.target][:3])
    before = np.linalg.norm(locate(start, task.arm) - target)
    trial = run_trial(env, policy, scenario, config, seed=11)
    after = np.linalg.norm(locate(env.observe(), task.arm) - target)
    env.close()
    assert trial.unsafe_commands_executed == 0 and trial.collisions == 0
    first_second = [BEHAVIORS[step.behavior] for step in trial.log[:15]]
    assert first_second.count("forward") >= 12, first_second
    assert after < before - 0.05, (before, after)  # moved at least 5 cm towards its object
    if (shipped / "pose_estimator.pt").is_file():  # it reads the poses off its cameras
        errors = [s.target_estimate_error_m for s in trial.log if s.target_estimate_error_m]
        assert len(errors) == len(trial.log)
        assert np.median(np.linalg.norm(errors, axis=1)) < 0.03  # within 3 cm, mostly
        turns = [s.target_estimate_yaw_error_rad for s in trial.log]
        assert all(t is not None and -np.pi <= t <= np.pi for t in turns)
        assert task.target in policy.addition(RestingFilter).objects  # the filter is on ...
        assert all(s.target_raw_estimate_error_m is not None for s in trial.log)  # ... logged


def test_the_grippers_can_follow_the_newest_chunk_of_a_shipped_checkpoint():
    """`+policy.inference.ensemble_gripper=false` reaches the ensembler with the robot's
    gripper entries (the arms' joints stay blended)."""
    config = load_config(["scene=workstation1", "+policy.inference.ensemble_gripper=false"])
    policy = load_policy(ROOT / "checkpoints" / "workstation1", config, device="cpu")
    latest = policy.policy.ensembler.latest
    assert latest == [config.robot.gripper_index(i) for i in (0, 1)] == [14, 15]
    assert (
        load_policy(ROOT / "checkpoints" / "workstation1", load_config([])).policy.ensembler.latest
        == []
    )
