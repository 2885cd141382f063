"""`python -m switchvla.doctor [--json]`: check the installation end to end.

Reports the render backend, whether every scene compiles, steps without MuJoCo warnings and
renders, and how closely the MuJoCo and Pinocchio models agree on the hand frames over random
in-limit configurations of all arms.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import sys
import traceback

import numpy as np

from switchvla import cli
from switchvla.config import group_choices, load_config

PACKAGES = (
    "torch",
    "transformers",
    "pin",
    "example-robot-data",
    "placo",
    "qpsolvers",
    "osqp",
    "mujoco",
    "numpy",
    "hydra-core",
)


def fk_agreement(env, samples: int, seed: int = 0) -> tuple[float, float]:
    """Largest hand position (m) and rotation (rad) difference, MuJoCo vs Pinocchio."""
    import mujoco

    from robots.transforms import rotation_angle

    rng = np.random.default_rng(seed)
    robot, kin = env.robot, env.kinematics
    worst_m = worst_rad = 0.0
    for _ in range(samples):
        command = rng.uniform(robot.command_lower, robot.command_upper)
        env._write_joints(command)
        mujoco.mj_kinematics(env.model, env.data)
        kin.forward(command)
        for arm_index, body in enumerate(env.index.hand_bodies):
            pose = kin.frame_pose(kin.hand_frames[arm_index])
            worst_m = max(worst_m, float(np.linalg.norm(pose[:3, 3] - env.data.xpos[body])))
            relative = pose[:3, :3].T @ env.data.xmat[body].reshape(3, 3)
            worst_rad = max(worst_rad, rotation_angle(relative))
    return worst_m, worst_rad


def check_scene(name: str, samples: int, overrides: list[str]) -> dict:
    from switchvla.sim.env import WorkstationEnv

    report: dict = {"compiles": False}
    try:
        env = WorkstationEnv.from_config(load_config([f"scene={name}", *overrides]))
        report["compiles"] = True
        obs = env.reset(0)
        for _ in range(15):
            obs = env.step(env.robot.home_command)
        report["steps"] = True
        report["warnings"] = env.warnings()
        report["images"] = {k: list(v.shape) for k, v in obs.images.items()}
        report["images_vary"] = all(float(v.std()) > 1.0 for v in obs.images.values())
        report["fk_max_error_m"], report["fk_max_error_rad"] = fk_agreement(env, samples)
        report["ok"] = not report["warnings"] and report["images_vary"]
        env.close()
    except Exception as error:  # the doctor reports, it does not crash
        report["ok"] = False
        report["error"] = f"{type(error).__name__}: {error}"
        report["traceback"] = traceback.format_exc(limit=3)
    return report


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(prog="python -m switchvla.doctor", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("--fk-samples", type=int, default=200, help="random configurations")
    parser.add_argument("overrides", nargs="*", help="hydra overrides applied to every scene")
    args = parser.parse_args(argv)

    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = None
    scenes = {
        name: check_scene(name, args.fk_samples, args.overrides) for name in group_choices("scene")
    }
    result = {
        "python": sys.version.split()[0],
        "render_backend": os.environ.get("MUJOCO_GL"),
        "packages": versions,
        "scenes": scenes,
        "fk_max_error_m": max(s.get("fk_max_error_m", np.inf) for s in scenes.values()),
        "fk_max_error_rad": max(s.get("fk_max_error_rad", np.inf) for s in scenes.values()),
        "ok": all(s["ok"] for s in scenes.values()) and None not in versions.values(),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"render backend: {result['render_backend']}")
        for name, version in versions.items():
            print(f"  {name:<20} {version or 'MISSING'}")
        for name, scene in scenes.items():
            status = "ok" if scene["ok"] else f"FAILED {scene.get('error', scene.get('warnings'))}"
            print(f"scene {name}: {status}")
        print(
            f"fk max error: {result['fk_max_error_m']:.2e} m, {result['fk_max_error_rad']:.2e} rad"
        )
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
