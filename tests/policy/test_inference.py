"""The run-time state machine: (l_pre, l_cur, c_pre) updates, replanning, and what happens to
chunks queued under an old instruction when a new one arrives.

The network's outputs are scripted (`predict` is replaced) so each rule is tested on its own;
the chunk a prediction returns is filled with its call number, so the executed action tells
which chunks were blended.
"""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.policies.common.normalization import NormStats
from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
from switchvla.policies.switchvla.policy_switchvla import (
    ChunkPrediction,
    InferenceSettings,
    SwitchVLAPolicy,
)
from switchvla.policies.switchvla.sampling import ADVANCE, FORWARD, ROLLBACK
from switchvla.policies.task_table import TaskTable
from switchvla.sim.observation import Observation
from tests.policy.helpers import TASKS

A, B, C = (t[1] for t in TASKS[:3])


class Script:
    """Stands in for the network: returns (contact, behavior) pairs in order, records calls."""

    def __init__(self, policy: SwitchVLAPolicy, outputs: list[tuple[float, int]]):
        self.outputs, self.calls = list(outputs), []
        self.policy = policy
        policy.predict = self.predict

    def predict(self, inputs) -> ChunkPrediction:
        p = self.policy
        self.calls.append((p.l_pre, p.l_cur, float(inputs.c_pre[0])))
        contact, behavior = self.outputs.pop(0) if len(self.outputs) > 1 else self.outputs[0]
        value = float(len(self.calls))
        return ChunkPrediction(np.full((8, 16), value), contact, behavior, None)


@pytest.fixture
def make_policy(tiny_config):
    model = SwitchVLAModel(tiny_config)
    stats = {
        "state": NormStats(np.zeros(16), np.ones(16)),
        "action": NormStats(np.zeros(16), np.ones(16)),
    }
    tasks = TaskTable([t[0] for t in TASKS], [t[1] for t in TASKS])

    def make(**settings) -> SwitchVLAPolicy:
        defaults = {"ensemble_horizon": 8, "ensemble_m": 0.0, "settle_steps": 4}
        return SwitchVLAPolicy(model, stats, tasks, InferenceSettings(**{**defaults, **settings}))

    return make


def observation() -> Observation:
    images = {c: np.zeros((32, 32, 3), np.uint8) for c in ("left_wrist", "right_wrist", "top")}
    return Observation(0, 0.0, images, np.zeros(16), {}, {}, {})


def test_first_instruction_and_contact_propagation(make_policy):
    policy = make_policy()
    script = Script(policy, [(0.9, FORWARD), (0.2, FORWARD)])
    obs = observation()
    out = policy.step(obs, A)
    assert (policy.l_pre, policy.l_cur) == (A, A)
    assert script.calls[0] == (A, A, 0.0)  # c_pre starts out of contact
    assert out.contact_probability == pytest.approx(0.9) and policy.c_pre == 1.0
    policy.step(obs, A)
    assert script.calls[1][2] == 1.0  # the predicted contact became the next c_pre
    assert policy.c_pre == 0.0


def test_new_instruction_drops_queued_chunks_and_acts_at_once(make_policy):
    policy = make_policy()
    Script(policy, [(0.9, FORWARD)] * 3 + [(0.9, ROLLBACK)])
    obs = observation()
    for _ in range(3):
        policy.step(obs, A)
    assert len(policy.ensembler) == 3
    out = policy.step(obs, B)
    assert out.info["instruction_changed"] and out.info["replanned"]
    assert len(policy.ensembler) == 1
    np.testing.assert_array_equal(out.action, np.full(16, 4.0))  # only the new chunk acts
    assert (policy.l_pre, policy.l_cur) == (A, B)


def test_keep_mode_blends_the_old_chunks(make_policy):
    policy = make_policy(on_new_instruction="keep")
    Script(policy, [(0.0, FORWARD)])
    obs = observation()
    for _ in range(3):
        policy.step(obs, A)
    out = policy.step(obs, B)
    np.testing.assert_allclose(out.action, np.full(16, np.mean([1, 2, 3, 4])))


def test_rollback_keeps_l_pre_until_contact_ends_then_advance_settles(make_policy):
    policy = make_policy()
    outputs = [(0.9, FORWARD)] + [(0.9, ROLLBACK)] * 6 + [(0.1, ADVANCE)]
    script = Script(policy, outputs)
    obs = observation()
    policy.step(obs, A)
    for _ in range(6):  # longer than settle_steps = 4: still rolling back, l_pre stays A
        out = policy.step(obs, B)
        assert (policy.l_pre, policy.l_cur) == (A, B) and out.behavior == ROLLBACK
    assert all(call[:2] == (A, B) and call[2] == 1.0 for call in script.calls[1:7])
    out = policy.step(obs, B)
    assert out.behavior == ADVANCE
    assert (policy.l_pre, policy.l_cur) == (B, B)  # advance: l_pre <- l_cur at once


