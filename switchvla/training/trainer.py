"""Train a SwitchVLA policy: `python -m switchvla.train scene=workstation1 policy=switchvla
dataset=DIR [train=cpu] [policy.model=cpu] [train.steps=300] ...` (hydra overrides).

`python -m switchvla.train recipe=workstation1` makes a shipped checkpoint from nothing: every
stage of `configs/recipe/workstation1.yaml` (collect, train, estimator, ship, attach), resuming
after a kill; `recipe.params.state_steps=20` and the like override it, `recipe.dry_run=true`
prints the commands (switchvla/training/recipe.py).

`dataset=[DIR1,DIR2]` trains one policy on several datasets, e.g. both workstations' (switch
samples pair tasks of one scene; the checkpoint serves every scene it was trained on).

Multi-process: `torchrun --nproc_per_node N -m switchvla.train ...` (DDP; gloo on CPU, nccl on
GPU); the batch size is per process.

The run folder (`train.run_dir`, default `<output_dir>/train/<scene>-<policy>-<preset>`) gets
`config.yaml` (the resolved config), `metrics.csv` + `metrics.png` (held-out figures),
`checkpoints/last.pt` (resume: a torch file this job writes and alone reads, with
`weights_only=True`), `checkpoints/config.json` + `checkpoints/model.safetensors` (for
`load_policy`, no pickle), and the decoded-frame cache `cache/`. Every file is written
atomically. Killed and rerun with the same command, training continues from the last
checkpoint; the per-step random streams are derived from (seed, rank, step), so a resumed run
draws what the uninterrupted one would have.

`policy=mt_act` and `policy=diffusion` train the paper's MT-ACT and Diffusion Policy baselines
with this same job, batches and checkpoint format: the policy group names the model `family`
(`switchvla.policies.families`; none named: SwitchVLA), and its `model` a preset of that family.

`train.init_from=CHECKPOINT` starts a new run from a policy checkpoint's (EMA) weights with a
fresh optimizer and step 0, e.g. to train a finished run longer or to fine-tune it.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from omegaconf import OmegaConf
from tqdm import tqdm

from control.safety_filter_config import SafetyFilterConfig
from control.trajectory import PathLimits
from robots.description import RobotConfig
from robots.identity import describe
from switchvla import cli
from switchvla.config import compose_config, override_key
from switchvla.data.errors import DatasetError
from switchvla.data.union import DatasetUnion
from switchvla.errors import ConfigError
from switchvla.io_utils import atomic_path
from switchvla.policies import families
from switchvla.policies.checkpoint import (
    CHECKPOINT_DIR,
    RESUME_FILE,
    CheckpointError,
    PolicyCheckpoint,
    load_weights,
    read_checkpoint,
    read_resume,
    resolve_checkpoint,
    save_checkpoint,
    save_resume,
    trained_robot,
)
from switchvla.policies.switchvla.configuration_switchvla import make_config
from switchvla.policies.switchvla.modeling_switchvla import count_parameters
from switchvla.policies.switchvla.policy_switchvla import InferenceSettings
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.phrasing import Phrasebook
from switchvla.tasks.spec import load_tasks
from switchvla.training.batches import TrainingData, to_model
from switchvla.training.ema import EMA
from switchvla.training.heldout import evaluate
from switchvla.training.metrics_log import MetricsLog
from switchvla.training.schedule import cosine_decay

log = logging.getLogger("switchvla.train")
#: Top-level keys that are not in configs/config.yaml's defaults (added with `+`).
EXTRA_KEYS = ("dataset",)
GROUPS = {"policy": "switchvla", "train": "default"}
#: constant: the paper's (appendix A.4); cosine: half a cosine from `lr` down to `lr_min` at
#: `steps` (on workstation2 it lowered held-out error and did worse closed loop;
#: docs/experiments/06-cosine-lr.md).
LR_SCHEDULES = ("constant", "cosine")
#: What a baseline family (MT-ACT, Diffusion Policy) lacks, as vla_base: the policy group must
#: leave these off and train on forward samples only (`p_cur` 1).
SWITCH_INPUTS = ("use_previous_instruction", "use_contact", "use_behavior")


# --- configuration ---------------------------------------------------------------------------
@dataclass(frozen=True)
class TrainSettings:
    name: str
    steps: int
    batch_size: int
    lr: float
    weight_decay: float
    betas: tuple[float, float]
    warmup_steps: int
    grad_clip: float
    ema_decay: float
    bf16: bool
    device: str
    threads: int
    seed: int
    holdout_fraction: float
    split_seed: int
    eval_every: int
    eval_samples: int
    checkpoint_every: int
    run_dir: str | None
    lr_schedule: str = "constant"
    lr_min: float = 0.0
    #: A policy checkpoint whose EMA weights start this run (fresh optimizer, step 0): longer
    #: training of a finished run, or fine-tuning. A run folder's own `last.pt` wins (resume).
    init_from: str | None = None

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> TrainSettings:
        known = {f.name for f in fields(TrainSettings)}
        required = {f.name for f in fields(TrainSettings) if f.default is MISSING}
        unknown, missing = sorted(set(raw) - known), sorted(required - set(raw))
        if unknown or missing:
            raise ValueError(f"train config: unknown keys {unknown}, missing keys {missing}")
        settings = TrainSettings(**{**raw, "betas": tuple(raw["betas"])})
        if settings.device not in ("auto", "cpu", "cuda"):
            raise ValueError(f"train.device {settings.device!r}; valid: ['auto', 'cpu', 'cuda']")
        if settings.lr_schedule not in LR_SCHEDULES:
            raise ValueError(
                f"train.lr_schedule {settings.lr_schedule!r}; valid: {list(LR_SCHEDULES)}"
            )
        if not 0.0 <= settings.lr_min <= settings.lr:
            raise ValueError(
                f"train.lr_min {settings.lr_min} must lie in [0, train.lr={settings.lr}]"
            )
        for name in ("steps", "batch_size", "eval_every", "checkpoint_every", "eval_samples"):
            if getattr(settings, name) < 1:
                raise ValueError(f"train.{name} must be at least 1")
        return settings


def model_config_from(
    policy: dict[str, Any],
    object_names: list[str],
    gripper_dims: list[int] | None = None,
    command_dim: int | None = None,
) -> Any:
    """The policy group's model config, of the family it names (`baseline_config_from` for
    the baselines). SwitchVLA's: the preset + overrides + variant flags as one config;
    `gripper_dims` stay absolute with `relative_actions` (and are not recorded without it, so
    the config of an absolute run matches checkpoints from before the option: `init_from`);
    `command_dim`: the robot's command size (2n + 2), the model's action and state size unless
    `model_overrides` set them (the presets' 16 is the dual Panda's)."""
    try:
        family = families.family(policy.get("family"))
    except ValueError as error:
        raise ConfigError(f"policy.family: {error}") from None
    if family.name != families.DEFAULT_FAMILY:
        return baseline_config_from(policy, object_names, gripper_dims, command_dim)
    weights = policy.get("loss_weights") or {}
    relative = bool(policy.get("relative_actions", False))
    overrides = dict(policy.get("model_overrides") or {})
    overrides.update(
        observation=policy.get("observation", "rgb"),
        use_previous_instruction=bool(policy["use_previous_instruction"]),
        use_contact=bool(policy["use_contact"]),
        use_behavior=bool(policy["use_behavior"]),
        action_loss_weight=float(weights.get("action", 1.0)),
        contact_loss_weight=float(weights.get("contact", 1e-2)),
        behavior_loss_weight=float(weights.get("behavior", 1e-4)),
        object_position_loss_weight=float(weights.get("object_position", 0.0)),
        pretrained_path=policy.get("pretrained_path"),
        relative_actions=relative,
        absolute_action_dims=list(gripper_dims or []) if relative else [],
    )
    if overrides["observation"] == "state" or overrides["object_position_loss_weight"] > 0:
        overrides["object_names"] = list(object_names)
    if command_dim is not None:
        overrides.setdefault("action_dim", int(command_dim))
        overrides.setdefault("state_dim", int(command_dim))
    return make_config(str(policy["model"]), **overrides)


def baseline_config_from(
    policy: dict[str, Any],
    object_names: list[str],
    gripper_dims: list[int] | None = None,
    command_dim: int | None = None,
) -> Any:
    """A baseline family's preset + `model_overrides` + the inputs every policy shares (the
    state observation's objects, the action frame, the robot's command size)."""
    name = str(policy["family"])
    switched = [key for key in SWITCH_INPUTS if policy.get(key)]
    if switched or float(policy.get("p_cur", 1.0)) < 1.0:
        raise ConfigError(
            f"policy.family={name} sees only the current instruction, has no contact or behavior "
            f"head and trains on forward samples: set {switched or list(SWITCH_INPUTS)} false "
            f"and policy.p_cur=1.0 (got p_cur {policy.get('p_cur')})"
        )
    relative = bool(policy.get("relative_actions", False))
    overrides = dict(policy.get("model_overrides") or {})
    overrides.update(
        observation=policy.get("observation", "state"),
        relative_actions=relative,
        absolute_action_dims=list(gripper_dims or []) if relative else [],
        object_names=list(object_names),
    )
    if command_dim is not None:
        overrides.setdefault("action_dim", int(command_dim))
        overrides.setdefault("state_dim", int(command_dim))
    try:
        return families.make_config(name, str(policy["model"]), **overrides)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"policy={policy.get('name')}: {error}") from None


def prepare_overrides(argv: list[str]) -> list[str]:
    """Command-line overrides -> hydra overrides: add the policy/train groups and `dataset`,
    which configs/config.yaml does not list, with `+` (the last choice of a group wins)."""
    overrides: list[str] = []
    chosen: dict[str, int] = {}
    for item in argv:
        key = override_key(item)
        if key in GROUPS or key in EXTRA_KEYS:
            item = "+" + item.lstrip("+")
            if key in chosen:
                overrides[chosen[key]] = item
                continue
            chosen[key] = len(overrides)
        overrides.append(item)
    for group, default in GROUPS.items():
        if group not in chosen:
            overrides.append(f"+{group}={default}")
    return overrides


# --- distributed -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Process:
    rank: int
    world: int
    device: torch.device

    @property
    def main(self) -> bool:
        return self.rank == 0


def start_process(settings: TrainSettings) -> Process:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    use_cuda = settings.device == "cuda" or (
        settings.device == "auto" and torch.cuda.is_available()
    )
    if use_cuda:
        torch.cuda.set_device(local)
        device = torch.device("cuda", local)
    else:
        device = torch.device("cpu")
    if world > 1:
        dist.init_process_group("nccl" if use_cuda else "gloo")
    threads = settings.threads or max(1, (os.cpu_count() or 1) // world)
    torch.set_num_threads(threads)
    return Process(rank, world, device)


def barrier(process: Process) -> None:
    if process.world > 1:
        dist.barrier()


# --- helpers ---------------------------------------------------------------------------------
def default_run_dir(raw: dict[str, Any]) -> Path:
    policy = raw["policy"]
    return (
        Path(raw.get("output_dir", "outputs"))
        / "train"
        / (f"{raw['scene']['name']}-{policy['name']}-{policy['model']}")
    )


def step_seed(seed: int, rank: int, step: int) -> int:
    return int(np.random.SeedSequence([seed, rank, step]).generate_state(1)[0])


def learning_rate(settings: TrainSettings, step: int) -> float:
    """Linear warm-up over `warmup_steps`, then `lr_schedule` (constant: paper appendix A.4).

    The cosine runs from the end of the warm-up to `steps`; a resumed run with a larger
    `train.steps` stretches the rest of it.
    """
    warm = settings.warmup_steps
    if warm > 0 and step < warm:
        return settings.lr * (step + 1) / warm
    if settings.lr_schedule == "constant":
        return settings.lr
    return cosine_decay(settings.lr, settings.lr_min, (step - warm) / max(1, settings.steps - warm))


#: What must not change between a run and its resumption (the training budget may).
RESUME_KEYS = ("dataset", "policy", "scene")


def training_phrasings(
    raw: dict[str, Any], robot: RobotConfig, data_tasks: set[str]
) -> dict[str, list[str]]:
    """The training paraphrases (`configs/phrasing`) of the scene's tasks the data holds."""
    try:
        scene = SceneConfig.from_dict(raw["scene"])
        tasks = load_tasks(list(scene.task_entries), scene, tuple(a.name for a in robot.arms))
        book = Phrasebook.from_dict(raw.get("phrasing") or {})
        return {t.name: book.phrasings(t, "train") for t in tasks if t.name in data_tasks}
    except ValueError as error:
        raise ConfigError(f"policy.paraphrase_probability > 0: {error}") from None


