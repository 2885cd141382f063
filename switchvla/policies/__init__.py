"""Policies: the interface every policy implements, checkpoints, `load_policy`; a folder each."""
