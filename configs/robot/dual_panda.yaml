# Two Franka Panda arms from example-robot-data, side by side at the back edge of the table,
# facing +x. Base poses are given in the table-top frame (origin at the table's back-edge centre).
# URDF/SRDF paths are relative to the package's share folder, to configs/robot/assets/, or
# absolute. The Panda's URDF carries its hand, so the gripper needs no `mount` of its own.
name: dual_panda
package: example-robot-data
urdf: robots/panda_description/urdf/panda.urdf
srdf: robots/panda_description/srdf/panda.srdf
# MuJoCo renders and collides with the low-poly collision meshes.
mesh_substitutions: {"/visual/": "/collision/", ".dae": ".stl"}
arm_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
gripper:
  joint: panda_finger_joint1          # the commanded finger; the other follows by URDF mimic
  mimic_joints: [panda_finger_joint2]
  # Command units are the finger joint position (m): 0 closed, 0.04 open (each finger). The
  # normalised command (0 closed, 1 open) maps onto [closed, open], by default the joint range.
  command_units: m
  kp: 300.0
  force_limit: 70.0
  pad_friction: [1.6, 0.02, 0.002]
  finger_links: [panda_leftfinger, panda_rightfinger]
  hand_frame: panda_hand
  tcp_frame: panda_hand_tcp
  grasp:
    approach_axis: [0.0, 0.0, 1.0]    # TCP z: the fingers point along it
    closing_axis: [0.0, 1.0, 0.0]     # TCP y: the fingers close along it
    # Lowest TCP height above the table for a top grasp: the fingertips end 1 cm below the
    # TCP, their padded capsules 2.24 cm, and the IK keeps them 1 cm clear of the table.
    min_height: 0.034
    release_margin: 0.015             # m per finger beyond an object's half-width on release
    empty_closed: 0.003               # at or below: shut on nothing (gripper labeler, VLM filter)
    open_threshold: 0.037             # at or above: open
arms:
  left:  {prefix: "left/",  base_xyz: [0.0, 0.30, 0.0], base_rpy: [0.0, 0.0, 0.0]}
  right: {prefix: "right/", base_xyz: [0.0, -0.30, 0.0], base_rpy: [0.0, 0.0, 0.0]}
# rad/s^2 per arm joint, from the Franka datasheet (URDFs carry no acceleration limits).
arm_acceleration_limit: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
home_arm: [0.0, -0.6, 0.0, -2.3, 0.0, 1.75, 0.785]
home_gripper: 0.04
actuator:
  kp: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]
  dampratio: 1.0
  armature: 0.1
wrist_camera:
  body: panda_hand
  xyz: [0.06, 0.0, 0.03]
  # Looking along the hand's z axis (the approach direction), tilted towards the fingers.
  rpy: [3.14159265, 0.0, -1.5707963]
  fovy: 75.0
collision:
  capsule_padding: 0.005
  # Links that never leave the table-top mount: not checked against the environment.
  environment_exempt_links: [panda_link0, panda_link1]
  # Pairs the fitted capsules make overlap at every reachable configuration, beyond the SRDF.
  extra_disabled_pairs: []
colors:
  link: [0.92, 0.92, 0.95, 1.0]
  hand: [0.25, 0.25, 0.28, 1.0]
