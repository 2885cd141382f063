# The workstation1 switching demo (python -m switchvla.run --scene workstation1).
# The right arm picks the lemon; once it is lifted the person asks for the cookie instead
# (mid: the lemon goes back where it was, the left arm fetches the cookie); once the cookie
# is on the plate they ask for the cabinet (late: the plate is left as it is).
name: workstation1-demo
tasks: [lemon_to_plate, cookie_to_plate, open_cabinet]
switches: [mid, late]
seed: 7
