# Contact from the acting gripper alone: commanded closed, stopped part-way, steady.
window: 1                     # mode filter on the per-frame labels; 1 = off
heuristic:                    # finger positions in m (0 closed, 0.04 open)
  closed_width: 0.003         # at or below: shut on nothing
  open_width: 0.037           # at or above: open
  steady_tol: 0.001           # m per frame
  steady_frames: 3
  command_margin: 0.002       # target this much below the measured position: squeezing
  use_command: true
