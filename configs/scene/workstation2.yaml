# Workstation 2 of the paper (appendix E.1): red gum bottle, tissue pack, sandwich, a plate to
# place on or push, and a customer zone at the front edge of the table.
name: workstation2
table:
  size: [1.0, 1.4, 0.05]
  center_xy: [0.40, 0.0]
  height: 0.75
  rgba: [0.50, 0.50, 0.55, 1.0]
top_camera: {xyz: [-0.15, 0.0, 1.25], lookat: [0.55, 0.0, 0.0], fovy: 58.0}
fixtures: []
sliding_doors: []
objects:
  red_gum:
    shape: cylinder
    size: [0.022, 0.045]
    mass: 0.08
    rgba: [0.85, 0.10, 0.15, 1.0]
    region: {center: [0.46, -0.28], half_extent: [0.04, 0.04], yaw: [0.0, 0.0]}
  tissue:
    shape: box
    size: [0.055, 0.028, 0.025]
    mass: 0.06
    rgba: [0.70, 0.85, 0.95, 1.0]
    region: {center: [0.62, -0.18], half_extent: [0.03, 0.03], yaw: [-0.3, 0.3]}
  sandwich:
    shape: box
    size: [0.05, 0.03, 0.022]
    mass: 0.12
    rgba: [0.90, 0.75, 0.45, 1.0]
    region: {center: [0.46, 0.26], half_extent: [0.04, 0.03], yaw: [-0.3, 0.3]}
  plate:
    shape: plate
    size: [0.12, 0.004, 0.040, 0.008]  # radius, base half-height, rim height, rim thickness
    mass: 0.40
    rgba: [0.95, 0.95, 0.95, 1.0]
    region: {center: [0.43, 0.0], half_extent: [0.02, 0.02], yaw: [0.0, 0.0]}
zones:
  - {name: customer_zone, size: [0.16, 0.30], xy: [0.71, 0.0], rgba: [0.20, 0.70, 0.30, 0.6]}
# The paper's four tasks of this workstation (appendix E.1), in the paper's order R2.1-R2.4.
tasks:
  - {name: red_gum_to_plate, id: R2.1, instruction: "pick up red gum place on plate", kind: pick_place, arm: right, target: red_gum, destination: plate}
  - {name: tissue_to_plate, id: R2.2, instruction: "pick up tissue place on plate", kind: pick_place, arm: right, target: tissue, destination: plate}
  - {name: sandwich_to_plate, id: R2.3, instruction: "pick up sandwich place on plate", kind: pick_place, arm: left, target: sandwich, destination: plate}
  - {name: push_plate, id: R2.4, instruction: "push plate to customer", kind: push, arm: left, target: plate, destination: customer_zone}
