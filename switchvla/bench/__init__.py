"""Benchmarks: each suite prints JSON with --json; tests never assert on wall time."""