def write_resolved_config(run_dir: Path, raw: dict[str, Any], resuming: bool) -> None:
    """Write `config.yaml`; refuse to resume a run with another dataset, policy or scene."""
    path = run_dir / "config.yaml"
    text = OmegaConf.to_yaml(OmegaConf.create(raw))
    if path.is_file() and path.read_text() != text:
        old = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
        changed = [
            k
            for k in RESUME_KEYS
            if _without_inference(old.get(k)) != _without_inference(raw.get(k))
        ]
        if resuming and changed:
            raise ConfigError(
                f"{run_dir} holds a run with other {changed} than this command; "
                "pass another train.run_dir= (or delete the folder) to start a new run"
            )
        log.warning(
            "%s differs from this command's config; the old one is config.previous.yaml", path
        )
        os.replace(path, path.with_suffix(".previous.yaml"))
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _without_inference(value: Any) -> Any:
    """Run-time settings may change on resume: they do not affect the weights."""
    if isinstance(value, dict) and "inference" in value:
        return {k: v for k, v in value.items() if k != "inference"}
    return value


def data_robot(union: DatasetUnion, robot: RobotConfig, dataset: Any) -> dict[str, Any] | None:
    """The identity the checkpoint records: the datasets' robot, which must be the training
    config's (the model's command layout, gripper columns and path limits are that robot's);
    for datasets that record none, the config's robot where its command names are the
    datasets' columns, else None (nothing says which robot it was)."""
    recorded = union.spec.identity
    if recorded is None:
        same = tuple(robot.command_names) == tuple(union.spec.joint_names)
        return robot.identity.to_dict() if same else None
    differences = recorded.differences(robot.identity)
    if differences:
        raise ConfigError(
            f"dataset {dataset} was recorded on another robot than robot={robot.name}: "
            + describe(differences, "in the dataset", "in the config")
            + f"; train with robot={recorded.name}"
        )
    return recorded.to_dict()


