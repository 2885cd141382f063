"""`python -m switchvla.bench SUITE [--json]`: measured speed and safety figures."""

from __future__ import annotations

import importlib
import sys

from switchvla import cli

SUITES = {
    "sim": "physics, rendering and the 15 Hz loop's real-time factor",
    "control": "safety filter, chunk check, minimum-jerk path and IK timings per QP solver",
    "safety": "adversarial chunks through the filter in MuJoCo: violations and collisions",
    "policy": "policy step latency (CPU and Florence-2-base sizes), training throughput, loop rate",
}


@cli.entry_point
def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: python -m switchvla.bench SUITE [--json] [suite options]\n\nsuites:")
        for name, text in SUITES.items():
            print(f"  {name:<8} {text}")
        print("\n`python -m switchvla.bench SUITE --help` lists a suite's options.")
        return 0 if argv else 2
    suite, rest = argv[0], argv[1:]
    if suite not in SUITES:
        raise cli.UsageError(f"unknown suite {suite!r}; valid: {list(SUITES)}")
    module = importlib.import_module(f"switchvla.bench.{suite}")
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
