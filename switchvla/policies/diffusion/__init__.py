"""Diffusion Policy (Chi et al.), language-conditioned: a baseline of the paper."""