def path_limits(raw: dict[str, Any]) -> PathLimits:
    robot = RobotConfig.from_dict(raw["robot"])
    return PathLimits.from_configs(robot, SafetyFilterConfig.from_dict(raw.get("controller")))


def initialise_from(
    path: str,
    model: torch.nn.Module,
    ema: EMA,
    config: Any,
    data: TrainingData,
    robot: RobotConfig | None = None,
) -> None:
    """Load a policy checkpoint's EMA weights into the model and its EMA copy.

    The model configs must match (otherwise the weights mean something else), and so must the
    robot where both record one (the same command size on another robot is other commands);
    other normalisation stats (another dataset) only warn: fine-tuning on new data is legitimate.
    """
    try:
        source = read_checkpoint(path)
    except CheckpointError as error:
        raise ConfigError(f"train.init_from: {error}") from None
    if robot is not None:
        trained, where = trained_robot(resolve_checkpoint(path), source)
        if trained is not None and (differences := trained.differences(robot.identity)):
            raise ConfigError(
                f"train.init_from={path} was trained on another robot: "
                + describe(differences, where, f"robot={robot.name}")
            )
    if source.model_config.to_dict() != config.to_dict():
        theirs, ours = source.model_config.to_dict(), config.to_dict()
        differ = sorted(k for k in set(theirs) | set(ours) if theirs.get(k) != ours.get(k))
        raise ConfigError(
            f"train.init_from={path}: its model config differs from this run's in "
            f"{differ}; pass the policy/model overrides it was trained with"
        )
    for key, stats in data.stats.items():
        other = source.stats.get(key)
        if other is None or not (
            np.allclose(other.mean, stats.mean) and np.allclose(other.std, stats.std)
        ):
            log.warning(
                "train.init_from=%s was trained with other %r normalisation stats "
                "(another dataset?); this run uses its own",
                path,
                key,
            )
    load_weights(model, source.weights, resolve_checkpoint(path))
    ema.model.load_state_dict(model.state_dict())


