"""One processor for training and run time: a training batch and the run-time policy turn the
same recorded frame into the same model inputs, and predicted chunks come back as targets."""

from __future__ import annotations

import numpy as np
import torch

from switchvla.config import load_config
from switchvla.policies.switchvla.configuration_switchvla import make_config
from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
from switchvla.policies.switchvla.policy_switchvla import SwitchVLAPolicy
from switchvla.sim.observation import Observation
from switchvla.training.batches import TrainingData, to_model
from switchvla.training.trainer import compose_config, path_limits


def test_a_recorded_frame_becomes_the_same_inputs_in_training_and_at_run_time(
    dataset_dir, tmp_path
):
    grippers = load_config(["scene=workstation1"]).robot.gripper_indices
    config = make_config(
        "tiny", observation="state", object_names=["lemon", "plate"],
        relative_actions=True, absolute_action_dims=grippers,
    )  # fmt: skip
    limits = path_limits(compose_config(["scene=workstation1"]))
    data = TrainingData(dataset_dir, config, limits, p_cur=1.0, cache_dir=tmp_path / "c")
    frame = int(data.train_frames[5])
    batch = data.batch_at(np.random.default_rng(0), np.array([frame]))
    inputs, _ = to_model(batch, data.tokens())

    torch.manual_seed(0)
    policy = SwitchVLAPolicy(SwitchVLAModel(config, load_pretrained=False), data.stats, data.tasks)
    task = data.tasks.instructions[data.episode_task[data.arrays.episode_index[frame]]]
    policy.l_pre = policy.l_cur = task
    poses = data.arrays.object_poses[frame].reshape(-1, 7)
    seen = Observation(
        step=0, time_s=0.0, images={}, joint_positions=data.arrays.state[frame],
        object_poses={n: poses[k] for k, n in enumerate(config.object_names)},
        articulations={}, gripper_contacts={},
    )  # fmt: skip
    run_time = policy.observation_inputs(seen)
    torch.testing.assert_close(run_time.state, inputs.state)
    torch.testing.assert_close(run_time.object_poses, inputs.object_poses)
    torch.testing.assert_close(run_time.l_cur.values, inputs.l_cur.values)  # forward: l = task

    # A chunk in the model's frame comes back as the absolute targets it was made from.
    joints = data.arrays.state[frame]
    targets = data.stats["action"].denormalize(batch.actions[0])  # relative offsets
    absolute = targets.copy()
    absolute[:, :14] += joints[:14]
    back = policy.processor.actions_from_model(batch.actions[0], joints)
    np.testing.assert_allclose(back, absolute, atol=1e-5)
    np.testing.assert_allclose(
        policy.processor.actions_to_model(back[None], joints[None])[0], batch.actions[0], atol=1e-4
    )
