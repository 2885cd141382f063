"""`python -m switchvla.training.ship RUN_DIR DEST`: a trained run -> a checkpoint folder to share.

DEST gets what `load_policy` needs and what a reader needs to trust it:

    config.json        model config, stats, tasks, home poses, inference settings, cameras
    model.safetensors  the EMA weights (config.json + model.safetensors load without pickle)
    config.yaml        the run's resolved training config
    metrics.csv    held-out curves (action error, contact and behavior accuracy) and .png
    MODEL_CARD.md  data, budget, held-out figures, how to reproduce and how to load

The model card is written from the files themselves (checkpoint, config, metrics, dataset
metadata), so it cannot drift from what was trained. A run written before checkpoints were
safetensors (its `checkpoints/policy.pt` only) ships with `--allow-legacy-pickle`, which reads
it with `torch.load(weights_only=True)` and writes DEST in the new format.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import shutil
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from switchvla import cli
from switchvla.errors import ConfigError
from switchvla.io_utils import atomic_path
from switchvla.policies.checkpoint import (
    CHECKPOINT_DIR,
    CheckpointError,
    PolicyCheckpoint,
    read_checkpoint,
    resolve_checkpoint,
    save_checkpoint,
    trained_robot,
)
from switchvla.training.estimator_card import STATE_OBSERVATION

RUN_FILES = ("config.yaml", "metrics.csv", "metrics.png")


def last_metrics(path: Path) -> dict[str, float]:
    with path.open() as file:
        rows = [row for row in csv.DictReader(file) if row.get("eval_behavior_acc") != ""]
    if not rows:
        raise ValueError(f"{path}: no held-out evaluation rows")
    return {key: float(value) for key, value in rows[-1].items() if value not in ("", None)}


@dataclass(frozen=True)
class Collection:
    """How a dataset was collected, read from its episodes' extras (what `collect` records)."""

    noise: dict | None = None
    prelude_fraction: float = 0.0
    region_scale: float = 1.0
    preludes: int = 0  # episodes that start after another task
    miss_fraction: float = 0.0
    misses: int = 0  # episodes that start after a missed grasp
    episodes_per_task: int = 50
    tasks: tuple[str, ...] = ()  # the collected tasks, in order of first appearance
    seed_base: int = 0
    wrist_camera: dict | None = None  # the mount the images were rendered from
    top_camera: dict | None = None  # the scene camera the images were rendered from


def dataset_list(value) -> list[str]:
    """The run's `dataset`: one folder or a list of them (`switchvla.data.union`)."""
    from switchvla.data.union import dataset_roots

    return [str(root) for root in dataset_roots(value)] if value else []


def dataset_scene(dataset: str, default: str) -> str:
    """The scene a dataset was collected in (its spec), or `default` if it is not here."""
    if not (Path(dataset) / "meta").is_dir():
        return default
    from switchvla.data.lerobot_reader import DatasetReader

    return DatasetReader(dataset).spec.scene


def collection_settings(dataset: str | None) -> Collection:
    if not dataset or not (Path(dataset) / "meta").is_dir():
        return Collection()
    from switchvla.data.lerobot_reader import DatasetReader

    reader = DatasetReader(dataset)
    episodes = reader.episodes
    if not episodes:
        return Collection()
    first = episodes[0].extras
    counts = Counter(e.task for e in episodes)
    return Collection(
        noise=first.get("noise"),
        prelude_fraction=float(first.get("prelude_fraction", 0.0)),
        region_scale=float(first.get("region_scale", 1.0)),
        preludes=sum("prelude" in e.extras for e in episodes),
        miss_fraction=float(first.get("miss_fraction", 0.0)),
        misses=sum("miss" in e.extras for e in episodes),
        episodes_per_task=max(counts.values()),
        tasks=tuple(counts),
        seed_base=min(e.seed for e in episodes),
        wrist_camera=reader.spec.wrist_camera,
        top_camera=reader.spec.top_camera,
    )


