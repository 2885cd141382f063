# control.SafetyFilterConfig: the safety filter every command passes (keys = its fields).
# Unknown keys and bad values fail at load with the field name and the valid choices.

# QP solver (one of qpsolvers.available_solvers). daqp is the default by measurement: see
# `python -m switchvla.bench control --json` (osqp and proxqp are 5-25x slower at equal answers).
solver: daqp
control_hz: 15.0
# Position limits: distance (rad) kept from each arm joint's URDF limit.
position_margin: 0.02
# Fractions of the URDF velocity limits and of the acceleration limits (rad/s^2; null: the
# robot config's arm_acceleration_limit).
velocity_factor: 1.0
acceleration_limit: null
acceleration_factor: 1.0
# m/s^2, used only by minimum-jerk paths (the filter clips grippers to their range only).
gripper_acceleration_limit: 2.0
# The limits the filter stacks on each step, by name (control.limits.registry: a new limit is one
# module registered there plus its name here). Collision rows are switched by `collision`.
limits: [position, velocity, acceleration, gripper]
# Collision avoidance between the capsule model's pairs (self, arm-arm, arm-table/fixtures).
collision: true
min_distance: {self: 0.01, cross: 0.03, environment: 0.005}
detection_distance: 0.10
collision_gain: 0.5
# Fast pairs get rows early: from min_distance + s (1 + 1/gain), s = this x the certified bound
# of the last step's approach (0: off). Chosen with `switchvla.bench safety` (contacts) and
# `switchvla.bench control` (speed).
speed_lookahead: 1.0
max_refinements: 2
# Slack (m) of the exact distance check after each step, for the linear model's 2nd-order error.
distance_tolerance: 0.001
# Measured joints farther than this (rad) from the last safe target: restart from them.
resync_tolerance: 0.25
# Measured joints past the URDF range by more than this (rad; m for fingers) are a fault: the
# filter holds at its last safe target and says so (report.fault).
range_slack: 0.02
arm_weight: 1.0
gripper_weight: 1.0
# Per-solver options over the built-in accurate ones (osqp: eps 1e-6 + polishing).
solver_options: {}
