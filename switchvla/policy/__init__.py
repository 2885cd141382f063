"""Policies: the interface every policy (learned or scripted) implements, and SwitchVLA."""
