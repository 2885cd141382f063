"""The training sampler's three branches on a hand-made episode: labels and targets.

Episode: state[k] = k and action[k] = k + 1 (each command moves one unit), so the paper's
a_k (the command that brought the robot to q_k) is k: forward, rollback and advance targets
can be read off directly. Frames 4..6 are in contact.
"""

from __future__ import annotations

import numpy as np
import pytest

from control.home_poses import HomePoses
from control.trajectory import PathLimits, minimum_jerk_path
from switchvla.policies.switchvla.sampling import (
    ADVANCE,
    FORWARD,
    ROLLBACK,
    SwitchSampler,
    command_sequence,
    forward_chunk,
    frames_before_rest,
    home_path_function,
    rollback_chunk,
)

T, K = 10, 4
STATE = np.stack([np.arange(T, dtype=float), np.zeros(T)], axis=1)
ACTION = STATE + np.array([1.0, 0.0])
CONTACT = np.array([0, 0, 0, 0, 1, 1, 1, 0, 0, 0])
COMMANDS = command_sequence(STATE, ACTION)  # a_0 .. a_T = 0 .. 10
TASKS = ["a", "b", "c"]
LIMITS = PathLimits(velocity=np.array([3.0, 3.0]), acceleration=np.array([10.0, 10.0]), dt=1 / 15)
HOMES = HomePoses({"a": [0.0, 0.0], "b": [-2.0, 1.0], "c": [5.0, -1.0]}, LIMITS)


def sampler(p_cur: float, c_pre_window: int = 0, c_pre_flip: float = 0.0) -> SwitchSampler:
    """Algorithm 1's c_pre = c_t unless a window or flip is asked for."""
    return SwitchSampler(
        len(TASKS),
        K,
        p_cur,
        home_path_function(HOMES, TASKS),
        c_pre_window=c_pre_window,
        c_pre_flip=c_pre_flip,
    )


def test_command_sequence_is_the_papers_a():
    np.testing.assert_array_equal(COMMANDS[:, 0], np.arange(T + 1))


def test_forward_targets_the_next_k_commands_padded_with_the_last():
    np.testing.assert_array_equal(forward_chunk(COMMANDS, 3, K)[:, 0], [4, 5, 6, 7])
    np.testing.assert_array_equal(forward_chunk(COMMANDS, 8, K)[:, 0], [9, 10, 10, 10])


def test_rollback_retraces_the_visited_commands_padded_with_a0():
    np.testing.assert_array_equal(rollback_chunk(COMMANDS, 5, K)[:, 0], [4, 3, 2, 1])
    np.testing.assert_array_equal(rollback_chunk(COMMANDS, 2, K)[:, 0], [1, 0, 0, 0])


def test_forward_branch_labels():
    rng = np.random.default_rng(0)
    samples = [sampler(1.0).sample(rng, COMMANDS, CONTACT, 5, 1) for _ in range(200)]
    assert all(s.behavior == FORWARD and s.l_cur == 1 for s in samples)
    assert {s.l_pre for s in samples} == {0, 1, 2}  # l_pre ~ U(all tasks), may equal l
    assert {s.c_pre for s in samples} == {0, 1}  # c_pre ~ U{0, 1}
    assert all(s.contact == 1 for s in samples)  # the contact target is always c_t
    np.testing.assert_array_equal(samples[0].actions[:, 0], [6, 7, 8, 9])


def test_rollback_branch_in_contact():
    rng = np.random.default_rng(1)
    samples = [sampler(0.0).sample(rng, COMMANDS, CONTACT, 5, 1) for _ in range(100)]
    assert all(s.behavior == ROLLBACK for s in samples)
    assert all(s.l_pre == 1 and s.c_pre == 1 and s.contact == 1 for s in samples)
    assert {s.l_cur for s in samples} == {0, 2}  # l_cur ~ U(tasks \ {l})
    np.testing.assert_array_equal(samples[0].actions[:, 0], [4, 3, 2, 1])


def test_advance_branch_out_of_contact_follows_the_minimum_jerk_path_home():
    rng = np.random.default_rng(2)
    samples = [sampler(0.0).sample(rng, COMMANDS, CONTACT, 2, 0) for _ in range(50)]
    assert all(s.behavior == ADVANCE and s.l_pre == 0 and s.c_pre == 0 for s in samples)
    assert {s.l_cur for s in samples} == {1, 2}
    for sample in samples[:4]:
        home = HOMES[TASKS[sample.l_cur]]
        path = minimum_jerk_path(COMMANDS[2], home, LIMITS).targets  # from a_2 = 2
        expected = np.concatenate([path, np.tile(home, (K, 1))])[:K]
        np.testing.assert_allclose(sample.actions, expected)


def test_short_advance_path_is_padded_with_the_home_pose():
    rng = np.random.default_rng(3)
    near = COMMANDS.copy()
    near[2] = [0.05, 0.0]  # a_2 right next to task a's home: a path of one or two steps
    sample = next(
        s
        for s in (sampler(0.0).sample(rng, near, CONTACT, 2, 2) for _ in range(50))
        if s.l_cur == 0
    )
    assert sample.behavior == ADVANCE
    np.testing.assert_allclose(sample.actions, np.tile(HOMES["a"], (K, 1)), atol=0.05)
    np.testing.assert_allclose(sample.actions[-1], HOMES["a"])