def dataset_summary(dataset: str | None, collection: Collection) -> str:
    if not dataset:
        return "unknown"
    info = Path(dataset) / "meta" / "info.json"
    if not info.is_file():
        return f"`{dataset}`"
    meta = json.loads(info.read_text())
    noise = collection.noise
    notes = []
    if noise:
        notes.append(
            f"executed with DART noise (sigma {noise['sigma']} rad, tau {noise['tau']} s, "
            f"fade {noise['fade_s']} s; the plan is recorded)"
        )
    if collection.preludes:
        notes.append(f"{collection.preludes} start after another task was done (unrecorded)")
    if collection.misses:
        notes.append(f"{collection.misses} start after a missed grasp of their object (unrecorded)")
    if collection.region_scale != 1.0:
        notes.append(f"objects placed in regions {collection.region_scale} x the scene's")
    return (
        f"`{dataset}`: {meta.get('total_episodes')} scripted-expert demonstrations, "
        f"{meta.get('total_frames')} frames at {meta.get('fps')} Hz, "
        f"{meta.get('total_tasks')} tasks (no switch-specific data)"
        + "".join(f", {note}" for note in notes)
    )


def collect_command(scene: str, dataset: str, collection: Collection) -> str:
    noise = collection.noise
    flags = (
        f" --noise-sigma {noise['sigma']} --noise-tau {noise['tau']} --noise-fade {noise['fade_s']}"
        if noise
        else ""
    )
    if collection.prelude_fraction:
        flags += f" --prelude-fraction {collection.prelude_fraction}"
    if collection.miss_fraction:
        flags += f" --miss-fraction {collection.miss_fraction}"
    if collection.region_scale != 1.0:
        flags += f" --region-scale {collection.region_scale}"
    if collection.tasks and set(collection.tasks) != set(task_names(scene)):
        flags += " --tasks " + " ".join(collection.tasks)
    if collection.seed_base:
        flags += f" --seed-base {collection.seed_base}"
    flags += "".join(f" {shlex.quote(item)}" for item in mount_overrides(collection.wrist_camera))
    flags += "".join(
        f" {shlex.quote(item)}" for item in top_camera_overrides(scene, collection.top_camera)
    )
    return (
        f"python -m switchvla.collect --scene {scene} "
        f"--episodes-per-task {collection.episodes_per_task} --out {dataset} --workers 2{flags}"
    )


def mount_overrides(mount: dict | None) -> list[str]:
    """The `robot.wrist_camera.*` overrides that reproduce `mount` from the robot config's."""
    if mount is None:
        return []
    from robots.description import CameraMount
    from switchvla.config import load_config

    default = load_config().robot.wrist_camera.overrides()
    return [item for item in CameraMount.from_dict(mount).overrides() if item not in default]


def top_camera_overrides(scene: str, camera: dict | None) -> list[str]:
    """The `scene.top_camera.*` overrides that reproduce `camera` from the scene config's."""
    from switchvla.config import group_choices, load_config
    from switchvla.sim.scene_config import CameraConfig

    if camera is None:
        return []
    items = CameraConfig.from_dict(camera).overrides()
    if scene not in group_choices("scene"):
        return items
    default = load_config([f"scene={scene}"]).scene.top_camera.overrides()
    return [item for item in items if item not in default]


def task_names(scene: str) -> list[str]:
    """The tasks of a scene's config ([] for a scene that is not configured here)."""
    from switchvla.config import group_choices, load_config

    if scene not in group_choices("scene"):
        return []
    return [task.name for task in load_config([f"scene={scene}"]).tasks]


def sampler_summary(policy) -> str:
    paraphrase = float(policy.get("paraphrase_probability", 0.0))
    words = (
        f"; instructions paraphrased with p {paraphrase} (configs/phrasing)"
        if paraphrase > 0
        else "; canonical instructions only"
    )
    if float(policy.p_cur) >= 1.0:
        return f"P_cur {policy.p_cur} (forward samples only){words}"
    window, flip = policy.get("c_pre_window"), policy.get("c_pre_flip")
    c_pre = (
        "c_pre = c_t in switch samples (Algorithm 1)"
        if window is None
        else f"switch-sample c_pre from a frame within {window} frames, flipped with p {flip}"
    )
    return f"P_cur {policy.p_cur}, {c_pre}, loss weights {dict(policy.loss_weights)}{words}"


