# Run-time recovery around every learned policy (switchvla/runtime/regrasp.py); not stored in
# checkpoints. docs/experiments/20-regrasp.md.
#
# regrasp: a gripper measured and commanded under empty_m (no picked object holds the fingers
# that close) for confirm_steps steps, its TCP within near_m of a picked object as the policy
# sees it, closed on nothing: it is opened, the policy's queued chunks dropped and its
# previous contact set to 0; open_steps steps later the policy approaches again.
regrasp:
  enabled: true
  empty_m: 0.005         # a gripper closed under this holds nothing (command units above closed)
  near_m: 0.10           # ... with its TCP this near a picked object: an empty grasp
  confirm_steps: 3       # ... this many steps in a row
  open_steps: 5          # steps held open (past open_fraction of full) before the policy resumes
  open_fraction: 0.85
  max_retries: 3         # per instruction
