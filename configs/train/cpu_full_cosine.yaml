# cpu_full with the learning rate decayed on half a cosine to lr_min at the last step, instead
# of held at 1e-3: the recipe compared against cpu_full's constant lr on the same data and steps.
defaults:
  - cpu_full
  - _self_
name: cpu_full_cosine
lr_schedule: cosine
lr_min: 1.0e-5