def mount_summary(mount: dict | None) -> str:
    if mount is None:
        return "mount not recorded (the robot config's default when the data was collected)"
    xyz, rpy = (", ".join(f"{v:g}" for v in mount[k]) for k in ("xyz", "rpy"))
    return (
        f"on `{mount['body']}` at xyz ({xyz}) m, rpy ({rpy}) rad, fovy {mount['fovy']:g} deg "
        "(eval and run render these)"
    )


def top_camera_summary(cameras: dict[str, dict], scenes: list[str]) -> str:
    if not cameras:
        return "not recorded (the scene config's when the data was collected)"
    parts = []
    for scene in scenes:
        camera = cameras.get(scene)
        if camera is None:
            parts.append(f"{scene}: not recorded")
            continue
        xyz, lookat = (", ".join(f"{v:g}" for v in camera[k]) for k in ("xyz", "lookat"))
        parts.append(f"{scene}: at ({xyz}) m looking at ({lookat}), fovy {camera['fovy']:g} deg")
    return "; ".join(parts) + " (eval and run render these)"


#: Keys the card's command sets itself (the data, the steps, where it starts) or that only say
#: where the run was written.
_COMMAND_KEYS = ("dataset", "train.steps", "train.run_dir", "train.init_from")


def training_overrides(config: dict) -> list[str]:
    """The overrides a run was trained with beyond its scene/policy/train choices: its saved
    config against those groups' defaults (so the card's command reproduces e.g. `p_cur`)."""
    from switchvla.config import compose_config, override_key, overrides_between
    from switchvla.training.trainer import prepare_overrides

    groups = [
        f"scene={config['scene']['name']}",
        f"policy={config['policy']['name']}",
        f"train={config['train']['name']}",
    ]
    base = compose_config(prepare_overrides(groups))
    return [
        item
        for item in overrides_between(base, config)
        if not any(
            override_key(item) == key or override_key(item).startswith(f"{key}.")
            for key in _COMMAND_KEYS
        )
    ]


def initial_steps(path: str, allow_pickle: bool = False) -> str:
    """ " (its N steps)" for the checkpoint a run started from, where it is still readable."""
    try:
        return f" (its {read_checkpoint(path, allow_pickle=allow_pickle).step} steps)"
    except CheckpointError:
        return ""


def training_command(config: Any, steps: int) -> str:
    """The `switchvla.train` command line of a run's saved config (`steps` it ran)."""
    datasets = dataset_list(config.dataset)
    dataset_argument = datasets[0] if len(datasets) == 1 else f"[{','.join(datasets)}]"
    command = (
        f"python -m switchvla.train scene={config.scene.name} policy={config.policy.name} "
        f"{shlex.quote('dataset=' + dataset_argument)} train={config.train.name} "
        f"train.steps={steps}"
    )
    command += "".join(
        f" {shlex.quote(item)}"
        for item in training_overrides(OmegaConf.to_container(config, resolve=True))
    )
    init_from = config.train.get("init_from")
    return command + (f" train.init_from={init_from}" if init_from else "")


def run_folder(path: str | Path) -> Path | None:
    """The folder holding a checkpoint's training config (a run or a shipped folder), if any."""
    try:
        file = resolve_checkpoint(path)
    except CheckpointError:
        return None
    folder = file.parent.parent if file.parent.name == CHECKPOINT_DIR else file.parent
    return folder if (folder / "config.yaml").is_file() else None


def reproduce_commands(run: Path, allow_pickle: bool = False) -> list[str]:
    """The training commands from scratch to `run`: a run started with `train.init_from`
    is preceded by the commands of the run it started from (which writes to that path)."""
    chain: list[str] = []
    seen: set[Path] = set()
    folder: Path | None = run
    writes_to: Path | None = None  # the folder the next command's init_from reads
    while folder is not None and folder.resolve() not in seen:
        seen.add(folder.resolve())
        config = OmegaConf.load(folder / "config.yaml")
        step = read_checkpoint(folder, allow_pickle=allow_pickle).step
        command = training_command(config, step)
        chain.insert(0, command + (f" train.run_dir={writes_to}" if writes_to else ""))
        init_from = config.train.get("init_from")
        folder = writes_to = run_folder(init_from) if init_from else None
    return chain


