# The sandwich pick alone, no switch: the left arm's narrowest grasp (6 cm across, 8 cm of finger
# stroke), where a policy's aim shows first. Ten layouts as in docs/experiments/16-ws2-pose-pipeline.md:
#   python -m switchvla.eval --scene workstation2 --policy P --scenario THIS_FILE --trials 10 \
#       --seed-base 3000 --videos 0 --workers 2 --out outputs/eval/sandwich-NAME --json
name: sandwich
tasks: [sandwich_to_plate]
switches: []
