# SwitchVLA on the xArm7 pair (configs/robot/dual_xarm7.yaml), workstation1, at a budget that fits
# one 3-hour session on the 2-core machine: `python -m switchvla.train recipe=workstation1-xarm7`.
# The shipped recipe's demonstrations (same counts, seeds, DART noise, preludes and wrist tilt)
# recorded on this robot; one state policy on a cosine schedule in place of the 4000 + 8000
# steps; and its own pose estimator, because one that learnt from the Pandas' images is refused
# on another robot (robots/identity.py). Run the estimator stage on the second core by hand
# beside the state policy (`recipe.dry_run=true` prints it; `--threads 1`): the recipe then
# finds it finished. Finished stages are recorded in `<work_dir>/recipe-state.json`.
name: workstation1-xarm7
description: >-
  SwitchVLA (state policy, P_cur 0.7) on the xArm7 pair, reading the object poses off the three
  cameras through a pose estimator trained on this robot's demonstrations.
scene: workstation1
work_dir: outputs/recipes/workstation1-xarm7
dest: ${work_dir}/checkpoint
params:
  data_dir: data
  robot: robot=dual_xarm7
  episodes_per_task: 50
  prelude_episodes_per_task: 100
  workers: 2
  state_steps: 6000
  estimator_steps: 3000
  eval_every: 250
  estimator_eval_every: 500
  wrist_rpy: "robot.wrist_camera.rpy=[-2.7053,0.0,-1.5707963]"
  datasets: "[${params.data_dir}/ws1-xarm7,${params.data_dir}/ws1-xarm7-pre]"
stages:
  - name: collect
    about: 200 demonstrations with DART noise on the xArm7 pair
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.episodes_per_task}",
           --out, "${params.data_dir}/ws1-xarm7", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0",
           "${params.robot}", "${params.wrist_rpy}"]
  - name: collect-prelude
    about: 400 more, half starting where another task left the scene
    module: switchvla.collect
    args: [--scene, "${scene}", --episodes-per-task, "${params.prelude_episodes_per_task}",
           --out, "${params.data_dir}/ws1-xarm7-pre", --workers, "${params.workers}",
           --noise-sigma, "0.02", --noise-tau, "0.7", --noise-fade, "2.0",
           --prelude-fraction, "0.5", --seed-base, "2000", "${params.robot}", "${params.wrist_rpy}"]
  - name: state-policy
    about: the state policy, cosine decay over the whole run
    module: switchvla.train
    args: ["scene=${scene}", "${params.robot}", policy=switchvla, "dataset=${params.datasets}",
           train=cpu_full, "train.steps=${params.state_steps}", "train.eval_every=${params.eval_every}",
           train.lr_schedule=cosine, train.lr_min=1e-05, train.threads=1,
           "train.run_dir=${work_dir}/state"]
  - name: estimator
    about: the pose estimator on every frame of this robot's demonstrations
    module: switchvla.training.estimator
    args: [train, --dataset, "${params.data_dir}/ws1-xarm7", "${params.data_dir}/ws1-xarm7-pre",
           --out, "${work_dir}/estimator", --steps, "${params.estimator_steps}",
           --eval-every, "${params.estimator_eval_every}"]
  - name: ship
    about: the state policy's checkpoint folder with its model card
    module: switchvla.training.ship
    args: ["${work_dir}/state", "${work_dir}/state-checkpoint"]
  - name: attach
    about: the estimator attached; the folder `run` and `eval` load (with robot=dual_xarm7)
    module: switchvla.training.estimator
    args: [attach, "${work_dir}/estimator/pose_estimator.safetensors", "${work_dir}/state-checkpoint", "${dest}"]