def robot_summary(folder: Path, checkpoint: PolicyCheckpoint) -> str:
    """The robot the policy acts for (its identity: loading it on another robot is refused)."""
    identity, where = trained_robot(resolve_checkpoint(folder), checkpoint)
    if identity is None:
        return "not recorded (a checkpoint from before robot identities; it loads on any robot)"
    mounts = "; ".join(
        f"{m.arm} at ({', '.join(f'{v:g}' for v in m.base_xyz)}) m" for m in identity.mounts
    )
    return (
        f"`{identity.name}` ({where}): {len(identity.joint_names)} commands, "
        f"gripper `{identity.gripper_joint}` in {identity.gripper_units}; {mounts}"
    )


def model_card(run: Path, dest_name: str, allow_pickle: bool = False) -> str:
    checkpoint = read_checkpoint(run / CHECKPOINT_DIR, allow_pickle=allow_pickle)
    config = OmegaConf.load(run / "config.yaml")
    train, policy = config.train, config.policy
    metrics = last_metrics(run / "metrics.csv")
    datasets = dataset_list(config.dataset)
    collections = [collection_settings(d) for d in datasets]
    model = checkpoint.model_config
    from switchvla.policies.families import build_model
    from switchvla.policies.switchvla.modeling_switchvla import count_parameters

    params = count_parameters(build_model(model, load_pretrained=False))
    variant = {
        "switchvla": "SwitchVLA: previous + current instruction and previous contact in; "
        "contact and behavior heads; trained with the forward/rollback/advance sampler",
        "vla_base_contact": "ablation: contact input and head, no behavior head",
        "vla_base": "the standard VLA baseline: current instruction only",
        "mt_act": "the MT-ACT baseline (ACT with language conditioning, as RoboAgent): current "
        "instruction only, forward samples",
        "diffusion": "the Diffusion Policy baseline (Chi et al.'s 1-D U-Net, language-"
        "conditioned): current instruction only, forward samples",
    }.get(str(policy.name), str(policy.name))
    if str(policy.name) == "vla_base":
        # A baseline given the switch samples is not the baseline its name promises.
        variant += (
            ", forward samples"
            if float(policy.p_cur) >= 1.0
            else f"; **trained with the forward/rollback/advance sampler (P_cur {policy.p_cur})**, "
            "unlike the paper's baseline"
        )

    def held(name: str) -> str:
        value = metrics.get(f"eval_{name}")
        return f"{value:.3f}" if isinstance(value, float) and value == value else "n/a"

    samples = int(metrics.get("samples_seen", checkpoint.step * int(train.batch_size)))
    schedule = (
        f"cosine to {train.lr_min} at step {train.steps}"
        if train.get("lr_schedule", "constant") == "cosine"
        else "constant"
    )
    hours = metrics.get("elapsed_s", 0.0) / 3600.0
    tasks = ", ".join(f"`{name}`" for name in checkpoint.tasks.names)
    extras = "".join(
        text
        for text, used in (
            (f"; {model.keypoint_channels} spatial-softmax keypoints a camera", model.keypoints),
            (
                f"; object-position loss {model.object_position_loss_weight}",
                model.object_position_loss_weight > 0,
            ),
        )
        if used
    )
    family = "" if model.family == "switchvla" else f"family `{model.family}`, "
    observed = (
        f"{', '.join(model.cameras)} at {model.image_size}x{model.image_size}{extras}"
        if model.observation == "rgb"
        else STATE_OBSERVATION
    )
    inference = ", ".join(f"{k} {v}" for k, v in checkpoint.inference.items())
    init_from = train.get("init_from")
    start = (
        f", initialised from `{init_from}`{initial_steps(init_from, allow_pickle)}"
        if init_from
        else ""
    )
    commands = "\n".join(f"    {line}" for line in reproduce_commands(run, allow_pickle))
    data = "; ".join(
        dataset_summary(d, c) for d, c in zip(datasets, collections, strict=True)
    ) or dataset_summary(None, Collection())
    collect = "`; `".join(
        collect_command(dataset_scene(d, checkpoint.scene), d, c)
        for d, c in zip(datasets, collections, strict=True)
    )
    uses = "\n".join(
        f"""
    python -m switchvla.run --scene {scene} --policy checkpoints/{dest_name}
    python -m switchvla.eval --scene {scene} --policy checkpoints/{dest_name} \\
        --suite pairwise --trials 1 --out outputs/eval/{dest_name}"""
        for scene in checkpoint.scenes or [checkpoint.scene]
    )
    return f"""# `{dest_name}` — {policy.name} on {checkpoint.scene}

{variant}.

| | |
|---|---|
| scene / tasks | {checkpoint.scene}: {tasks} |
| robot | {robot_summary(run / CHECKPOINT_DIR, checkpoint)} |
| model | {family}preset `{model.preset}`, {params:,} parameters, observation \
`{model.observation}` \
({observed}), K = {model.chunk_size}, language `{model.language}` |
| wrist cameras | {mount_summary(checkpoint.wrist_camera)} |
| top camera | {top_camera_summary(checkpoint.top_cameras, checkpoint.scenes)} |
| data | {data} |
| budget | {checkpoint.step} steps x batch {train.batch_size} = {samples:,} samples, \
lr {train.lr} (AdamW, {train.warmup_steps} warm-up steps, then {schedule}), EMA {train.ema_decay}, \
{train.threads} torch thread(s) on a 2-core CPU, {hours:.2f} h{start} |
| sampler | {sampler_summary(policy)} |
| held-out (last evaluation, step {int(metrics["step"])}) | action MSE (normalised) \
{held("action_mse")} (forward {held("action_mse_forward")}, rollback \
{held("action_mse_rollback")}, advance {held("action_mse_advance")}), contact accuracy \
{held("contact_acc")} (switch samples with c_pre flipped {held("contact_acc_switch_flipped")}), \
behavior accuracy {held("behavior_acc")} |
| inference | {inference} |

Curves: `metrics.csv`, `metrics.png`; the resolved training config: `config.yaml`.

Reproduce (the {"dataset" if len(datasets) <= 1 else "datasets"} first: `{collect}`):

{commands}

Use:
{uses}
"""


