# Optimiser and budget (paper appendix A.4): AdamW lr 5e-5, weight decay 1e-4, 5 warm-up steps
# then constant, EMA weights. Batch size is per process (global = batch_size x processes).
name: default
steps: 30000
batch_size: 32
lr: 5.0e-5
weight_decay: 1.0e-4
betas: [0.9, 0.95]
warmup_steps: 5
lr_schedule: constant     # constant (paper) | cosine: down to lr_min at `steps`
lr_min: 0.0
grad_clip: 1.0
ema_decay: 0.999
bf16: false                # bfloat16 autocast for the forward pass
device: auto               # auto (cuda if present) | cpu | cuda
threads: 0                 # torch threads per process (0: cores / processes)
seed: 0
holdout_fraction: 0.2      # held-out episodes per task (at least one where a task has two)
split_seed: 0
eval_every: 500
eval_samples: 256
checkpoint_every: 500
# null: <output_dir>/train/<scene>-<policy>-<model preset>; the same command resumes there.
run_dir: null
# A policy checkpoint to start from (its EMA weights; fresh optimizer, step 0), e.g. to train a
# finished run longer. null: random initialisation (+ the pretrained backbone where configured).
init_from: null
