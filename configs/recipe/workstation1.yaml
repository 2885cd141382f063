# The shipped `checkpoints/workstation1`, from nothing: `python -m switchvla.train recipe=workstation1`.
# Every stage is a project command; the runner records finished stages in
# `<work_dir>/recipe-state.json` and each command resumes itself, so a killed run continues
# where it stopped. Override any field: `recipe.params.state_steps=20 recipe.work_dir=/tmp/w1`.
name: workstation1
description: >-
  SwitchVLA (state policy, P_cur 0.7) reading the object poses off the three cameras through a
  pose estimator fine-tuned with hand-relative wrist heads.
scene: workstation1
work_dir: outputs/recipes/workstation1
# Where the finished checkpoint goes; `recipe.dest=checkpoints/workstation1` replaces the shipped one.
dest: ${work_dir}/checkpoint
params:
  data_dir: data
  episodes_per_task: 50
  prelude_episodes_per_task: 100
  workers: 2
  state_steps: 4000
  cosine_steps: 8000
  estimator_steps: 4000
  finetune_steps: 2500
  eval_every: 250
  estimator_eval_every: 500
  # The tilted wrist camera both shipped policies were trained and evaluated with.
  wrist_rpy: "robot.wrist_camera.rpy=[-2.7053,0.0,-1.5707963]"
  datasets: "[${params.data_dir}/ws1-dart-tilt,${params.data_dir}/ws1-dart-tilt-pre]"
stages:
  - name: collect
    about: 200 demonstrations with DART noise
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.episodes_per_task}",
           --out, "${params.data_dir}/ws1-dart-tilt", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0", "${params.wrist_rpy}"]
  - name: collect-prelude
    about: 400 more, half of them starting where another task left the scene
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.prelude_episodes_per_task}",
           --out, "${params.data_dir}/ws1-dart-tilt-pre", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0",
           --prelude-fraction, "0.5", --seed-base, "2000", "${params.wrist_rpy}"]
  - name: state-policy
    about: the state policy at the constant learning rate
    module: switchvla.train
    args: ["scene=${scene}", policy=switchvla, "dataset=${params.datasets}", train=cpu_full,
           "train.steps=${params.state_steps}", "train.eval_every=${params.eval_every}",
           train.threads=1, "train.run_dir=${work_dir}/state"]
  - name: continuation
    about: trained on from the state policy with a cosine decay
    module: switchvla.train
    args: ["scene=${scene}", policy=switchvla, "dataset=${params.datasets}", train=cpu_full,
           "train.steps=${params.cosine_steps}", "train.eval_every=${params.eval_every}",
           train.lr_schedule=cosine, train.lr_min=1e-05, train.threads=1,
           "train.init_from=${work_dir}/state", "train.run_dir=${work_dir}/continuation"]
  - name: estimator
    about: the pose estimator on every frame, supervised by the recorded poses
    module: switchvla.training.estimator
    args: [train, --dataset, "${params.data_dir}/ws1-dart-tilt", "${params.data_dir}/ws1-dart-tilt-pre",
           --out, "${work_dir}/estimator", --steps, "${params.estimator_steps}",
           --eval-every, "${params.estimator_eval_every}"]
  - name: hand-relative
    about: the estimator fine-tuned with wrist heads that read the objects relative to the hand
    module: switchvla.training.estimator
    args: [train, --dataset, "${params.data_dir}/ws1-dart-tilt", "${params.data_dir}/ws1-dart-tilt-pre",
           --out, "${work_dir}/hand-relative", --steps, "${params.finetune_steps}", --lr, "0.0005",
           --eval-every, "${params.estimator_eval_every}",
           --init-from, "${work_dir}/estimator/pose_estimator.safetensors", --hand-relative]
  - name: ship
    about: the continuation's checkpoint folder with its model card
    module: switchvla.training.ship
    args: ["${work_dir}/continuation", "${work_dir}/state-checkpoint"]
  - name: attach
    about: the estimator attached; the folder `run` and `eval` load
    module: switchvla.training.estimator
    args: [attach, "${work_dir}/hand-relative/pose_estimator.safetensors", "${work_dir}/state-checkpoint", "${dest}"]
