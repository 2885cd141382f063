# A stand-in for the VLM: simulator truth at the VLM's sample frames, each flipped at flip_rate,
# then the same imputation and mode filter (see vlm.yaml for the window measurements).
flip_rate: 0.2
sample_hz: 0.3333333333
window: 31
seed: 0
