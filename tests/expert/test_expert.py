"""The scripted expert closed loop in MuJoCo, through the safety filter: every task kind, and
the switching behaviours (advance before contact, put back while holding)."""

import pytest

from switchvla.config import load_config
from switchvla.eval.runner import run_trial
from switchvla.eval.scenario import Scenario, Switch
from switchvla.expert.policy import ExpertPolicy
from switchvla.expert.solver import PlacoArmSolver
from switchvla.sim.env import WorkstationEnv


@pytest.fixture(scope="module", params=["workstation1", "workstation2"])
def setup(request):
    config = load_config([f"scene={request.param}", "sim.render=false"])
    env = WorkstationEnv.from_config(config)
    policy = ExpertPolicy(config.robot, config.scene, config.tasks, PlacoArmSolver(env.kinematics))
    return config, env, policy


def test_every_task_succeeds_without_a_switch(setup):
    config, env, policy = setup
    for task in config.tasks:
        trial = run_trial(env, policy, Scenario(task.id, (task.name,), ()), config, seed=3)
        assert trial.result.success, (task.name, trial.result.stages)
        assert trial.unsafe_commands_executed == 0 and trial.collisions == 0
        if task.kind == "pick_place":  # the log says where and how the grasp closed
            held = [
                step
                for step in trial.log
                if step.gripper_command_m < 0.005 and step.gripper_opening_m > 0.005
            ]
            assert held, task.name  # commanded closed, fingers held apart by the object
            offset = held[0].target_offset_m
            assert len(offset) == 3 and (offset[0] ** 2 + offset[1] ** 2) ** 0.5 < 0.02, offset


@pytest.mark.parametrize("phase", ["early", "mid", "late"])
def test_switching_between_arms_and_task_kinds(setup, phase):
    config, env, policy = setup
    first, second = config.tasks[3], config.tasks[0]  # door/push (left arm) -> pick (right arm)
    scenario = Scenario(f"{first.id}->{second.id}", (first.name, second.name), (Switch(phase),))
    trial = run_trial(env, policy, scenario, config, seed=5)
    assert trial.result.success, trial.result.stages
    behaviors = {step.behavior for step in trial.log}
    expected = {"early": 2, "mid": 1, "late": 2}[phase]  # advance, rollback, advance
    assert expected in behaviors
    assert trial.unsafe_commands_executed == 0 and trial.collisions == 0


def test_mid_switch_puts_the_held_object_back(setup):
    config, env, policy = setup
    first, second = config.tasks[0], config.tasks[2]
    scenario = Scenario("put-back", (first.name, second.name), (Switch("mid"),))
    trial = run_trial(env, policy, scenario, config, seed=7)
    assert trial.result.success, trial.result.stages
    assert trial.result.stages[1].behaved