# --- the job ---------------------------------------------------------------------------------
@cli.entry_point
def main(argv: list[str]) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    if any(arg.startswith("recipe=") for arg in argv):
        from switchvla.training import recipe

        return recipe.command(argv)
    raw = compose_config(prepare_overrides(argv))
    if not raw.get("dataset"):
        raise ConfigError("dataset=DIR is required (a LeRobot-layout dataset folder)")
    try:
        settings = TrainSettings.from_dict(raw["train"])
    except (ValueError, TypeError) as error:
        raise ConfigError(str(error)) from error
    process = start_process(settings)
    try:
        train(raw, settings, process)
    finally:
        if process.world > 1 and dist.is_initialized():
            dist.destroy_process_group()
    return 0


def train(raw: dict[str, Any], settings: TrainSettings, process: Process) -> None:
    run_dir = Path(settings.run_dir) if settings.run_dir else default_run_dir(raw)
    checkpoints = run_dir / CHECKPOINT_DIR
    policy_raw = raw["policy"]
    inference = InferenceSettings.from_dict(policy_raw.get("inference"))
    # Everything that can fail on bad input fails before the run folder is touched. The model
    # config needs the dataset's object names (state observation) before the data is loaded.
    try:
        union = DatasetUnion.open(raw["dataset"])
        object_names = list(union.spec.object_names)
    except (ValueError, DatasetError) as error:
        raise ConfigError(f"{error}") from None
    estimator = policy_raw.get("pose_estimator")
    if estimator is not None and policy_raw.get("observation") != "state":
        raise ConfigError(
            f"policy.pose_estimator={estimator} needs policy.observation=state "
            f"(got {policy_raw.get('observation')!r})"
        )
    if estimator is not None and not Path(estimator).is_file():
        raise ConfigError(f"policy.pose_estimator={estimator}: no such file")
    scene = str(raw["scene"]["name"])
    if scene not in union.scenes:
        raise ConfigError(f"scene={scene} but dataset {raw['dataset']} holds scenes {union.scenes}")
    robot = RobotConfig.from_dict(raw["robot"])
    recorded_robot = data_robot(union, robot, raw["dataset"])
    config = model_config_from(policy_raw, object_names, robot.gripper_indices, robot.command_dim)
    limits = path_limits(raw)
    # absent (older configs): canonical instructions only
    paraphrase_probability = float(policy_raw.get("paraphrase_probability", 0.0))
    phrasings = (
        training_phrasings(raw, robot, set(union.task_names))
        if paraphrase_probability > 0
        else None
    )
    if process.main:
        run_dir.mkdir(parents=True, exist_ok=True)
        write_resolved_config(run_dir, raw, resuming=(checkpoints / RESUME_FILE).is_file())

    def load_data(build: bool) -> TrainingData:
        return TrainingData(
            raw["dataset"],
            config,
            limits,
            p_cur=float(policy_raw["p_cur"]),
            rest_tolerance=policy_raw.get("rest_tolerance"),
            # absent (older configs): Algorithm 1's c_pre = c_t
            c_pre_window=int(policy_raw.get("c_pre_window", 0)),
            c_pre_flip=float(policy_raw.get("c_pre_flip", 0.0)),
            pose_estimator=policy_raw.get("pose_estimator"),
            phrasings=phrasings,
            paraphrase_probability=paraphrase_probability,
            holdout_fraction=settings.holdout_fraction,
            split_seed=settings.split_seed,
            cache_dir=run_dir / "cache",
            build_cache=build,
            progress=process.main,
        )

    if process.main:
        data = load_data(True)
    barrier(process)  # rank 0 has decoded the frames; the others map the same file
    if not process.main:
        data = load_data(False)
    tokens = data.tokens().to(process.device)

    torch.manual_seed(settings.seed)  # identical initial weights on every rank
    model = families.build_model(config).to(process.device)
    ema = EMA(model, settings.ema_decay)
    optimizer = torch.optim.AdamW(
        [p for p in model.parameters() if p.requires_grad],
        lr=settings.lr,
        betas=settings.betas,
        weight_decay=settings.weight_decay,
    )
    metrics = MetricsLog(run_dir)
    start_step, elapsed_before = 0, 0.0
    resume_file = checkpoints / RESUME_FILE
    if resume_file.is_file():
        state = read_resume(resume_file)
        if state.training is None:
            raise CheckpointError(resume_file, "has no training state to resume from")
        load_weights(model, state.training["model"], resume_file)
        ema.load_state_dict(state.training["ema"])
        optimizer.load_state_dict(state.training["optimizer"])
        start_step = int(state.training["step"])
        elapsed_before = float(state.training.get("elapsed_s", 0.0))
        metrics.resume(start_step)
        if process.main:
            log.info("resuming %s at step %d", run_dir, start_step)
    elif settings.init_from:
        initialise_from(settings.init_from, model, ema, config, data, robot)
        if process.main:
            log.info("initialised from %s", settings.init_from)
    ema.model.to(process.device)
    if process.main:
        log.info(
            "model %s %s: %.2fM parameters (%.2fM trainable); %d train / %d held-out episodes; "
            "global batch %d",
            config.family,
            config.preset,
            count_parameters(model) / 1e6,
            count_parameters(model, trainable_only=True) / 1e6,
            len(data.train_episodes),
            len(data.eval_episodes),
            settings.batch_size * process.world,
        )
    if process.world > 1:
        device_ids = [process.device.index] if process.device.type == "cuda" else None
        network = torch.nn.parallel.DistributedDataParallel(model, device_ids=device_ids)
    else:
        network = model
    eval_batches = data.eval_batches(settings.eval_samples, settings.batch_size, settings.seed)

    def checkpoint(step: int, elapsed: float) -> None:
        policy = PolicyCheckpoint(
            model_config=config,
            weights=ema.model.state_dict(),
            stats=data.stats,
            tasks=data.tasks,
            home_poses={k: v.tolist() for k, v in data.home_poses.poses.items()},
            scene=data.reader.spec.scene,  # "a+b" for several scenes
            step=step,
            wrist_camera=data.reader.spec.wrist_camera,
            top_cameras=data.reader.top_cameras,
            robot=recorded_robot,
            inference=inference.to_dict(),
            training={
                "model": model.state_dict(),
                "ema": ema.state_dict(),
                "optimizer": optimizer.state_dict(),
                "step": step,
                "elapsed_s": elapsed,
            },
        )
        save_resume(checkpoints / RESUME_FILE, policy)
        save_checkpoint(checkpoints, policy)

    autocast = torch.autocast(process.device.type, dtype=torch.bfloat16, enabled=settings.bf16)
    bar = tqdm(
        total=settings.steps,
        initial=start_step,
        desc="train",
        disable=not process.main,
        dynamic_ncols=True,
    )
    window: dict[str, list[float]] = {}
    window_samples, window_time = 0, 0.0
    started = time.perf_counter()
    for step in range(start_step, settings.steps):
        tick = time.perf_counter()
        model.train()
        rng = np.random.default_rng(step_seed(settings.seed, process.rank, step))
        batch = data.sample_batch(rng, settings.batch_size)
        inputs, targets = to_model(batch, tokens, process.device)
        generator = torch.Generator(device=process.device).manual_seed(
            step_seed(settings.seed + 1, process.rank, step)
        )
        for group in optimizer.param_groups:
            group["lr"] = learning_rate(settings, step)
        with autocast:
            losses = network(inputs, targets, generator=generator)
        optimizer.zero_grad(set_to_none=True)
        losses["total"].backward()
        if settings.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), settings.grad_clip)
        optimizer.step()
        ema.update(model)
        for key, value in losses.items():
            window.setdefault(key, []).append(float(value.detach()))
        window_samples += settings.batch_size * process.world
        window_time += time.perf_counter() - tick
        done = step + 1
        bar.update(1)
        bar.set_postfix(
            loss=f"{window['total'][-1]:.3f}",
            samples_s=f"{window_samples / max(window_time, 1e-9):.1f}",
        )
        if done % settings.eval_every == 0 or done == settings.steps:
            if process.main:
                row = {
                    "step": float(done),
                    "samples_seen": float(done * settings.batch_size * process.world),
                    "lr": float(learning_rate(settings, step)),
                    "samples_per_s": window_samples / max(window_time, 1e-9),
                    "elapsed_s": elapsed_before + time.perf_counter() - started,
                }
                row.update(
                    {
                        f"train_{k if k != 'total' else 'loss'}": float(np.mean(v))
                        for k, v in window.items()
                    }
                )
                figures = evaluate(ema.model, eval_batches, tokens, process.device, settings.seed)
                row.update({f"eval_{k}": v for k, v in figures.items()})
                metrics.append(row)
                bar.write(
                    f"step {done}: loss {row['train_loss']:.4f}, "
                    + ", ".join(f"{k} {v:.4f}" for k, v in figures.items())
                    + f", {row['samples_per_s']:.1f} samples/s"
                )
            window, window_samples, window_time = {}, 0, 0.0
            barrier(process)
        if done % settings.checkpoint_every == 0 or done == settings.steps:
            if process.main:
                checkpoint(done, elapsed_before + time.perf_counter() - started)
            barrier(process)
    bar.close()
    if process.main:
        log.info("done: %s", run_dir)


if __name__ == "__main__":
    sys.exit(main())