def ship(run: Path, dest: Path, allow_pickle: bool = False) -> Path:
    """Write DEST from RUN (see the module docstring); an old run's `policy.pt` is read only
    with `allow_pickle`."""
    source = run / CHECKPOINT_DIR
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: no policy checkpoint in run folder {run}")
    missing = [name for name in RUN_FILES if not (run / name).is_file()]
    if missing:
        raise FileNotFoundError(f"run folder {run} lacks {missing}")
    checkpoint = read_checkpoint(source, allow_pickle=allow_pickle)
    checkpoint.training = None
    card = model_card(run, dest.name, allow_pickle)
    dest.mkdir(parents=True, exist_ok=True)
    for name in RUN_FILES:
        with atomic_path(dest / name) as tmp:
            shutil.copyfile(run / name, tmp)
    save_checkpoint(dest, checkpoint)
    with atomic_path(dest / "MODEL_CARD.md") as tmp:
        Path(tmp).write_text(card)
    return dest


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m switchvla.training.ship",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run", type=Path, help="a training run folder")
    parser.add_argument("dest", type=Path, help="e.g. checkpoints/workstation1")
    parser.add_argument(
        "--allow-legacy-pickle",
        action="store_true",
        help="read a run's old checkpoints/policy.pt (torch.load with weights_only=True)",
    )
    args = parser.parse_args(argv)
    try:
        dest = ship(args.run, args.dest, args.allow_legacy_pickle)
    except (FileNotFoundError, ValueError) as error:
        raise ConfigError(str(error)) from error
    print(f"wrote {dest} ({', '.join(sorted(p.name for p in dest.iterdir()))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
