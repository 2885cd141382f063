"""Policy speed: ms per `step` (CPU preset and Florence-2-base sizes), training samples/s, and
`loop_hz`, the rate of the full closed loop (three cameras, policy, safety filter, physics).

A step that predicts a new chunk (10 Euler steps) is the expensive case (`chunk_ms_*`, the
steps of `replan_every = 1`); with `replan_every = n` only every n-th step predicts and the
others read the ensembler. The top-level `step_ms_*` and `loop_hz` are those of the shipped
setting (`inference.replan_every` in configs/policy/switchvla.yaml, or the checkpoint's);
every n in `--replan` is reported under `cpu` and `loop`. `served` is the same policy behind a
local policy server (`switchvla.serve`) in the closed loop: client round trip and server-side
step time (`--served-steps`, 0 skips it).
Weights are random unless `--checkpoint` names a trained policy (timings do not depend on
the values). Threads: `--threads` (default 1: on a shared 2-core machine a second OpenMP
thread competing with another process makes small matmuls up to 100x slower).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from switchvla import cli
from switchvla.bench.timing import print_result, summary, time_calls

INSTRUCTION = "pick up lemon place on plate"


def random_policy(preset: str, config, replan_every: int):
    """A policy of random weights whose actions stay near the robot's home command."""
    from switchvla.policies.common.normalization import NormStats
    from switchvla.policies.switchvla.configuration_switchvla import make_config
    from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
    from switchvla.policies.switchvla.policy_switchvla import InferenceSettings, SwitchVLAPolicy
    from switchvla.policies.task_table import TaskTable

    model = SwitchVLAModel(make_config(preset), load_pretrained=False)
    home = config.robot.home_command
    stats = {
        "state": NormStats(home.copy(), np.full(home.size, 0.5)),
        "action": NormStats(home.copy(), np.full(home.size, 0.02)),
    }
    tasks = TaskTable([t.name for t in config.tasks], [t.instruction for t in config.tasks])
    settings = InferenceSettings(replan_every=replan_every)
    return SwitchVLAPolicy(model, stats, tasks, settings, device="cpu")


def step_times(policy, observation, steps: int) -> np.ndarray:
    policy.reset()
    return time_calls(lambda: policy.step(observation, INSTRUCTION), steps, warmup=3)


def step_figures(samples: np.ndarray) -> dict[str, float]:
    return {
        "step_ms_median": float(np.median(samples)),
        "step_ms_p99": float(np.percentile(samples, 99)),
        "step_ms_mean": float(np.mean(samples)),
        "n": int(samples.size),
    }


