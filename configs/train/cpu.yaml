# A short run of the CPU model preset on this kind of 2-core machine (see policy README):
# a larger lr than the paper's 5e-5 (measured: 5e-5 barely moves a random-initialised small
# model in a few hundred steps), a faster EMA, frequent held-out evaluations.
defaults:
  - default
  - _self_
name: cpu
steps: 300
batch_size: 32
lr: 3.0e-4
ema_decay: 0.99
eval_every: 50
eval_samples: 128
checkpoint_every: 50
