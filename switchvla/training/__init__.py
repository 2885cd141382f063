"""Training: the trainer's pieces, the pose estimator's trainer, checkpoints, recipes."""
