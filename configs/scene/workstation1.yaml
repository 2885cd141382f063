# Workstation 1 of the paper (appendix E.1): lemon, coke bottle, cookie box, a plate, and an
# upper cabinet with a sliding door. Coordinates are in the table-top frame: origin at the
# centre of the table's back edge (where the arms are mounted), x towards the front, z up.
name: workstation1
table:
  size: [1.0, 1.4, 0.05]   # full extent (m)
  center_xy: [0.40, 0.0]
  height: 0.75             # table-top height above the floor
  rgba: [0.55, 0.42, 0.30, 1.0]
top_camera: {xyz: [-0.15, 0.0, 1.25], lookat: [0.55, 0.0, 0.0], fovy: 58.0}
# Static fixtures: in MuJoCo and, as boxes, in the controller's collision model.
fixtures:
  - {name: cabinet_pillar, size: [0.06, 0.06, 0.27], xyz: [0.80, 0.40, 0.135], rgba: [0.45, 0.45, 0.50, 1.0]}
  - {name: cabinet_floor,  size: [0.22, 0.46, 0.02], xyz: [0.80, 0.38, 0.28],  rgba: [0.85, 0.85, 0.80, 1.0]}
  - {name: cabinet_roof,   size: [0.22, 0.46, 0.02], xyz: [0.80, 0.38, 0.52],  rgba: [0.85, 0.85, 0.80, 1.0]}
  - {name: cabinet_back,   size: [0.02, 0.46, 0.26], xyz: [0.90, 0.38, 0.40],  rgba: [0.85, 0.85, 0.80, 1.0]}
  - {name: cabinet_side_l, size: [0.22, 0.02, 0.26], xyz: [0.80, 0.60, 0.40],  rgba: [0.85, 0.85, 0.80, 1.0]}
  - {name: cabinet_side_r, size: [0.22, 0.02, 0.26], xyz: [0.80, 0.16, 0.40],  rgba: [0.85, 0.85, 0.80, 1.0]}
# Sliding doors: a panel on a slide joint along the table's y axis, with a handle to pull.
sliding_doors:
  - name: cabinet_door
    panel_size: [0.012, 0.22, 0.22]
    closed_xyz: [0.683, 0.28, 0.40]   # covers the inner half of the opening
    axis: [0.0, 1.0, 0.0]
    travel: [0.0, 0.20]               # open = +0.20 m towards the outer side
    damping: 4.0
    handle_size: [0.02, 0.015, 0.10]
    handle_offset: [-0.03, -0.08, 0.0]  # from the panel centre, towards the robot
    rgba: [0.30, 0.55, 0.80, 1.0]
    handle_rgba: [0.15, 0.15, 0.15, 1.0]
    grasp_pitch: 1.0                  # rad: the arm reaches the handle from above-front
objects:
  lemon:
    shape: ellipsoid
    size: [0.034, 0.030, 0.028]        # semi-axes; the short one vertical so it rests stably
    mass: 0.10
    rgba: [0.95, 0.85, 0.15, 1.0]
    region: {center: [0.48, -0.28], half_extent: [0.04, 0.04], yaw: [-3.14159, 3.14159]}
  coke_bottle:
    shape: cylinder
    size: [0.028, 0.06]                # radius, half-height
    mass: 0.15
    rgba: [0.65, 0.05, 0.05, 1.0]
    region: {center: [0.65, -0.17], half_extent: [0.03, 0.03], yaw: [0.0, 0.0]}
  cookie:
    shape: box
    size: [0.05, 0.025, 0.03]          # half-extents: a box 10 x 5 x 6 cm, grasped across y
    mass: 0.12
    rgba: [0.80, 0.55, 0.25, 1.0]
    region: {center: [0.45, 0.22], half_extent: [0.03, 0.03], yaw: [-0.3, 0.3]}
  plate:
    shape: plate
    size: [0.12, 0.004, 0.040, 0.008]  # radius, base half-height, rim height, rim thickness
    mass: 0.40
    rgba: [0.95, 0.95, 0.95, 1.0]
    region: {center: [0.50, 0.0], half_extent: [0.02, 0.02], yaw: [0.0, 0.0]}
# Flat markers drawn on the table top (no collision).
zones: []
# The paper's four tasks of this workstation (appendix E.1), in the paper's order R1.1-R1.4.
tasks:
  - {name: lemon_to_plate, id: R1.1, instruction: "pick up lemon place on plate", kind: pick_place, arm: right, target: lemon, destination: plate}
  - {name: coke_to_plate, id: R1.2, instruction: "pick up coke bottle place on plate", kind: pick_place, arm: right, target: coke_bottle, destination: plate}
  - {name: cookie_to_plate, id: R1.3, instruction: "pick up cookie place on plate", kind: pick_place, arm: left, target: cookie, destination: plate}
  - {name: open_cabinet, id: R1.4, instruction: "slide open upper cabinet", kind: slide_open, arm: left, target: cabinet_door, destination: open}
