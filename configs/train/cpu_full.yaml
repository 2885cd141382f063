# The budget of the shipped checkpoints: the CPU model preset on a full workstation dataset
# (200 demonstrations), on this kind of 2-core machine with one torch thread (the other core
# stays free for the simulator or evaluation). Same lr as `cpu` (measured there).
defaults:
  - cpu
  - _self_
name: cpu_full
steps: 3000
ema_decay: 0.995
threads: 1
eval_every: 250
eval_samples: 256
checkpoint_every: 100
