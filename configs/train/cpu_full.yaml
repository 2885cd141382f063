# The budget of the shipped checkpoints: the CPU model preset on a full workstation dataset
# (200 demonstrations), alone on this kind of 2-core machine (43 samples/s with 2 threads;
# with another job on the other core use train.threads=1: 25 samples/s). Same lr as `cpu`.
defaults:
  - cpu
  - _self_
name: cpu_full
steps: 6000
ema_decay: 0.995
threads: 2
eval_every: 250
eval_samples: 256
checkpoint_every: 100
