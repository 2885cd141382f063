# Diffusion Policy (the paper's baseline; Chi et al.): a 1-D temporal U-Net denoising the chunk,
# FiLM-conditioned on the state and the pooled instruction, trained by this project's trainer on
# the same batches as vla_base. Current instruction only, forward samples only, no contact input
# or head, no behavior head.
name: diffusion
# The model family (switchvla/policies/families.py): which network `model` is a preset of.
family: diffusion
# Model preset (switchvla/policies/diffusion/configuration_diffusion.py): tiny | cpu (sized like
# SwitchVLA's cpu preset: same budget).
model: cpu
# Field overrides of the preset, e.g. {down_dims: [64, 128, 256], clip_sample: 5.0}.
model_overrides: {}
# The baselines read the state observation only (joints + object poses): the pose estimator
# attached to the checkpoint reads them off the cameras at run time, as for the shipped policies.
observation: state
# A pose_estimator.safetensors (switchvla.training.estimator) whose poses, read off the images,
# the policy trains on in place of the recorded ones; null: recorded (as the shipped policies).
pose_estimator: null
# true: arm joints of each chunk as offsets from the joints at its start, grippers absolute
# (switchvla/policies/common/action_frame.py); false: absolute joint targets.
relative_actions: false
# Fixed for a baseline (the trainer refuses other values): vla_base's inputs and samples.
use_previous_instruction: false
use_contact: false
use_behavior: false
p_cur: 1.0
# Probability that a training sample's instruction (each of l_pre and l_cur) is one of its
# task's training paraphrases (configs/phrasing, switchvla/tasks/phrasing.py) instead of
# the canonical instruction; 0: canonical only, as the shipped policies were trained.
paraphrase_probability: 0.0
# Episode frames after the robot is back within this of its start pose are not sampled
# (null: all frames): at home, 'done, stay' and 'start, go' differ only by a few pixels.
rest_tolerance: 0.05
# Run-time settings (switchvla/policies/switchvla/policy_switchvla.py InferenceSettings), stored
# in checkpoints: the shipped policies' ensembling, so the rows differ by the network only.
inference:
  ensemble_horizon: 30       # first 30 actions of each chunk are ensembled (ACT's ensembling)
  ensemble_m: 0.01           # ACT weights exp(-m i), i = 0 the oldest prediction
  replan_every: 2            # a chunk every n steps, as the shipped policies
  num_steps: 10              # DDIM steps (of the 100 DDPM training steps)
  settle_steps: 30
  settle_on_advance: true
  ensemble_gripper: true
  contact_threshold: 0.5
  on_new_instruction: drop   # drop | keep the chunks queued under the old instruction
  torch_threads: 1
  seed: 0
