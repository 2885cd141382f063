# The paper's Diffusion Policy baseline on workstation1, trained as the shipped
# `checkpoints/workstation1`: `python -m switchvla.train recipe=workstation1-diffusion`. The same
# demonstrations (the collect stages are the shipped recipe's: a dataset already there is reused),
# the same budget (train=cpu_full, 4000 steps at the constant learning rate, then 8000 trained on
# with a cosine decay, batch 32, 1 torch thread) and the same perception (a state policy on the
# recorded poses, the shipped checkpoint's pose estimator attached: the object poses come off the
# three cameras at run time). Current instruction only, forward samples only, no contact or
# behavior head (configs/policy/diffusion.yaml). Finished stages are recorded in
# `<work_dir>/recipe-state.json`; `recipe.dry_run=true` prints the commands.
name: workstation1-diffusion
description: >-
  The Diffusion Policy (Chi et al.'s 1-D U-Net, language-conditioned) baseline on workstation1:
  the shipped SwitchVLA's demonstrations, training budget and pose estimator.
scene: workstation1
work_dir: outputs/recipes/workstation1-diffusion
dest: ${work_dir}/checkpoint
params:
  policy: diffusion
  data_dir: data
  episodes_per_task: 50
  prelude_episodes_per_task: 100
  workers: 2
  state_steps: 4000
  cosine_steps: 8000
  eval_every: 250
  # The tilted wrist camera both shipped policies were trained and evaluated with.
  wrist_rpy: "robot.wrist_camera.rpy=[-2.7053,0.0,-1.5707963]"
  datasets: "[${params.data_dir}/ws1-dart-tilt,${params.data_dir}/ws1-dart-tilt-pre]"
  # The shipped checkpoint's pose estimator (the perception of the shipped rows), or
  # its hand-relative estimator: `recipe=workstation1` makes it from nothing as
  # `outputs/recipes/workstation1/hand-relative/pose_estimator.safetensors`.
  estimator: checkpoints/workstation1/pose_estimator.safetensors
stages:
  - name: collect
    about: 200 demonstrations with DART noise (the shipped recipe's)
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.episodes_per_task}",
           --out, "${params.data_dir}/ws1-dart-tilt", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0", "${params.wrist_rpy}"]
  - name: collect-prelude
    about: 400 more, half starting where another task left the scene (the shipped recipe's)
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.prelude_episodes_per_task}",
           --out, "${params.data_dir}/ws1-dart-tilt-pre", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0",
           --prelude-fraction, "0.5", --seed-base, "2000", "${params.wrist_rpy}"]
  - name: state-policy
    about: the baseline at the constant learning rate
    module: switchvla.train
    args: ["scene=${scene}", "policy=${params.policy}", "dataset=${params.datasets}", train=cpu_full,
           "train.steps=${params.state_steps}", "train.eval_every=${params.eval_every}",
           train.threads=1, "train.run_dir=${work_dir}/state"]
  - name: continuation
    about: trained on from the constant-rate run with a cosine decay
    module: switchvla.train
    args: ["scene=${scene}", "policy=${params.policy}", "dataset=${params.datasets}", train=cpu_full,
           "train.steps=${params.cosine_steps}", "train.eval_every=${params.eval_every}",
           train.lr_schedule=cosine, train.lr_min=1e-05, train.threads=1,
           "train.init_from=${work_dir}/state", "train.run_dir=${work_dir}/continuation"]
  - name: ship
    about: the continuation's checkpoint folder with its model card
    module: switchvla.training.ship
    args: ["${work_dir}/continuation", "${work_dir}/state-checkpoint"]
  - name: attach
    about: the pose estimator attached; the folder `run` and `eval` load
    module: switchvla.training.estimator
    args: [attach, "${params.estimator}", "${work_dir}/state-checkpoint", "${dest}"]