def test_a_frame_already_at_the_new_home_is_a_forward_sample():
    """At l_cur's home "advance" would mean standing still where l_cur's demos start moving."""
    rng = np.random.default_rng(6)
    at_home = COMMANDS.copy()
    at_home[2] = [0.01, 0.0]  # within the 0.02 tolerance of task a's home
    samples = [sampler(0.0).sample(rng, at_home, CONTACT, 2, 2) for _ in range(60)]
    advance = [s for s in samples if s.behavior == ADVANCE]
    forward = [s for s in samples if s.behavior == FORWARD]
    assert advance and all(s.l_cur == 1 for s in advance)  # task b's home is far away
    assert forward and all(s.l_cur == 2 for s in forward)  # drawn a: the frame's own task
    assert len(advance) + len(forward) == len(samples)
    np.testing.assert_array_equal(forward[0].actions, forward_chunk(at_home, 2, K))


def test_branch_frequencies_follow_p_cur():
    rng = np.random.default_rng(4)
    s = sampler(0.7)
    behaviors = [s.sample(rng, COMMANDS, CONTACT, 5, 0).behavior for _ in range(2000)]
    assert np.mean(np.array(behaviors) == FORWARD) == pytest.approx(0.7, abs=0.04)
    assert set(behaviors) == {FORWARD, ROLLBACK}  # in contact: never advance


def test_switch_c_pre_is_the_contact_of_a_nearby_frame_in_either_direction():
    """Frame 4 is the first in contact: c_pre from frames 2..6 is 0 for 2 and 3, else 1."""
    rng = np.random.default_rng(7)
    s = sampler(0.0, c_pre_window=2)
    c_pre = np.array([s.sample(rng, COMMANDS, CONTACT, 4, 1).c_pre for _ in range(3000)])
    assert np.mean(c_pre) == pytest.approx(3 / 5, abs=0.03)
    # frame 7 (released after 4..6): a rollback passing it saw contact one frame later
    c_pre = np.array([s.sample(rng, COMMANDS, CONTACT, 7, 1).c_pre for _ in range(3000)])
    assert np.mean(c_pre) == pytest.approx(2 / 5, abs=0.03)
    # far from any transition the window changes nothing
    assert all(s.sample(rng, COMMANDS, CONTACT, 1, 1).c_pre == 0 for _ in range(200))


def test_switch_c_pre_is_flipped_with_c_pre_flip():
    rng = np.random.default_rng(8)
    s = sampler(0.0, c_pre_flip=0.25)
    samples = [s.sample(rng, COMMANDS, CONTACT, 5, 1) for _ in range(4000)]
    assert all(x.contact == 1 and x.behavior == ROLLBACK for x in samples)  # targets unchanged
    assert np.mean([x.c_pre == 0 for x in samples]) == pytest.approx(0.25, abs=0.03)


def test_bad_c_pre_settings_are_refused():
    with pytest.raises(ValueError, match="c_pre_window"):
        sampler(0.5, c_pre_window=-1)
    with pytest.raises(ValueError, match="c_pre_flip"):
        sampler(0.5, c_pre_flip=1.5)


def test_single_task_is_always_forward():
    rng = np.random.default_rng(5)
    one = SwitchSampler(1, K, 0.0, home_path_function(HOMES, ["a"]))
    assert one.sample(rng, COMMANDS, CONTACT, 5, 0).behavior == FORWARD


def test_frames_back_at_the_start_pose_at_the_end_are_not_sampled():
    out_and_back = np.array([[0.0], [0.01], [0.3], [0.6], [0.3], [0.04], [0.0], [0.0]])
    assert frames_before_rest(out_and_back, 0.05) == 5  # frames 5..7 are back home
    assert frames_before_rest(out_and_back, 0.5) == 4
    assert frames_before_rest(np.zeros((4, 2)), 0.05) == 4  # never left: keep all


def grouped_sampler(groups: list[int] | None) -> SwitchSampler:
    return SwitchSampler(len(TASKS), K, 0.5, home_path_function(HOMES, TASKS), task_groups=groups)


def test_instructions_are_drawn_from_the_frame_s_own_scene():
    sampler = grouped_sampler([0, 0, 1])  # tasks a, b in one scene, c alone in another
    rng = np.random.default_rng(0)
    for t in range(200):
        for task in (0, 1):
            s = sampler.sample(rng, COMMANDS, CONTACT, t % T, task)
            assert {s.l_pre, s.l_cur} <= {0, 1}
        alone = sampler.sample(rng, COMMANDS, CONTACT, t % T, 2)
        assert (alone.behavior, alone.l_pre, alone.l_cur) == (FORWARD, 2, 2)


def test_one_group_draws_exactly_what_no_groups_draws():
    ungrouped, grouped = grouped_sampler(None), grouped_sampler([4, 4, 4])
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for t in range(60):
        x = ungrouped.sample(a, COMMANDS, CONTACT, t % T, t % 3)
        y = grouped.sample(b, COMMANDS, CONTACT, t % T, t % 3)
        assert (x.l_pre, x.l_cur, x.c_pre, x.behavior) == (y.l_pre, y.l_cur, y.c_pre, y.behavior)
        np.testing.assert_array_equal(x.actions, y.actions)


def test_task_groups_of_the_wrong_length_are_refused():
    with pytest.raises(ValueError, match="task_groups has 2 entries for 3 tasks"):
        grouped_sampler([0, 1])
