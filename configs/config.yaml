# Top-level composition. Override groups on the command line, e.g. `scene=workstation2`.
defaults:
  - robot: dual_panda
  - scene: workstation1
  - sim: default
  - optional controller: default
  - criteria: default
  - perception: default
  - recovery: default
  - _self_

seed: 0
output_dir: outputs
