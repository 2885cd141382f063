# Run-time perception of a camera policy: a state policy with a pose_estimator.safetensors beside it
# (switchvla/training/estimator.py). Not stored in checkpoints; every policy that reads
# the estimator's poses (switchvla, vla_base, vla_base_contact) gets the same.
#
# resting_filter (switchvla/runtime/resting_filter.py): a resting object's estimate is the mean
# of its estimates weighed by how far the nearest TCP was, held through the frames where one is
# near (there the top view is occluded and the estimate follows the hand); raw again once a TCP
# within grasp_m closes its gripper on it. docs/experiments/19-resting-filter.md.
resting_filter:
  enabled: true
  objects: picked        # picked: the targets of the scene's pick_place tasks; or a list
  near_m: 0.15           # a TCP this near: the frame is left out of the mean ...
  far_m: 0.35            # ... all beyond this: full weight (quadratic between)
  grasp_m: 0.06          # a TCP this near closing its gripper: the object may be held
  open_fraction: 0.85    # a gripper under this fraction of its full opening is closing
  empty_m: 0.005         # a gripper closed under this holds nothing
  moved_m: 0.06          # raw this far from the mean ...
  moved_frames: 5        # ... this many frames in a row: the object moved, average anew
  touch_m: 0.10          # a move needs a cause: a TCP this near since the mean began, or a
                         # pushed carrier (the plate) under the object that moved moved_m / 2
  lift_m: 0.02           # held: the mean until the holding TCP has moved this far from where
                         # it closed, then the raw estimate (it follows the object in the hand)
