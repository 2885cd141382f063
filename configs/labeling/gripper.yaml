# Contact from the acting gripper alone: commanded closed, stopped part-way, steady.
window: 1                     # mode filter on the per-frame labels; 1 = off
heuristic:                    # gripper command units (the Panda: finger position in m)
  # closed_width (at or below: shut on nothing) and open_width (at or above: open) come from
  # the dataset robot's gripper config (robot.gripper.grasp.empty_closed / open_threshold:
  # 0.003 / 0.037 for the Panda hand); set them here to override.
  steady_tol: 0.001           # m per frame
  steady_frames: 3
  command_margin: 0.002       # target this much below the measured position: squeezing
  use_command: true
