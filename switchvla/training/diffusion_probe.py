"""Where a diffusion policy's sampled chunks go wrong, on its run's held-out batches.

    python -m switchvla.training.diffusion_probe RUN_DIR CHECKPOINT [--json]

RUN_DIR is a `switchvla.train` run of the `diffusion` family (its `config.yaml` names the data
and the split; its frame cache is reused), CHECKPOINT its weights (a run's checkpoint folder or
a shipped one). Three measurements, in normalised action units (1.0 = predicting the mean):

- `sampled`: the MSE of chunks sampled from pure noise with 10, 50 and 100 DDIM steps;
- `one_step`: at a fixed t, the MSE of the network's clean-chunk estimate from the held-out
  target noised to t; with the instruction (or the whole condition) shuffled across the batch,
  to show how much the condition carries;
- `chain_from_target`: the 10-step chain started from the target noised to the first sampling
  step instead of pure noise.

One-step estimates that are good beside a sampled MSE that is bad point at where sampling
starts, not at the fit: this is how the epsilon run of docs/baselines.md was diagnosed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from robots.description import RobotConfig
from switchvla import cli
from switchvla.data.union import DatasetUnion
from switchvla.errors import ConfigError
from switchvla.policies import families
from switchvla.policies.checkpoint import load_weights, read_checkpoint, resolve_checkpoint
from switchvla.policies.diffusion.ddim import add_noise, clean_estimate, ddim_step, sampling_steps
from switchvla.policies.diffusion.modeling_diffusion import DiffusionModel
from switchvla.training.batches import TrainingData, to_model
from switchvla.training.trainer import TrainSettings, model_config_from, path_limits

ONE_STEP_TIMES = (0, 10, 30, 60, 80, 90, 99)
SAMPLING_STEPS = (10, 50, 100)


def held_out(run_dir: Path, samples: int) -> tuple[Any, Any, Any]:
    """The run's held-out (inputs, targets) and its model config, as its trainer built them."""
    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        raise ConfigError(f"{run_dir}: no config.yaml; not a switchvla.train run folder")
    raw = OmegaConf.to_container(OmegaConf.load(config_file), resolve=True)
    settings = TrainSettings.from_dict(raw["train"])
    policy = raw["policy"]
    union = DatasetUnion.open(raw["dataset"])
    robot = RobotConfig.from_dict(raw["robot"])
    config = model_config_from(
        policy, list(union.spec.object_names), robot.gripper_indices, robot.command_dim
    )
    data = TrainingData(
        raw["dataset"],
        config,
        path_limits(raw),
        p_cur=float(policy["p_cur"]),
        rest_tolerance=policy.get("rest_tolerance"),
        pose_estimator=policy.get("pose_estimator"),
        holdout_fraction=settings.holdout_fraction,
        split_seed=settings.split_seed,
        cache_dir=run_dir / "cache",
        build_cache=not (run_dir / "cache").is_dir(),
        progress=True,
    )
    batch = data.eval_batches(samples, samples, settings.seed)[0]
    inputs, targets = to_model(batch, data.tokens(), "cpu")
    return inputs, targets, config


def _mse(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).pow(2).mean())


@torch.no_grad()
def probe(model: DiffusionModel, inputs: Any, targets: Any, seed: int = 0) -> dict[str, Any]:
    config = model.config
    actions = targets.actions.float()
    alpha_bars = model.alpha_bars.cpu()
    batch = len(actions)
    generator = torch.Generator().manual_seed(seed)
    sampled = {
        str(n): _mse(
            model.sample(
                inputs, num_steps=n, generator=torch.Generator().manual_seed(seed)
            ).actions,
            actions,
        )
        for n in SAMPLING_STEPS
    }
    cond = model.condition(inputs)
    perm = torch.randperm(batch, generator=generator)
    width = config.instruction_dim
    conditions = {
        "true": cond,
        "instruction_shuffled": torch.cat([cond[:, :-width], cond[perm, -width:]], dim=-1),
        "all_shuffled": cond[perm],
    }

    def noised(t: int) -> torch.Tensor:
        noise = torch.randn(actions.shape, generator=generator)
        return add_noise(actions, noise, torch.full((batch,), t, dtype=torch.long), alpha_bars)

    one_step: dict[str, dict[str, float]] = {}
    for t in ONE_STEP_TIMES:
        x = noised(t)
        step = torch.full((batch,), t, dtype=torch.long)
        one_step[str(t)] = {
            name: _mse(
                clean_estimate(
                    x, model.unet(x, step, c).float(), t, alpha_bars, config.prediction_type
                ),
                actions,
            )
            for name, c in conditions.items()
        }
    times = sampling_steps(config.train_steps, config.num_inference_steps, config.timestep_spacing)
    x = noised(times[0])
    for index, t in enumerate(times):
        t_prev = times[index + 1] if index + 1 < len(times) else -1
        output = model.unet(x, torch.full((batch,), t, dtype=torch.long), cond).float()
        x0 = clean_estimate(x, output, t, alpha_bars, config.prediction_type, config.clip_sample)
        x = ddim_step(x, x0, t, t_prev, alpha_bars)
    return {
        "prediction_type": config.prediction_type,
        "timestep_spacing": config.timestep_spacing,
        "samples": batch,
        "sampled": sampled,
        "one_step": one_step,
        "chain_from_target": _mse(x, actions),
    }


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.training.diffusion_probe",
        description=__doc__.split("\n\n", 1)[0],
    )
    parser.add_argument("run_dir", type=Path, help="a switchvla.train run folder (diffusion)")
    parser.add_argument("checkpoint", type=Path, help="the weights to probe")
    parser.add_argument(
        "--samples", type=cli.integer(1), default=256, help="held-out samples (default 256)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    inputs, targets, _ = held_out(args.run_dir, args.samples)
    file = resolve_checkpoint(args.checkpoint)
    checkpoint = read_checkpoint(file)
    if checkpoint.model_config.family != "diffusion":
        raise ConfigError(
            f"{args.checkpoint}: a {checkpoint.model_config.family} checkpoint; "
            "the probe reads diffusion policies"
        )
    model = families.build_model(checkpoint.model_config)
    load_weights(model, checkpoint.weights, file)
    model.eval()
    figures = probe(model, inputs, targets)
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(
        f"{figures['prediction_type']} / {figures['timestep_spacing']}, "
        f"{figures['samples']} held-out samples"
    )
    for n, mse in figures["sampled"].items():
        print(f"  sampled, {n:>3} DDIM steps: {mse:.4f}")
    for t, by_condition in figures["one_step"].items():
        cells = "  ".join(f"{name} {mse:.4f}" for name, mse in by_condition.items())
        print(f"  one step from t = {t:>2}: {cells}")
    print(f"  chain from the noised target: {figures['chain_from_target']:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
