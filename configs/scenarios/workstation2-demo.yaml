# The workstation2 switching demo (python -m switchvla.run --scene workstation2).
# The right arm picks the red gum; once it is lifted the person asks for the sandwich instead
# (mid: the gum goes back, the left arm fetches the sandwich); once the sandwich is served
# they ask for the plate to be pushed to the customer (late).
name: workstation2-demo
tasks: [red_gum_to_plate, sandwich_to_plate, push_plate]
switches: [mid, late]
seed: 7
