# SwitchVLA-base + contact (Table 5): contact in and out and the switching sampler, no
# behavior head.
name: vla_base_contact
# Model preset (switchvla/policies/switchvla/configuration_switchvla.py): tiny | cpu | florence2_base.
model: cpu
# Field overrides of the preset, e.g. {chunk_size: 100, text: {d_model: 256}}.
model_overrides: {}
# rgb: camera images (DaViT tokens); state: privileged object poses (fast experiments).
observation: rgb
# With observation state: a pose_estimator.safetensors (switchvla.training.estimator) whose poses,
# read off the images, the policy trains on in place of the recorded ones; null: recorded.
pose_estimator: null
# true: arm joints of each chunk as offsets from the joints at its start, grippers absolute
# (switchvla/policies/common/action_frame.py); false: absolute joint targets.
relative_actions: false
# A local Florence-2-base folder for from_pretrained (florence2_base); null: random weights.
pretrained_path: null
use_previous_instruction: true
use_contact: true
use_behavior: false
# Probability of a forward sample; the rest are rollback (in contact) or advance (not).
p_cur: 0.5
# Probability that a training sample's instruction (each of l_pre and l_cur) is one of its
# task's training paraphrases (configs/phrasing, switchvla/tasks/phrasing.py) instead of
# the canonical instruction; 0: canonical only, as the shipped policies were trained.
paraphrase_probability: 0.0
# Episode frames after the robot is back within this of its start pose are not sampled
# (null: all frames): at home, 'done, stay' and 'start, go' differ only by a few pixels.
rest_tolerance: 0.05
# Previous contact of rollback/advance samples: the contact of a frame within this many frames
# of t (either direction), flipped with c_pre_flip; c_pre = c_t (window 0, flip 0) lets the
# contact head copy its input after a switch (switchvla/policies/switchvla/sampling.py).
c_pre_window: 4
c_pre_flip: 0.1
# object_position > 0: the auxiliary loss of a head that predicts each object's table xy from
# the keypoints and joints (with model_overrides.keypoint_channels > 0), else from the condition
# tokens (training only; configuration_switchvla.py).
loss_weights: {action: 1.0, contact: 1.0e-2, behavior: 1.0e-4, object_position: 0.0}
# Run-time settings (switchvla/policies/switchvla/policy_switchvla.py InferenceSettings), stored in checkpoints.
inference:
  ensemble_horizon: 30       # first 30 actions of each chunk are ensembled (paper)
  ensemble_m: 0.01           # ACT weights exp(-m i), i = 0 the oldest prediction
  replan_every: 2            # a chunk every n steps (the paper: 1). 2 halves the mean step
                             # cost (cpu preset: chunk 56 ms, loop 16 Hz at 1, 28 Hz at 2)
  num_steps: 10              # Euler steps of the flow
  settle_steps: 30           # l_pre <- l_cur once a chunk ran under the new instruction
  settle_on_advance: true    # ... and at once when advance is predicted (paper)
  ensemble_gripper: true     # false: the grippers follow the newest chunk (ensembling.py)
  contact_threshold: 0.5
  on_new_instruction: drop   # drop | keep the chunks queued under the old instruction
  torch_threads: 1           # torch threads when the policy is built (0: leave); 1 measured best
                             # beside the renderer on 2 cores (p99 90 ms vs 1.6 s with 2)
  seed: 0
