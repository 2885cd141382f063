"""`python -m switchvla.train`: train a policy (hydra overrides) or run a named recipe
(`recipe=workstation1`); `--help` says more (switchvla/training/trainer.py)."""

from switchvla.training.trainer import main

if __name__ == "__main__":
    raise SystemExit(main())
