# How people say the tasks (switchvla/tasks/phrasing.py): templates per task kind, names per
# object and conversational frames, each split into `train` (drawn per training sample when
# policy.paraphrase_probability > 0) and `held_out` (never seen in training: the `paraphrase`
# evaluation suite's). A held-out phrasing is a held-out template (another verb) in a held-out
# frame, with any of the object's names; a training phrasing uses the training lists only.
# {object} and {destination} are replaced by a name of the task's target and destination.
templates:
  pick_place:
    train:
      - "pick up {object} place on {destination}"
      - "put the {object} on the {destination}"
      - "place the {object} on the {destination}"
      - "move the {object} onto the {destination}"
      - "pick up the {object} and put it on the {destination}"
      - "take the {object} to the {destination}"
    held_out:
      - "bring the {object} over to the {destination}"
      - "set the {object} down on the {destination}"
      - "grab the {object} and drop it on the {destination}"
      - "transfer the {object} to the {destination}"
  slide_open:
    train:
      - "slide open {object}"
      - "open the {object}"
      - "pull the {object} open"
      - "slide the {object} open"
    held_out:
      - "get the {object} open"
      - "draw back the {object}"
      - "crack open the {object}"
  push:
    train:
      - "push {object} to {destination}"
      - "push the {object} to the {destination}"
      - "slide the {object} over to the {destination}"
      - "shove the {object} toward the {destination}"
    held_out:
      - "nudge the {object} across to the {destination}"
      - "hand the {object} over to the {destination}"
      - "serve the {object} to the {destination}"
# Names of the scenes' objects, doors and zones (a target or destination of some task).
names:
  lemon: {train: [lemon, yellow lemon], held_out: [citrus fruit]}
  coke_bottle: {train: [coke bottle, coke, cola bottle], held_out: [soda bottle, soft drink]}
  cookie: {train: [cookie, cookie box, cookies], held_out: [biscuit box, biscuits]}
  plate: {train: [plate, dish], held_out: [platter, serving plate]}
  cabinet_door: {train: [upper cabinet, cabinet, cabinet door], held_out: [cupboard, top cupboard]}
  red_gum: {train: [red gum, gum, chewing gum], held_out: [bubble gum, gum pack]}
  tissue: {train: [tissue, tissues, tissue pack], held_out: [napkins, paper hankies]}
  sandwich: {train: [sandwich, sandwich pack], held_out: [sub, lunch roll]}
  customer_zone: {train: [customer, customer area, customer side], held_out: [guest, client]}
# Conversational frames around a task phrase ({}): how a change of mind is said.
frames:
  train: ["{}", "now {}", "please {}", "can you {}", "actually, {}", "stop, {} instead", "{} please", "next, {}"]
  held_out: ["i changed my mind, {}", "could you {} for me", "on second thought, {}", "instead, {}", "hey robot, {}", "{}, thanks"]