def training_samples_per_s(preset: str, batch_size: int, steps: int) -> float:
    """Forward + backward + AdamW of the preset on a random batch (no data loading)."""
    from switchvla.policies.common.language import InstructionEncoder
    from switchvla.policies.switchvla.configuration_switchvla import make_config
    from switchvla.policies.switchvla.modeling_switchvla import ModelInputs, SwitchVLAModel, Targets

    config = make_config(preset)
    model = SwitchVLAModel(config, load_pretrained=False).train()
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-4)
    tokens = InstructionEncoder(config)([INSTRUCTION] * batch_size)
    size, cameras = config.image_size, len(config.cameras)
    inputs = ModelInputs(
        state=torch.randn(batch_size, config.state_dim),
        l_cur=tokens,
        l_pre=tokens,
        c_pre=torch.ones(batch_size),
        images=torch.randint(0, 256, (batch_size, cameras, size, size, 3), dtype=torch.uint8),
    )
    targets = Targets(
        torch.randn(batch_size, config.chunk_size, config.action_dim),
        torch.ones(batch_size),
        torch.zeros(batch_size, dtype=torch.long),
    )

    def one_step() -> None:
        loss = model(inputs, targets)["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    samples = time_calls(one_step, steps, warmup=1)
    return batch_size / (float(np.median(samples)) / 1e3)


def loop_rate(env, policy, steps: int) -> dict[str, float]:
    """Closed-loop control steps per second: render + policy + safety filter + physics."""
    observation = env.reset(0)
    policy.reset()
    policy_ms = []
    start = time.perf_counter()
    for _ in range(steps):
        out = policy.step(observation, INSTRUCTION)
        policy_ms.append(out.timing_ms["step"])
        observation = env.step(out.action)
    elapsed = time.perf_counter() - start
    return {
        "loop_hz": steps / elapsed,
        "loop_step_ms_mean": 1e3 * elapsed / steps,
        "policy_step_ms_mean": float(np.mean(policy_ms)),
    }


def resting_filter_times(policy, observation, repeats: int = 500) -> dict[str, float] | None:
    """The resting filter's share of a camera policy's step (None without one): its TCPs'
    kinematics and the per-object update, on the estimator's poses of `observation`."""
    from switchvla.runtime.estimated_poses import EstimatedPoses
    from switchvla.runtime.resting_filter import RestingFilter

    additions = getattr(policy, "addition", None)
    resting = additions(RestingFilter) if additions else None
    if resting is None:
        return None
    poses = additions(EstimatedPoses).reader(observation)
    joints = observation.joint_positions
    return summary(time_calls(lambda: resting(poses, joints), repeats))


def shipped_replan_every(checkpoint: str | None) -> int:
    """The replan_every a user gets: the checkpoint's, else the policy config's."""
    if checkpoint:
        from switchvla.policies.checkpoint import read_checkpoint, resolve_checkpoint

        return int(read_checkpoint(resolve_checkpoint(checkpoint)).inference["replan_every"])
    from omegaconf import OmegaConf

    from switchvla.config import CONFIG_DIR

    policy = OmegaConf.load(CONFIG_DIR / "policy" / "switchvla.yaml")
    return int(policy.inference.replan_every)


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(prog="python -m switchvla.bench policy", description=__doc__)
    parser.add_argument("--scene", default="workstation1")
    parser.add_argument("--steps", type=int, default=60, help="policy steps timed per setting")
    parser.add_argument(
        "--replan",
        type=int,
        nargs="+",
        default=None,
        help="replan_every values (default: 1 and the shipped setting)",
    )
    parser.add_argument("--florence-steps", type=int, default=5, help="0 skips florence2_base")
    parser.add_argument("--loop-steps", type=int, default=90)
    parser.add_argument(
        "--served-steps", type=int, default=45, help="served closed-loop steps (0 skips)"
    )
    parser.add_argument("--train-batch", type=int, default=32)
    parser.add_argument("--train-steps", type=int, default=4)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: leave)")
    parser.add_argument("--checkpoint", default=None, help="time a trained policy instead")
    parser.add_argument("--json", action="store_true", help="print JSON only")
    args = parser.parse_args(argv)

    from switchvla.config import load_config
    from switchvla.policies.switchvla.configuration_switchvla import make_config
    from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel, count_parameters
    from switchvla.sim.env import WorkstationEnv

    if args.threads > 0:
        torch.set_num_threads(args.threads)
    config = load_config([f"scene={args.scene}"])
    env = WorkstationEnv.from_config(config)
    observation = env.reset(0)

    def cpu_policy(replan: int):
        if args.checkpoint:
            from switchvla.policies.loading import load_policy

            policy = load_policy(args.checkpoint, config, device="cpu")
            policy.policy.settings.replan_every = replan
            return policy
        return random_policy("cpu", config, replan)

    shipped = shipped_replan_every(args.checkpoint)
    replans = sorted(set(args.replan or [1, shipped]) | {1, shipped})
    result: dict = {
        "scene": args.scene,
        "replan_every": shipped,
        "threads": torch.get_num_threads(),
        "checkpoint": args.checkpoint,
        "params": {
            name: count_parameters(SwitchVLAModel(make_config(name), load_pretrained=False))
            for name in ("tiny", "cpu", "florence2_base")
        },
        "cpu": {},
        "loop": {},
    }
    for replan in replans:
        policy = cpu_policy(replan)
        result["cpu"][f"replan_every_{replan}"] = step_figures(
            step_times(policy, observation, args.steps)
        )
        result["loop"][f"replan_every_{replan}"] = loop_rate(env, policy, args.loop_steps)
    chunk, default = result["cpu"]["replan_every_1"], result["cpu"][f"replan_every_{shipped}"]
    result["chunk_ms_median"], result["chunk_ms_p99"] = (
        chunk["step_ms_median"],
        chunk["step_ms_p99"],
    )
    result["step_ms_median"] = default["step_ms_median"]
    result["step_ms_p99"] = default["step_ms_p99"]
    result["step_ms_mean"] = default["step_ms_mean"]
    result["loop_hz"] = result["loop"][f"replan_every_{shipped}"]["loop_hz"]
    result["resting_filter"] = resting_filter_times(policy, observation)
    if args.served_steps > 0:
        from switchvla.bench.served import served_loop

        result["served"] = served_loop(env, cpu_policy(shipped), config, args.served_steps)
    if args.florence_steps > 0:
        policy = random_policy("florence2_base", config, 1)
        result["florence2_base"] = step_figures(
            step_times(policy, observation, args.florence_steps)
        )
    result["train_samples_per_s"] = (
        training_samples_per_s("cpu", args.train_batch, args.train_steps)
        if args.train_steps > 0
        else None
    )
    result["train_batch_size"] = args.train_batch
    result["image_ms"] = summary(time_calls(env.render, 20)) if env.sim.render else None
    env.close()
    print_result(result, args.json)
    return 0
