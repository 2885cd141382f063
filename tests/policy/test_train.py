"""The training job: outputs, resume from the last checkpoint, and a two-process DDP run."""

from __future__ import annotations

import csv
import itertools
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from switchvla.config import compose_config
from switchvla.data.lerobot_reader import DatasetReader
from switchvla.policies.checkpoint import read_checkpoint, read_resume
from switchvla.training.trainer import TrainSettings, learning_rate, main, prepare_overrides
from tests.policy.helpers import TOP_CAMERA, WRIST_CAMERA

ROOT = Path(__file__).resolve().parents[2]


def command(dataset: Path, run_dir: Path, steps: int, *extra: str) -> list[str]:
    """A tiny training run; the camera (rgb) observation unless `extra` names another."""
    observation = (
        [] if any("policy.observation=" in e for e in extra) else ["policy.observation=rgb"]
    )
    return [
        "scene=workstation1",
        "policy=switchvla",
        f"dataset={dataset}",
        "policy.model=tiny",
        "train=cpu",
        f"train.steps={steps}",
        "train.batch_size=4",
        "train.eval_every=2",
        "train.checkpoint_every=2",
        "train.eval_samples=8",
        "train.threads=1",
        f"train.run_dir={run_dir}",
        *observation,
        *extra,
    ]


def test_overrides_add_the_policy_and_train_groups():
    assert prepare_overrides(["dataset=/d", "scene=workstation1"]) == [
        "+dataset=/d",
        "scene=workstation1",
        "+policy=switchvla",
        "+train=default",
    ]
    assert prepare_overrides(["policy=vla_base", "train=cpu", "policy=switchvla"]) == [
        "+policy=switchvla",
        "+train=cpu",
    ]


def settings(**changes) -> TrainSettings:
    """A complete train config without the schedule keys, as runs before them wrote it."""
    base = dict(
        name="t",
        steps=100,
        batch_size=4,
        lr=1e-3,
        weight_decay=0.0,
        betas=[0.9, 0.95],
        warmup_steps=5,
        grad_clip=1.0,
        ema_decay=0.99,
        bf16=False,
        device="cpu",
        threads=1,
        seed=0,
        holdout_fraction=0.2,
        split_seed=0,
        eval_every=10,
        eval_samples=8,
        checkpoint_every=10,
        run_dir=None,
    )
    return TrainSettings.from_dict({**base, **changes})


def test_constant_lr_warms_up_then_holds():
    constant = settings()  # configs without the schedule keys (older runs) stay constant
    assert learning_rate(constant, 0) == pytest.approx(2e-4)
    assert [learning_rate(constant, s) for s in (4, 50, 99, 500)] == [1e-3] * 4


def test_cosine_lr_falls_from_lr_to_lr_min_at_the_last_step():
    cosine = settings(steps=105, lr_schedule="cosine", lr_min=1e-5)
    rates = [learning_rate(cosine, s) for s in range(106)]
    assert rates[0] == pytest.approx(2e-4) and rates[5] == pytest.approx(1e-3)
    assert all(a > b for a, b in itertools.pairwise(rates[5:]))
    assert rates[105] == pytest.approx(1e-5)
    assert rates[55] == pytest.approx(1e-5 + 0.5 * (1e-3 - 1e-5), rel=1e-6)


def test_bad_schedule_names_the_field_and_the_valid_values():
    with pytest.raises(
        ValueError, match=r"train.lr_schedule 'linear'; valid: \['constant', 'cosine'\]"
    ):
        settings(lr_schedule="linear")
    with pytest.raises(ValueError, match=r"train\.lr_min"):
        settings(lr_schedule="cosine", lr_min=1.0)


