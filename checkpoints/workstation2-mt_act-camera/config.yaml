robot:
  name: dual_panda
  package: example-robot-data
  urdf: robots/panda_description/urdf/panda.urdf
  srdf: robots/panda_description/srdf/panda.srdf
  mesh_substitutions:
    /visual/: /collision/
    .dae: .stl
  arm_joints:
  - panda_joint1
  - panda_joint2
  - panda_joint3
  - panda_joint4
  - panda_joint5
  - panda_joint6
  - panda_joint7
  gripper:
    joint: panda_finger_joint1
    mimic_joints:
    - panda_finger_joint2
    command_units: m
    kp: 300.0
    force_limit: 70.0
    pad_friction:
    - 1.6
    - 0.02
    - 0.002
    finger_links:
    - panda_leftfinger
    - panda_rightfinger
    hand_frame: panda_hand
    tcp_frame: panda_hand_tcp
    grasp:
      approach_axis:
      - 0.0
      - 0.0
      - 1.0
      closing_axis:
      - 0.0
      - 1.0
      - 0.0
      min_height: 0.034
      release_margin: 0.015
      empty_closed: 0.003
      open_threshold: 0.037
  arms:
    left:
      prefix: left/
      base_xyz:
      - 0.0
      - 0.3
      - 0.0
      base_rpy:
      - 0.0
      - 0.0
      - 0.0
    right:
      prefix: right/
      base_xyz:
      - 0.0
      - -0.3
      - 0.0
      base_rpy:
      - 0.0
      - 0.0
      - 0.0
  arm_acceleration_limit:
  - 15.0
  - 7.5
  - 10.0
  - 12.5
  - 15.0
  - 20.0
  - 20.0
  home_arm:
  - 0.0
  - -0.6
  - 0.0
  - -2.3
  - 0.0
  - 1.75
  - 0.785
  home_gripper: 0.04
  actuator:
    kp:
    - 4500.0
    - 4500.0
    - 3500.0
    - 3500.0
    - 2000.0
    - 2000.0
    - 2000.0
    dampratio: 1.0
    armature: 0.1
  wrist_camera:
    body: panda_hand
    xyz:
    - 0.06
    - 0.0
    - 0.03
    rpy:
    - 3.14159265
    - 0.0
    - -1.5707963
    fovy: 75.0
  collision:
    capsule_padding: 0.005
    environment_exempt_links:
    - panda_link0
    - panda_link1
    extra_disabled_pairs: []
  colors:
    link:
    - 0.92
    - 0.92
    - 0.95
    - 1.0
    hand:
    - 0.25
    - 0.25
    - 0.28
    - 1.0
scene:
  name: workstation2
  table:
    size:
    - 1.0
    - 1.4
    - 0.05
    center_xy:
    - 0.4
    - 0.0
    height: 0.75
    rgba:
    - 0.5
    - 0.5
    - 0.55
    - 1.0
  top_camera:
    xyz:
    - -0.15
    - 0.0
    - 1.25
    lookat:
    - 0.55
    - 0.0
    - 0.0
    fovy: 58.0
  fixtures: []
  sliding_doors: []
  objects:
    red_gum:
      shape: cylinder
      size:
      - 0.022
      - 0.045
      mass: 0.08
      rgba:
      - 0.85
      - 0.1
      - 0.15
      - 1.0
      region:
        center:
        - 0.46
        - -0.28
        half_extent:
        - 0.04
        - 0.04
        yaw:
        - 0.0
        - 0.0
    tissue:
      shape: box
      size:
      - 0.055
      - 0.028
      - 0.025
      mass: 0.06
      rgba:
      - 0.7
      - 0.85
      - 0.95
      - 1.0
      region:
        center:
        - 0.62
        - -0.18
        half_extent:
        - 0.03
        - 0.03
        yaw:
        - -0.3
        - 0.3
    sandwich:
      shape: box
      size:
      - 0.05
      - 0.03
      - 0.022
      mass: 0.12
      rgba:
      - 0.9
      - 0.75
      - 0.45
      - 1.0
      region:
        center:
        - 0.46
        - 0.26
        half_extent:
        - 0.04
        - 0.03
        yaw:
        - -0.3
        - 0.3
    plate:
      shape: plate
      size:
      - 0.12
      - 0.004
      - 0.04
      - 0.008
      mass: 0.4
      rgba:
      - 0.95
      - 0.95
      - 0.95
      - 1.0
      region:
        center:
        - 0.43
        - 0.0
        half_extent:
        - 0.02
        - 0.02
        yaw:
        - 0.0
        - 0.0
  zones:
  - name: customer_zone
    size:
    - 0.16
    - 0.3
    xy:
    - 0.71
    - 0.0
    rgba:
    - 0.2
    - 0.7
    - 0.3
    - 0.6
  tasks:
  - name: red_gum_to_plate
    id: R2.1
    instruction: pick up red gum place on plate
    kind: pick_place
    arm: right
    target: red_gum
    destination: plate
  - name: tissue_to_plate
    id: R2.2
    instruction: pick up tissue place on plate
    kind: pick_place
    arm: right
    target: tissue
    destination: plate
  - name: sandwich_to_plate
    id: R2.3
    instruction: pick up sandwich place on plate
    kind: pick_place
    arm: left
    target: sandwich
    destination: plate
  - name: push_plate
    id: R2.4
    instruction: push plate to customer
    kind: push
    arm: left
    target: plate
    destination: customer_zone
