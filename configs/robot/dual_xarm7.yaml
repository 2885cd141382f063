# Two UFactory xArm7 arms from example-robot-data, each with a Franka hand fixed on its flange
# (configs/robot/assets/panda_hand.urdf), side by side at the back edge of the table, facing +x.
# Base poses are in the table-top frame (origin at the table's back-edge centre).
name: dual_xarm7
package: example-robot-data
urdf: robots/xarm_description/urdf/xarm7.urdf
srdf: robots/xarm_description/srdf/xarm7.srdf
mesh_substitutions: {}
arm_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
gripper:
  # A separate description: panda_hand.urdf (under configs/robot/assets/) fixed on link7, the
  # xArm's flange (z = 0 is the flange face, its z axis the hand's approach axis), on a 3 cm
  # adapter plate: flush on the flange, the hand's capsule stays within 2 cm of the forearm's
  # (link5) on 67 % of configurations and the filter's rows there bind all the time; 3 cm
  # halves that. panda_hand.srdf keeps the fingers out of each other's collision checks.
  mount:
    urdf: panda_hand.urdf
    srdf: panda_hand.srdf
    parent: link7
    xyz: [0.0, 0.0, 0.03]
    rpy: [0.0, 0.0, 0.0]
  joint: panda_finger_joint1
  mimic_joints: [panda_finger_joint2]
  command_units: m                    # finger position: 0 closed, 0.04 open (each finger)
  kp: 300.0
  force_limit: 70.0
  pad_friction: [1.6, 0.02, 0.002]
  finger_links: [panda_leftfinger, panda_rightfinger]
  hand_frame: panda_hand
  tcp_frame: panda_hand_tcp
  grasp:                              # the Panda hand's: see dual_panda.yaml
    approach_axis: [0.0, 0.0, 1.0]
    closing_axis: [0.0, 1.0, 0.0]
    min_height: 0.034
    release_margin: 0.015
    empty_closed: 0.003
    open_threshold: 0.037
arms:
  left:  {prefix: "left/",  base_xyz: [0.0, 0.30, 0.0], base_rpy: [0.0, 0.0, 0.0]}
  right: {prefix: "right/", base_xyz: [0.0, -0.30, 0.0], base_rpy: [0.0, 0.0, 0.0]}
# rad/s^2 per arm joint; the URDF carries none (xArm7 datasheet: about 20 rad/s^2 per joint;
# kept at the Panda's figures so that demonstrations take comparable time).
arm_acceleration_limit: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
# The Panda's home TCP pose (hand 0.38 m ahead of the base, 1.22 m up, pointing down), by IK.
home_arm: [0.0, -0.29, 0.0, 1.44, 0.0, 1.68, 0.0]
home_gripper: 0.04
# Safety-filter settings of this robot, over configs/controller: the forearm and hand capsules
# lie close, and a gentler approach to their minimum distance leaves room to brake (bench safety
# held share 19.6 % at 0.5, 18.3 % at 0.3; 0 contacts either way).
filter:
  collision_gain: 0.3
actuator:
  kp: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]
  dampratio: 1.0
  armature: 0.1
wrist_camera:
  body: panda_hand
  xyz: [0.06, 0.0, 0.03]
  rpy: [3.14159265, 0.0, -1.5707963]
  fovy: 75.0
collision:
  capsule_padding: 0.005
  environment_exempt_links: [link_base, link1]
  # link2 (upper arm) and link4 (elbow housing) sit on either side of the 5 cm link3: their
  # fitted capsules overlap on 84 % of random in-limit configurations (by 19 mm at home), while
  # the meshes touch only with the elbow straight (|joint4| < 0.16 rad), which no task pose
  # comes near. One capsule per link is too coarse here; until links get several, the pair is
  # left out (of MuJoCo's contacts too).
  extra_disabled_pairs: [[link2, link4]]
colors:
  link: [0.92, 0.92, 0.95, 1.0]
  hand: [0.25, 0.25, 0.28, 1.0]
