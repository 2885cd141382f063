# Top-level composition. Override groups on the command line, e.g. `scene=workstation2`.
defaults:
  - robot: dual_panda
  - scene: workstation1
  - sim: default
  - optional controller: default
  - criteria: default
  - perception: default
  - recovery: default
  - phrasing: default
  - _self_

seed: 0
output_dir: outputs
# true: `load_policy` (run, eval) also reads old pickled checkpoints (policy.pt,
# pose_estimator.pt) with torch.load(weights_only=True); convert them instead:
# python -m switchvla.policies.convert DIR.
allow_legacy_pickle: false