sim:
  control_hz: 15
  physics_dt: 0.002
  integrator: implicitfast
  image_height: 128
  image_width: 128
  cameras:
  - left_wrist
  - right_wrist
  - top
  render: true
  safety_filter: true
  noslip_iterations: 0
  sleep: true
  ramp_segments: 4
controller:
  solver: daqp
  control_hz: 15.0
  position_margin: 0.02
  velocity_factor: 1.0
  acceleration_limit: null
  acceleration_factor: 1.0
  gripper_acceleration_limit: 2.0
  limits:
  - position
  - velocity
  - acceleration
  - gripper
  collision: true
  min_distance:
    self: 0.01
    cross: 0.03
    environment: 0.005
  detection_distance: 0.1
  collision_gain: 0.5
  speed_lookahead: 1.0
  max_refinements: 2
  distance_tolerance: 0.001
  resync_tolerance: 0.25
  range_slack: 0.02
  arm_weight: 1.0
  gripper_weight: 1.0
  solver_options: {}
criteria:
  contact_enter_frames: 2
  contact_exit_frames: 3
  place_margin: 0.015
  rest_speed: 0.03
  lift_height: 0.02
  drop_height: 0.03
  open_fraction: 0.75
  halt_s: 4.0
  halt_joint_eps: 0.002
  neglect_s: 25.0
  early_progress: 0.5
  mid_displacement: 0.02
  late_hold_frames: 8
  put_back_tolerance: 0.05
  stage_timeout_s: 45.0
perception:
  resting_filter:
    enabled: true
    objects: picked
    near_m: 0.15
    far_m: 0.35
    grasp_m: 0.06
    open_fraction: 0.85
    empty_m: 0.005
    moved_m: 0.06
    moved_frames: 5
    touch_m: 0.1
    lift_m: 0.02
recovery:
  regrasp:
    enabled: true
    empty_m: 0.005
    near_m: 0.1
    confirm_steps: 3
    open_steps: 5
    open_fraction: 0.85
    max_retries: 3
seed: 0
output_dir: outputs
allow_legacy_pickle: false
policy:
  name: mt_act
  family: mt_act
  model: cpu
  model_overrides: {}
  observation: state
  pose_estimator: null
  relative_actions: false
  use_previous_instruction: false
  use_contact: false
  use_behavior: false
  p_cur: 1.0
  rest_tolerance: 0.05
  inference:
    ensemble_horizon: 30
    ensemble_m: 0.01
    replan_every: 2
    num_steps: 10
    settle_steps: 30
    settle_on_advance: true
    ensemble_gripper: true
    contact_threshold: 0.5
    on_new_instruction: drop
    torch_threads: 1
    seed: 0
train:
  name: cpu_full
  steps: 8000
  batch_size: 32
  lr: 0.001
  weight_decay: 0.0001
  betas:
  - 0.9
  - 0.95
  warmup_steps: 5
  lr_schedule: cosine
  lr_min: 1.0e-05
  grad_clip: 1.0
  ema_decay: 0.995
  bf16: false
  device: auto
  threads: 1
  seed: 0
  holdout_fraction: 0.2
  split_seed: 0
  eval_every: 250
  eval_samples: 256
  checkpoint_every: 100
  run_dir: outputs/recipes/workstation2-mt_act/continuation
  init_from: outputs/recipes/workstation2-mt_act/state
dataset:
- data/ws2-dart-tilt
- data/ws2-dart-tilt-pre
