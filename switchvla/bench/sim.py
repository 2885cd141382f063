"""Simulator speed: ms per physics step, per image, per control step, and the real-time factor
of the 15 Hz loop (physics plus all configured cameras)."""

from __future__ import annotations

import mujoco
import numpy as np

from switchvla import cli
from switchvla.bench.timing import print_result, summary, time_calls


def _sway(env, step: int) -> np.ndarray:
    """A joint-space motion of both arms that keeps them moving without touching anything."""
    target = env.robot.home_command.copy()
    phase = 2 * np.pi * step / 45.0
    for arm_index in range(env.robot.n_arms):
        joints = env.robot.arm_slice(arm_index)
        sign = 1.0 if arm_index % 2 == 0 else -1.0
        target[joints.start + 0] += sign * 0.35 * np.sin(phase)
        target[joints.start + 1] += 0.2 * np.sin(phase + 1.0)
        target[joints.start + 3] += 0.25 * np.sin(phase + 2.0)
    return target


@cli.entry_point
def main(argv: list[str]) -> int:
    from switchvla.sim.env import WorkstationEnv

    parser = cli.ArgumentParser(prog="python -m switchvla.bench sim", description=__doc__)
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--steps", type=int, default=150, help="control steps timed (15 Hz)")
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("overrides", nargs="*", help="hydra overrides, e.g. sim.image_height=224")
    args = parser.parse_args(argv)

    env = WorkstationEnv.from_overrides([f"scene={args.scene}", *args.overrides])
    env.reset(0)
    counter = iter(range(10**9))
    step_ms = time_calls(lambda: env.step(_sway(env, next(counter))), args.steps, warmup=5)
    image_ms = time_calls(env.render, 100) / max(len(env.camera_names), 1)
    physics_ms = time_calls(lambda: mujoco.mj_step(env.model, env.data), 2000, warmup=50)
    control_period_ms = 1e3 / env.sim.control_hz
    result = {
        "scene": args.scene,
        "cameras": list(env.camera_names),
        "image_size": [env.sim.image_height, env.sim.image_width],
        "safety_filter": env.safety_filter is not None,
        "real_time_factor": control_period_ms / float(np.median(step_ms)),
        "control_step_ms_median": float(np.median(step_ms)),
        "control_step_ms_p99": float(np.percentile(step_ms, 99)),
        "physics_step_ms_median": float(np.median(physics_ms)),
        "image_ms_median": float(np.median(image_ms)),
        "physics_dt_s": env.sim.physics_dt,
        "control_hz": env.sim.control_hz,
        "control_step": summary(step_ms),
    }
    env.close()
    print_result(result, args.json)
    return 0
