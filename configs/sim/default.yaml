control_hz: 15
physics_dt: 0.002
integrator: implicitfast
image_height: 128
image_width: 128
cameras: [left_wrist, right_wrist, top]
render: true
# Execute every command through control.SafetyFilter; off only for tests that show why it is needed.
safety_filter: true
# Solver settings that trade nothing visible for speed (measured by `switchvla.bench sim`).
noslip_iterations: 0   # >0 with sleep lets a pinched, just-woken object slip out (measured); keep 0
sleep: true            # resting bodies skip dynamics until something touches them
ramp_segments: 4       # the servo reference moves to the new target in this many stairs