def test_forward_under_the_new_instruction_settles_after_a_chunk(make_policy):
    policy = make_policy()
    script = Script(policy, [(0.0, FORWARD)])
    obs = observation()
    policy.step(obs, A)
    policy.step(obs, B)
    for _ in range(2):
        policy.step(obs, B)
        assert policy.l_pre == A
    policy.step(obs, B)  # settle_steps = 4 steps executed under B
    assert policy.l_pre == B
    policy.step(obs, B)
    assert script.calls[-1][:2] == (B, B)


def test_advance_waits_for_the_chunk_when_configured(make_policy):
    policy = make_policy(settle_on_advance=False)
    Script(policy, [(0.0, FORWARD), (0.0, ADVANCE)])
    obs = observation()
    policy.step(obs, A)
    policy.step(obs, B)
    assert policy.l_pre == A
    for _ in range(3):
        policy.step(obs, B)
    assert policy.l_pre == B


def test_switch_during_rollback_keeps_the_task_being_undone(make_policy):
    policy = make_policy()
    Script(policy, [(0.9, FORWARD), (0.9, ROLLBACK)])
    obs = observation()
    policy.step(obs, A)
    policy.step(obs, B)
    policy.step(obs, C)
    assert (policy.l_pre, policy.l_cur) == (A, C)


def test_replan_every_n_steps_keeps_overlapping_chunks(make_policy):
    policy = make_policy(replan_every=3)
    script = Script(policy, [(0.0, FORWARD)])
    obs = observation()
    outputs = [policy.step(obs, A) for _ in range(9)]
    assert [o.info["replanned"] for o in outputs] == [True, False, False] * 3
    assert len(script.calls) == 3
    np.testing.assert_allclose(outputs[7].action, np.full(16, 2.0))  # chunks 1, 2, 3 at step 7
    np.testing.assert_allclose(outputs[8].action, np.full(16, 2.5))  # chunk 1 (0..7) expired


def test_reset_forgets_everything(make_policy):
    policy = make_policy()
    Script(policy, [(0.9, FORWARD)])
    policy.step(observation(), A)
    policy.reset()
    assert (policy.l_pre, policy.l_cur, policy.c_pre, len(policy.ensembler)) == (None, None, 0.0, 0)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="on_new_instruction"):
        InferenceSettings.from_dict({"on_new_instruction": "ignore"})
    with pytest.raises(ValueError, match="replan_every"):
        InferenceSettings.from_dict({"replan_every": 31})
    with pytest.raises(ValueError, match="unknown inference settings"):
        InferenceSettings.from_dict({"horizon": 3})


def test_unensembled_grippers_need_the_gripper_entries(make_policy, tiny_config):
    with pytest.raises(ValueError, match="gripper_dims"):
        make_policy(ensemble_gripper=False)
    assert InferenceSettings.from_dict({"ensemble_gripper": False}).ensemble_gripper is False


def test_gripper_entries_must_lie_in_the_action(make_policy, tiny_config):
    from switchvla.policies.switchvla.policy_switchvla import SwitchVLAPolicy

    base = make_policy()
    with pytest.raises(ValueError, match=r"gripper_dims \[16\]"):
        SwitchVLAPolicy(base.model, base.stats, base.tasks, base.settings, gripper_dims=[14, 16])


def test_relative_chunks_come_back_as_absolute_targets(tiny_config):
    """A relative model's chunk is offsets from the joints it was planned at: `predict` adds
    the (denormalised) state back on the arm entries and leaves the grippers as predicted."""
    config = tiny_config.with_overrides(relative_actions=True, absolute_action_dims=[14, 15])
    model = SwitchVLAModel(config)
    stats = {
        "state": NormStats(np.full(16, 0.5), np.full(16, 2.0)),
        "action": NormStats(np.zeros(16), np.full(16, 0.1)),
    }
    tasks = TaskTable([t[0] for t in TASKS], [t[1] for t in TASKS])
    policy = SwitchVLAPolicy(model, stats, tasks, InferenceSettings(ensemble_horizon=8))
    obs = observation()
    obs.joint_positions[:] = np.linspace(-1.0, 1.0, 16)
    policy.step(obs, A)
    inputs = policy.observation_inputs(obs)
    policy.generator.manual_seed(0)
    chunk = policy.predict(inputs).actions
    policy.generator.manual_seed(0)
    raw = stats["action"].denormalize(
        model.sample(inputs, num_steps=policy.settings.num_steps, generator=policy.generator)
        .actions[0]
        .detach()
        .numpy()
    )
    assert chunk.shape == raw.shape == (config.chunk_size, 16)
    np.testing.assert_allclose(chunk[:, :14], raw[:, :14] + obs.joint_positions[:14], atol=1e-5)
    np.testing.assert_allclose(chunk[:, 14:], raw[:, 14:], atol=1e-6)
