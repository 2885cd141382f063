"""The shipped default checkpoints (one per workstation): their cards' claims hold, and each
drives its robot closed loop.

The closed-loop check is short (a few seconds of the scene's first task): the policy must
start the task under its first instruction (forward, the acting gripper moving towards its
object), and the filter must have executed nothing unsafe with no collision recorded by MuJoCo.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from switchvla.config import compose_config, load_config
from switchvla.eval.runner import run_trial, tcp_locator
from switchvla.eval.scenario import parse_scenario
from switchvla.policies.interface import BEHAVIORS
from switchvla.policies.loading import camera_overrides, load_policy
from switchvla.runtime.resting_filter import RestingFilter
from switchvla.sim.env import WorkstationEnv
from switchvla.training.recipe import load_recipe
from switchvla.training.trainer import prepare_overrides

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("workstation1", "workstation2")


#: Robot keys a shipped config.yaml records at the top level and the robot file now keeps
#: under `gripper:` (same values).
MOVED_INTO_GRIPPER = ("finger_links", "hand_frame", "tcp_frame")


def _subset(made, recorded):
    """`made` limited to the keys `recorded` has, for dicts (sections gained keys since)."""
    if isinstance(made, dict) and isinstance(recorded, dict):
        return {key: _subset(made.get(key), value) for key, value in recorded.items()}
    return made


@pytest.mark.parametrize("scene", SCENES)
def test_the_recipe_trains_the_shipped_checkpoint_with_its_recorded_configuration(scene):
    """The recipe is the record: its continuation stage composes the configuration the shipped
    policy was trained with (robot, scene, simulator, policy, training, datasets), apart from
    where the run and its start were written. Keys the shipped file lacks are run-time settings
    added after it was trained (e.g. the filter's limits list) and are not compared."""
    recipe = load_recipe(scene)
    continuation = {stage.name: stage for stage in recipe.stages}["continuation"]
    composed = compose_config(prepare_overrides(list(continuation.args)))
    shipped = yaml.safe_load((ROOT / "checkpoints" / scene / "config.yaml").read_text())
    for section in ("robot", "scene", "sim", "policy", "train", "dataset", "seed"):
        recorded, made = shipped[section], composed[section]
        if section == "robot":  # the gripper's frames and fingers moved into its own section
            made = dict(made, **{key: made["gripper"][key] for key in MOVED_INTO_GRIPPER})
        if isinstance(recorded, dict):
            made = {key: _subset(made[key], recorded[key]) for key in recorded}
        if section == "train":
            for key in ("run_dir", "init_from"):
                recorded, made = dict(recorded, **{key: None}), dict(made, **{key: None})
        assert made == recorded, section
    assert Path(composed["train"]["init_from"]) == recipe.work_dir / "state"
    card = (ROOT / "checkpoints" / scene / "MODEL_CARD.md").read_text()
    assert f"python -m switchvla.train recipe={scene}" in card  # the card names its recipe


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
    if (shipped / "pose_estimator.safetensors").is_file():  # it reads the poses off its cameras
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
