# A scenario of your own: python -m switchvla.run --scene workstation1 --scenario THIS_FILE
# or python -m switchvla.eval --scene workstation1 --scenario THIS_FILE --policy ...
name: paraphrased-coke-then-cabinet
tasks: [R1.2, R1.4]              # task names, paper ids or instructions
switches:
  - {trigger: time, seconds: 4.0} # or early | mid | late
instructions:                    # optional text per task (null: the task's own instruction)
  - "put the coke bottle on the plate"
  - null
object_poses:                    # optional [x, y, yaw] per object (m, m, rad): on the table,
  coke_bottle: [0.60, -0.18, 0.0] # clear of the fixtures and of where the others may start
seed: 3
