# A short run of the CPU model preset on this kind of 2-core machine (docs/experiments/policy-speed.md):
# a larger lr than the paper's 5e-5, a faster EMA, frequent held-out evaluations.
# lr measured on /tmp/ds3 (12 episodes; held-out action MSE, normalised, after 100 / 300 steps):
# 5e-5: 1.73 / -, 3e-4: 0.90 / 0.57, 1e-3: 0.71 / 0.31 (contact acc 0.98, behavior acc 0.90).
defaults:
  - default
  - _self_
name: cpu
steps: 300
batch_size: 32
lr: 1.0e-3
ema_decay: 0.99
eval_every: 50
eval_samples: 128
checkpoint_every: 50
