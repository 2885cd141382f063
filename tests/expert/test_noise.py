"""Execution noise (DART): its size, its smoothness, and its fade around gripper changes."""

import numpy as np
import pytest

from switchvla.expert.noise import ExecutionNoise, NoiseSettings

DT = 1 / 15
ARM, GRIPPER = slice(0, 7), 7


def noise(sigma=0.02, fade_s=1.0, seed=0) -> ExecutionNoise:
    return ExecutionNoise(
        NoiseSettings(sigma, 0.7, fade_s), ARM, GRIPPER, 0.04, DT, np.random.default_rng(seed)
    )


def open_plan(n: int) -> np.ndarray:
    plan = np.zeros((n, 8))
    plan[:, GRIPPER] = 0.04
    return plan


def test_offsets_have_the_stationary_std_and_leave_the_gripper_alone():
    n = noise()
    plan = open_plan(40)
    offsets = np.array([n.perturb(plan[0], plan[1:]) - plan[0] for _ in range(6000)])
    assert np.all(offsets[:, GRIPPER] == 0)
    assert np.std(offsets[:, ARM]) == pytest.approx(0.02, rel=0.15)
    x = offsets[:, 0]
    lag1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert lag1 == pytest.approx(np.exp(-DT / 0.7), abs=0.03)  # smooth (OU), not white


def test_noise_fades_out_before_a_gripper_change_and_acts_only_while_open():
    n = noise()
    fade = n.fade_steps  # 15 steps at 15 Hz
    plan = open_plan(3 * fade)
    plan[fade:, GRIPPER] = 0.0  # the gripper closes at step `fade`
    size = []
    for t in range(len(plan)):
        size.append(np.abs(n.perturb(plan[t], plan[t + 1 :]) - plan[t]).max())
    size = np.array(size)
    assert size[fade] == 0.0  # on the plan at the change
    assert size[fade - 1] < size[0]  # ramping down before it
    assert size[fade:].max() == 0.0  # and none while the gripper is closed
    plan[2 * fade :, GRIPPER] = 0.04  # it opens again
    n = noise(seed=1)
    size = np.array(
        [np.abs(n.perturb(plan[t], plan[t + 1 :]) - plan[t]).max() for t in range(len(plan))]
    )
    assert size[2 * fade] == 0.0
    assert size[2 * fade + 1 : 2 * fade + 3].max() < 0.5 * size[: fade // 2].max()  # ramping up


def test_zero_sigma_is_the_plan_and_bad_settings_are_refused():
    n = noise(sigma=0.0)
    plan = open_plan(5)
    np.testing.assert_array_equal(n.perturb(plan[0], plan[1:]), plan[0])
    with pytest.raises(ValueError, match="sigma"):
        NoiseSettings(sigma=-0.1)
    with pytest.raises(ValueError, match="tau"):
        NoiseSettings(tau=0.0)
