# How tasks are judged (switchvla.tasks.monitor.Criteria): phases, success and failure causes.
contact_enter_frames: 2     # consecutive frames of gripper-target contact to enter in-contact
contact_exit_frames: 3      # consecutive frames without it to leave in-contact
place_margin: 0.015         # object centre at least this far inside the plate's radius
rest_speed: 0.03            # m/s: an object slower than this is at rest
lift_height: 0.02           # m above its start: the object is off the table
drop_height: 0.03           # m above its start when released away from the destination: a drop
open_fraction: 0.75         # of the door's travel: the cabinet counts as open
halt_s: 4.0                 # no joint motion for this long before success: halted
halt_joint_eps: 0.002       # rad (or m for grippers) per step below which joints count as still
neglect_s: 25.0             # still before contact this long after the instruction: neglected
# Switch triggers and the judging of a switch (switchvla.eval.judge).
early_progress: 0.5         # early switch once the gripper covered this fraction of its way to the target
mid_displacement: 0.02      # m a held object rose (picks), or m a door / pushed object travelled: mid switch
late_hold_frames: 8         # frames the task has been done: late switch
put_back_tolerance: 0.05    # m: a rolled-back target ends this close to where it was taken
stage_timeout_s: 45.0       # a stage that does not reach its switch phase (or success) fails