def test_run_writes_its_outputs_and_resumes_exactly(dataset_dir, tmp_path, capsys):
    resumed, straight = tmp_path / "resumed", tmp_path / "straight"
    main(command(dataset_dir, resumed, 4))
    for name in (
        "config.yaml",
        "metrics.csv",
        "metrics.png",
        "checkpoints/last.pt",
        "checkpoints/config.json",
        "checkpoints/model.safetensors",
    ):
        assert (resumed / name).is_file(), name
    assert read_resume(resumed / "checkpoints" / "last.pt").step == 4
    assert read_checkpoint(resumed).step == 4
    main(command(dataset_dir, resumed, 6))  # the rerun continues at step 4
    main(command(dataset_dir, straight, 6))
    a = read_resume(resumed / "checkpoints" / "last.pt")
    b = read_resume(straight / "checkpoints" / "last.pt")
    assert a.step == b.step == 6
    for name, value in b.weights.items():
        torch.testing.assert_close(a.weights[name], value, msg=name)
    with open(resumed / "metrics.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["step"]) for r in rows] == [2.0, 4.0, 6.0]
    assert {
        "eval_action_mse",
        "eval_contact_acc",
        "eval_behavior_acc",
        "eval_contact_acc_switch_flipped",
    } <= set(rows[0])
    capsys.readouterr()
    assert main(command(dataset_dir, resumed, 8, "policy=vla_base_contact")) == 2
    assert "other ['policy']" in capsys.readouterr().err


def test_init_from_starts_at_a_checkpoints_weights(dataset_dir, tmp_path, capsys):
    from switchvla.training.ship import model_card

    first, longer = tmp_path / "first", tmp_path / "longer"
    main(command(dataset_dir, first, 2))
    source = read_checkpoint(first)
    # an absolute-action run records no absolute dims: its config equals that of checkpoints
    # saved before `relative_actions` existed, so those still start runs
    assert not source.model_config.relative_actions
    assert source.model_config.absolute_action_dims == []
    # lr 0: the new run's steps leave the loaded weights exactly as they were
    main(command(dataset_dir, longer, 2, f"train.init_from={first}", "train.lr=0.0"))
    started = read_resume(longer / "checkpoints" / "last.pt")
    assert started.step == 2
    for name, value in source.weights.items():
        torch.testing.assert_close(started.weights[name], value, msg=name)
    card = model_card(longer, "longer")
    assert f"initialised from `{first}` (its 2 steps)" in card
    assert f"train.init_from={first}" in card
    # the card reproduces from scratch: the first run's command, writing where the second reads
    commands = [line.strip() for line in card.splitlines() if "switchvla.train" in line]
    assert len(commands) == 2
    assert f"train.run_dir={first}" in commands[0] and "train.init_from" not in commands[0]
    assert f"train.init_from={first}" in commands[1] and "train.lr=0.0" in commands[1]
    capsys.readouterr()
    other = command(
        dataset_dir, tmp_path / "other", 2, "policy=vla_base", f"train.init_from={first}"
    )
    assert main(other) == 2
    assert re.search(r"init_from.*use_behavior", capsys.readouterr().err)
    assert (
        main(command(dataset_dir, tmp_path / "none", 2, f"train.init_from={tmp_path / 'x'}")) == 2
    )
    assert re.search(r"init_from.*no such checkpoint", capsys.readouterr().err)


def test_object_position_loss_trains_and_is_evaluated(dataset_dir, tmp_path):
    run = tmp_path / "aux"
    main(command(dataset_dir, run, 2, "policy.loss_weights.object_position=0.1"))
    checkpoint = read_checkpoint(run)
    assert checkpoint.model_config.object_position_loss_weight == 0.1
    assert checkpoint.model_config.object_names == ["lemon", "plate"]
    assert checkpoint.stats["object_xy"].mean.shape == (4,)
    with open(run / "metrics.csv") as handle:
        row = list(csv.DictReader(handle))[-1]
    assert 0.0 < float(row["eval_object_xy_mse"]) < 100.0
    assert float(row["train_object_position"]) > 0.0
    from switchvla.training.ship import model_card

    card = model_card(run, "aux")
    assert "; object-position loss 0.1)" in card
    # The card's command replays the run's config: every override it was trained with.
    (line,) = [ln.strip() for ln in card.splitlines() if "-m switchvla.train" in ln]
    replayed = compose_config(prepare_overrides(shlex.split(line)[3:]))
    saved = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"), resolve=True)
    assert "policy.loss_weights.object_position=0.1" in line and "train.eval_every=2" in line
    replayed["train"]["run_dir"] = saved["train"]["run_dir"]
    assert replayed == saved


@pytest.mark.parametrize("policy", ["vla_base", "vla_base_contact"])
def test_table5_variants_train(dataset_dir, tmp_path, policy):
    main(command(dataset_dir, tmp_path / policy, 2, f"policy={policy}"))
    checkpoint = read_checkpoint(tmp_path / policy)
    assert checkpoint.model_config.use_behavior is False
    assert checkpoint.model_config.use_contact is (policy == "vla_base_contact")


def test_a_baseline_given_the_switch_samples_says_so_on_its_card(dataset_dir, tmp_path):
    """vla_base is forward samples only; with `policy.p_cur` < 1 it is another model."""
    from switchvla.training.ship import ship

    run = tmp_path / "run"
    main(command(dataset_dir, run, 1, "policy=vla_base", "policy.p_cur=0.7"))
    summary = (ship(run, tmp_path / "ship") / "MODEL_CARD.md").read_text().split("\n")[2]
    assert summary.startswith("the standard VLA baseline: current instruction only;")
    assert "trained with the forward/rollback/advance sampler (P_cur 0.7)" in summary


def test_state_observation_trains_on_object_poses(dataset_dir, tmp_path):
    main(command(dataset_dir, tmp_path / "state", 2, "policy.observation=state"))
    checkpoint = read_checkpoint(tmp_path / "state")
    assert checkpoint.model_config.object_names == ["lemon", "plate"]
    assert checkpoint.stats["object_poses"].mean.shape == (14,)
    assert not (tmp_path / "state" / "cache").exists()  # no frames decoded


def test_two_process_ddp(dataset_dir, tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc_per_node",
            "2",
            "-m",
            "switchvla.train",
            *command(dataset_dir, tmp_path / "ddp", 3),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "global batch 8" in result.stderr
    checkpoint = read_checkpoint(tmp_path / "ddp")
    assert checkpoint.step == 3


def test_ship_copies_the_run_and_writes_a_model_card(dataset_dir, tmp_path):
    from switchvla.training.ship import ship

    run = tmp_path / "run"
    main(command(dataset_dir, run, 2, "train.lr_schedule=cosine", "train.lr_min=1e-5"))
    dest = ship(run, tmp_path / "checkpoints" / "demo")
    assert sorted(p.name for p in dest.iterdir()) == [
        "MODEL_CARD.md",
        "config.json",
        "config.yaml",
        "metrics.csv",
        "metrics.png",
        "model.safetensors",
    ]
    shipped = read_checkpoint(dest / "model.safetensors")
    assert shipped.step == 2
    assert shipped.wrist_camera == DatasetReader(dataset_dir).spec.wrist_camera == WRIST_CAMERA
    card = (dest / "MODEL_CARD.md").read_text()
    assert "| wrist cameras | on `panda_hand` at xyz (0.06, 0, 0.03) m, rpy (-2.7053" in card
    assert shipped.top_cameras == {"workstation1": TOP_CAMERA}
    assert "| top camera | workstation1: at (0.4, 0, 1.35) m looking at (0.62, 0, 0)" in card
    assert "scene.top_camera.xyz=[0.4,0.0,1.35]" in card  # the collect command
    assert "scene.top_camera.fovy=42.0" in card
    assert "robot.wrist_camera.rpy=[-2.7053,0.0,-1.5707963]" in card  # the collect command
    assert "2 steps x batch 4 = 8 samples" in card
    assert "then cosine to 1e-05 at step 2" in card
    assert "behavior accuracy" in card and "policy=switchvla" in card
    # the synthetic data records no robot; its command names are the Panda pair's
    assert "| robot | `dual_panda` (in the checkpoint): 16 commands, gripper " in card
    with pytest.raises(FileNotFoundError, match="no policy checkpoint"):
        ship(tmp_path / "nothing", tmp_path / "x")


def test_eval_renders_the_wrist_views_the_checkpoint_was_trained_on(dataset_dir, tmp_path):
    """The synthetic data records a tilted mount; the eval of its checkpoint renders that one,
    not the config's default, unless a field is overridden on the command line."""
    import json

    run = tmp_path / "run"
    main(command(dataset_dir, run, 2))
    scenario = tmp_path / "lemon.yaml"
    scenario.write_text("name: lemon\ntasks: [lemon_to_plate]\nswitches: []\nseed: 3\n")

    def evaluate(out: str, *extra: str) -> dict:  # the CLI, in a process of its own
        result = subprocess.run(
            [sys.executable, "-m", "switchvla.eval", "--scene", "workstation1", "--policy",
             str(run), "--scenario", str(scenario), "--trials", "1", "--out",
             str(tmp_path / out), "--json", "criteria.stage_timeout_s=0.5", *extra],
            capture_output=True, text=True, timeout=300, check=False,
        )  # fmt: skip
        # A 2-step policy given 0.5 s per stage fails its trial: exit 1 is that verdict.
        assert result.returncode == 1, result.stderr
        return json.loads(result.stdout)

    # rpy from the checkpoint (not the config's default), fovy from the command line.
    rendered = evaluate("mine", "robot.wrist_camera.fovy=60.0")
    assert rendered["wrist_camera"] == {**WRIST_CAMERA, "fovy": 60.0}
    assert rendered["top_camera"] == TOP_CAMERA  # the recorded scene view


def test_one_policy_trains_on_both_workstations(dataset_dir, tmp_path):
    from switchvla.config import load_config
    from switchvla.policies.loading import check_compatible
    from switchvla.training.ship import model_card
    from tests.policy.helpers import TASKS, TASKS_WS2, make_dataset

    ws2 = make_dataset(tmp_path / "ws2", scene="workstation2", tasks=TASKS_WS2)
    run = tmp_path / "both"
    main(command(f"[{dataset_dir},{ws2}]", run, 2))
    checkpoint = read_checkpoint(run)
    names = [t[0] for t in TASKS] + [t[0] for t in TASKS_WS2]
    assert checkpoint.scene == "workstation1+workstation2"
    assert checkpoint.scenes == ["workstation1", "workstation2"]
    assert checkpoint.tasks.names == names and sorted(checkpoint.home_poses) == sorted(names)
    for scene in checkpoint.scenes:  # serves each scene it was trained on
        check_compatible(checkpoint, load_config([f"scene={scene}"]), run)
    card = model_card(run, "both")
    assert f"dataset=[{dataset_dir},{ws2}]" in card and "the datasets first" in card
    assert "--scene workstation1 --policy checkpoints/both" in card
    assert "--scene workstation2 --policy checkpoints/both" in card


def test_a_scene_the_data_does_not_hold_is_refused(dataset_dir, tmp_path, capsys):
    argv = command(dataset_dir, tmp_path / "run", 2)
    argv[0] = "scene=workstation2"
    assert main(argv) == 2
    assert re.search(r"scene=workstation2 but dataset .* holds scenes", capsys.readouterr().err)
    assert not (tmp_path / "run").exists()


def test_relative_actions_train_on_offsets_from_the_state(dataset_dir, tmp_path):
    """`policy.relative_actions=true`: the arm targets of every sample are the absolute chunk
    less the state at its frame (the grippers stay absolute), with stats fitted on them; the
    checkpoint says so, so that run time adds the state back."""
    from switchvla.config import load_config
    from switchvla.policies.switchvla.configuration_switchvla import make_config
    from switchvla.training.batches import TrainingData
    from switchvla.training.trainer import path_limits

    run = tmp_path / "relative"
    main(command(dataset_dir, run, 2, "policy.relative_actions=true"))
    model = read_checkpoint(run).model_config
    assert model.relative_actions and model.absolute_action_dims == [14, 15]
    limits = path_limits(compose_config(["scene=workstation1"]))
    grippers = load_config(["scene=workstation1"]).robot.gripper_indices

    def data(relative: bool) -> TrainingData:
        config = make_config(
            "tiny", observation="state", object_names=["lemon", "plate"],
            relative_actions=relative, absolute_action_dims=grippers,
        )  # fmt: skip
        return TrainingData(dataset_dir, config, limits, p_cur=0.5, cache_dir=tmp_path / "c")

    absolute, relative = data(False), data(True)
    frames = absolute.train_frames[::7]
    a = absolute.batch_at(np.random.default_rng(3), frames)
    r = relative.batch_at(np.random.default_rng(3), frames)
    np.testing.assert_array_equal(a.behavior, r.behavior)
    chunks = absolute.stats["action"].denormalize(a.actions)
    offsets = relative.stats["action"].denormalize(r.actions)
    state = absolute.arrays.state[frames][:, None, :]
    np.testing.assert_allclose(offsets[..., :14], chunks[..., :14] - state[..., :14], atol=1e-5)
    np.testing.assert_allclose(offsets[..., 14:], chunks[..., 14:], atol=1e-5)
    # The stats are the offsets' own: forward samples at every training frame come out
    # normalised to zero mean and unit spread on the arm entries.
    relative.sampler.p_cur = 1.0
    forward = relative.batch_at(np.random.default_rng(0), relative.train_frames).actions
    arm = forward[..., :14].reshape(-1, 14)
    np.testing.assert_allclose(arm.mean(axis=0), 0.0, atol=1e-4)
    np.testing.assert_allclose(arm.std(axis=0), 1.0, rtol=1e-3)
