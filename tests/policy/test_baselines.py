"""The paper's baselines (MT-ACT, Diffusion Policy) as model families of the project: built from
the project's batches, they learn a fixed batch, round-trip through a checkpoint, run in the
run-time policy and train with the trainer; the shipped checkpoints still load as SwitchVLA."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from switchvla.config import load_config
from switchvla.policies import families
from switchvla.policies.checkpoint import PolicyCheckpoint, read_checkpoint, save_checkpoint
from switchvla.policies.diffusion.ddim import (
    clean_estimate,
    ddim_step,
    sampling_steps,
    squared_cosine_alpha_bars,
)
from switchvla.policies.diffusion.modeling_diffusion import DiffusionModel
from switchvla.policies.loading import build_model, camera_overrides, load_policy
from switchvla.policies.mt_act.modeling_mt_act import MTACTModel
from switchvla.policies.switchvla.configuration_switchvla import SwitchVLAConfig
from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
from switchvla.policies.switchvla.sampling import FORWARD
from switchvla.sim.observation import Observation
from switchvla.training.batches import TrainingData, to_model
from switchvla.training.trainer import compose_config, main, path_limits
from tests.policy.helpers import make_dataset
from tests.policy.test_train import command

ROOT = Path(__file__).resolve().parents[2]
BASELINES = ("mt_act", "diffusion")
MODELS = {"mt_act": MTACTModel, "diffusion": DiffusionModel}
OBJECTS = ["lemon", "plate"]  # the synthetic dataset's
INSTRUCTION = "pick up lemon place on plate"


@pytest.fixture(scope="module")
def app_config():
    return load_config(["scene=workstation1"])


@pytest.fixture(scope="module")
def data(dataset_dir, tmp_path_factory):
    """The project's training data for a state policy (the same for every family)."""
    config = families.make_config("mt_act", "tiny", object_names=OBJECTS)
    limits = path_limits(compose_config(["scene=workstation1"]))
    cache = tmp_path_factory.mktemp("cache")
    return TrainingData(dataset_dir, config, limits, p_cur=1.0, cache_dir=cache)


def tiny(family: str):
    return families.make_config(family, "tiny", object_names=OBJECTS)


def fixed_batch(data: TrainingData, size: int = 8):
    batch = data.sample_batch(np.random.default_rng(0), size)
    return to_model(batch, data.tokens())


def losses_at(model, inputs, targets, seed: int = 0) -> dict[str, torch.Tensor]:
    return model(inputs, targets, generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("family", BASELINES)
def test_a_project_batch_gives_losses_and_chunks_of_the_right_shape(family, data):
    config = tiny(family)
    torch.manual_seed(0)
    model = families.build_model(config)
    assert isinstance(model, MODELS[family]) and model.config.family == family
    inputs, targets = fixed_batch(data, 4)
    losses = losses_at(model, inputs, targets)
    assert {"action", "total"} <= set(losses)
    assert all(torch.isfinite(v) for v in losses.values())
    losses["total"].backward()
    assert all(p.grad is not None for n, p in model.named_parameters()), "unused weights"
    prediction = model.eval().sample(inputs, generator=torch.Generator().manual_seed(0))
    assert prediction.actions.shape == (4, config.chunk_size, config.action_dim)
    assert torch.isfinite(prediction.actions).all()
    assert prediction.contact_probability is None and prediction.behavior_probabilities is None
    assert model.predict_conditions(inputs) == (None, None)


def test_mt_act_loss_is_l1_plus_beta_kl_and_infers_at_z_zero(data):
    config = tiny("mt_act")
    assert config.kl_weight == 10.0  # ACT's beta
    torch.manual_seed(0)
    model = families.build_model(config).eval()
    inputs, targets = fixed_batch(data, 4)
    losses = losses_at(model, inputs, targets)
    torch.testing.assert_close(losses["total"], losses["action"] + 10.0 * losses["kl"])
    assert float(losses["kl"].detach()) >= 0.0
    zero = torch.zeros(4, config.latent_dim)
    torch.testing.assert_close(model.sample(inputs).actions, model.decode(inputs, zero))
    # The instruction conditions the chunk (tokens and FiLM): another one changes it.
    other = data.tokens().select([3, 3, 3, 3])
    changed = model.sample(replace(inputs, l_cur=other)).actions
    assert not torch.allclose(changed, model.sample(inputs).actions)


def test_ddim_schedule_is_squared_cosine_with_leading_steps():
    alpha_bars = squared_cosine_alpha_bars(100)
    assert alpha_bars.shape == (100,) and bool((alpha_bars[1:] < alpha_bars[:-1]).all())
    assert 0.99 < float(alpha_bars[0]) < 1.0 and float(alpha_bars[-1]) < 1e-3
    assert sampling_steps(100, 10) == [90, 80, 70, 60, 50, 40, 30, 20, 10, 0]
    assert sampling_steps(100, 100) == list(range(99, -1, -1))
    assert sampling_steps(100, 30) == list(range(87, -1, -3))
    assert sampling_steps(100, 10, "trailing") == [99, 89, 79, 69, 59, 49, 39, 29, 19, 9]
    with pytest.raises(ValueError, match="num_steps"):
        sampling_steps(100, 0)
    with pytest.raises(ValueError, match="spacing"):
        sampling_steps(100, 10, "uniform")


@pytest.mark.parametrize(
    "prediction_type, spacing", [("epsilon", "leading"), ("sample", "trailing")]
)
def test_ddim_given_the_exact_prediction_recovers_the_chunk(prediction_type, spacing):
    """The sampler's arithmetic: with the exact epsilon (or clean chunk) of a known chunk at
    every step, 10 DDIM steps from pure noise land on that chunk (inside the clip range)."""
    alpha_bars = squared_cosine_alpha_bars(100)
    g = torch.Generator().manual_seed(0)
    chunk = torch.randn(3, 8, 16, generator=g).clamp(-4.5, 4.5)
    x = torch.randn(3, 8, 16, generator=g)
    steps = sampling_steps(100, 10, spacing)
    for index, t in enumerate(steps):
        abar = float(alpha_bars[t])
        eps = (x - abar**0.5 * chunk) / (1.0 - abar) ** 0.5
        output = eps if prediction_type == "epsilon" else chunk
        x0 = clean_estimate(x, output, t, alpha_bars, prediction_type, 5)
        x = ddim_step(x, x0, t, steps[index + 1] if index + 1 < len(steps) else -1, alpha_bars)
    torch.testing.assert_close(x, chunk, atol=1e-5, rtol=0)


@pytest.mark.parametrize("family", BASELINES)
def test_a_few_steps_reduce_the_loss_on_a_fixed_batch(family, data):
    """The same batch, noise and diffusion steps / posterior draws each step: the objective is
    fixed, so training must lower it well below where it started."""
    torch.manual_seed(0)
    model = families.build_model(tiny(family))
    inputs, targets = fixed_batch(data)
    optimizer = torch.optim.AdamW(model.parameters(), lr=3e-3)

    def loss() -> float:
        model.eval()  # no dropout: the number depends on the weights only
        with torch.no_grad():
            return float(losses_at(model, inputs, targets)["action"])

    def chunk_error() -> float:
        prediction = model.eval().sample(inputs, generator=torch.Generator().manual_seed(1))
        return float((prediction.actions - targets.actions).pow(2).mean())

    before, error_before = loss(), chunk_error()
    for _ in range(40):
        model.train()
        total = losses_at(model, inputs, targets)["total"]
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
    after = loss()
    assert after < 0.6 * before, (before, after)
    if family == "mt_act":  # one deterministic pass: the sampled chunk itself fits the batch
        assert chunk_error() < 0.5 * error_before, (error_before, chunk_error())


def checkpoint_of(model, data: TrainingData, app_config) -> PolicyCheckpoint:
    return PolicyCheckpoint(
        model.config,
        model.state_dict(),
        data.stats,
        data.tasks,
        {n: app_config.robot.home_command.tolist() for n in data.tasks.names},
        scene="workstation1",
        step=3,
        inference={"replan_every": 2, "ensemble_horizon": 4, "settle_steps": 4},
    )


@pytest.mark.parametrize("family", BASELINES)
def test_a_checkpoint_round_trip_gives_the_same_chunks(family, data, app_config, tmp_path):
    torch.manual_seed(0)
    model = families.build_model(tiny(family)).eval()
    file = save_checkpoint(tmp_path, checkpoint_of(model, data, app_config))
    assert json.loads(file.read_text())["model_config"]["family"] == family
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json", "model.safetensors"]
    loaded = read_checkpoint(tmp_path)
    assert type(loaded.model_config) is type(model.config)
    assert loaded.model_config.to_dict() == model.config.to_dict()
    again = build_model(loaded, file)
    assert isinstance(again, MODELS[family])
    inputs, _ = fixed_batch(data, 3)
    a = model.sample(inputs, generator=torch.Generator().manual_seed(5)).actions
    b = again.sample(inputs, generator=torch.Generator().manual_seed(5)).actions
    torch.testing.assert_close(a, b, rtol=0, atol=0)


def observation(app_config, step: int = 0) -> Observation:
    rng = np.random.default_rng(step)
    poses = {n: np.r_[rng.normal(0.5, 0.1, 3), 1.0, 0.0, 0.0, 0.0] for n in OBJECTS}
    return Observation(
        step=step,
        time_s=step / 15.0,
        images={},
        joint_positions=app_config.robot.home_command.copy(),
        object_poses=poses,
        articulations={},
        gripper_contacts={},
    )


@pytest.mark.parametrize("family", BASELINES)
def test_the_run_time_policy_steps_each_family(family, data, app_config, tmp_path):
    torch.manual_seed(0)
    model = families.build_model(tiny(family)).eval()
    save_checkpoint(tmp_path, checkpoint_of(model, data, app_config))
    composed = load_policy(tmp_path, app_config, device="cpu")
    policy = composed.policy
    assert isinstance(policy.model, MODELS[family])
    first, second = data.tasks.instructions[:2]
    for step in range(6):
        instruction = first if step < 3 else second
        out = composed.step(observation(app_config, step), instruction)
        assert out.action.shape == (app_config.robot.command_dim,)
        assert np.all(np.isfinite(out.action))
        assert out.behavior == FORWARD and out.contact_probability == 0.0
        assert policy.l_cur == instruction
    # The network sees the current instruction only, as vla_base: no l_pre, no contact.
    inputs = policy.observation_inputs(observation(app_config))
    assert inputs.l_pre is None and inputs.c_pre is None and policy.c_pre == 0.0


@pytest.mark.parametrize("family", BASELINES)
def test_the_trainer_trains_each_family_into_a_loadable_checkpoint(
    family, dataset_dir, tmp_path, app_config
):
    from switchvla.training.ship import model_card

    run = tmp_path / family
    args = command(dataset_dir, run, 2, f"policy={family}", "policy.observation=state")
    assert main(args) == 0
    checkpoint = read_checkpoint(run)
    assert checkpoint.model_config.family == family
    assert checkpoint.model_config.object_names == OBJECTS
    assert not checkpoint.model_config.use_contact and not checkpoint.model_config.use_behavior
    header = (run / "metrics.csv").read_text().splitlines()[0].split(",")
    assert "eval_action_mse" in header and "eval_contact_acc" not in header
    composed = load_policy(run, app_config, device="cpu")
    assert isinstance(composed.policy.model, MODELS[family])
    assert composed.step(observation(app_config), INSTRUCTION).action.shape == (16,)
    card = model_card(run, f"workstation1-{family}")
    assert f"family `{family}`" in card and "forward samples only" in card
    # The recipe's continuation: trained on from the run's weights with a cosine decay.
    more = tmp_path / "continuation"
    extra = ("train.lr_schedule=cosine", "train.lr_min=1e-05", f"train.init_from={run}")
    assert (
        main(command(dataset_dir, more, 2, f"policy={family}", "policy.observation=state", *extra))
        == 0
    )
    assert read_checkpoint(more).model_config.to_dict() == checkpoint.model_config.to_dict()


def test_a_baseline_given_switch_inputs_or_images_is_refused(dataset_dir, tmp_path, capsys):
    base = command(dataset_dir, tmp_path / "bad", 2, "policy=mt_act")
    assert main([*base, "policy.observation=state", "policy.use_contact=true"]) == 2
    assert "policy.family=mt_act sees only the current instruction" in capsys.readouterr().err
    assert main([*base, "policy.observation=state", "policy.p_cur=0.7"]) == 2
    assert "policy.p_cur=1.0" in capsys.readouterr().err
    assert main([*base, "policy.observation=rgb"]) == 2
    assert "reads the state observation only" in capsys.readouterr().err
    assert main([*base, "policy.observation=state", "policy.family=act"]) == 2
    assert "unknown model family 'act'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()  # refused before the run folder is made


def test_family_names_and_fields_are_checked():
    with pytest.raises(ValueError, match=r"unknown model family 'bogus'; valid: \['switchvla'"):
        families.family("bogus")
    raw = tiny("diffusion").to_dict()
    with pytest.raises(ValueError, match=r"unknown fields \['colour'\]"):
        families.config_from_dict({**raw, "colour": 1})
    with pytest.raises(ValueError, match="family 'diffusion', expected 'switchvla'"):
        SwitchVLAConfig.from_dict(raw)
    with pytest.raises(ValueError, match="does not divide every down_dims"):
        families.make_config("diffusion", "tiny", object_names=OBJECTS, down_dims=[16, 30])


@pytest.mark.parametrize("name", ["workstation1", "workstation2"])
def test_a_shipped_checkpoint_still_loads_as_switchvla(name, app_config):
    folder = ROOT / "checkpoints" / name
    stored = json.loads((folder / "config.json").read_text())["model_config"]
    assert "family" not in stored  # written before families: SwitchVLA by default
    checkpoint = read_checkpoint(folder)
    assert type(checkpoint.model_config) is SwitchVLAConfig
    assert checkpoint.model_config.to_dict() == {"family": "switchvla", **stored}
    model = build_model(checkpoint, folder / "config.json")
    assert type(model) is SwitchVLAModel
    for key, value in model.state_dict().items():
        assert torch.equal(value, checkpoint.weights[key]), key


@pytest.mark.parametrize("family", BASELINES)
def test_a_baseline_with_the_shipped_pose_estimator_reads_the_cameras(family, tmp_path):
    """The recipe's last stages on a 2-step run: ship, attach the shipped checkpoint's pose
    estimator; the loaded policy then takes the object poses off the camera images, as the
    shipped policies do (the simulator's poses never reach it)."""
    from switchvla.training.estimator_card import attach
    from switchvla.training.ship import ship

    # The shipped estimator saw the scene's own top camera: a dataset that records none.
    dataset = make_dataset(tmp_path / "data", episodes_per_task=1, top_camera=None)
    run = tmp_path / "run"
    assert main(command(dataset, run, 2, f"policy={family}", "policy.observation=state")) == 0
    ship(run, tmp_path / "state-checkpoint")
    estimator = ROOT / "checkpoints" / "workstation1" / "pose_estimator.safetensors"
    dest = attach(estimator, tmp_path / "state-checkpoint", tmp_path / "camera")
    config = load_config(["scene=workstation1", *camera_overrides(dest, scene="workstation1")])
    composed = load_policy(dest, config, device="cpu")
    assert isinstance(composed.policy.model, MODELS[family])
    assert composed.additions[0].name == "pose_estimate"
    rng = np.random.default_rng(0)
    seen = replace(
        observation(config),
        images={c: rng.integers(0, 256, (96, 96, 3), dtype=np.uint8) for c in config.sim.cameras},
        object_poses={},  # nothing but the cameras
    )
    out = composed.step(seen, INSTRUCTION)
    assert out.action.shape == (16,) and np.all(np.isfinite(out.action))
    assert set(out.info["estimated_poses"]) >= set(OBJECTS)


def test_a_diffusion_config_from_before_prediction_types_reads_as_epsilon():
    """The first diffusion checkpoints predicted epsilon and their config.json has no
    `prediction_type`: they must keep sampling as they were trained, the presets predict
    the clean chunk."""
    preset = tiny("diffusion")
    assert (preset.prediction_type, preset.timestep_spacing) == ("sample", "trailing")
    old = preset.to_dict()
    del old["prediction_type"], old["timestep_spacing"]
    config = families.config_from_dict(old)
    assert (config.prediction_type, config.timestep_spacing) == ("epsilon", "leading")
    with pytest.raises(ValueError, match="prediction_type"):
        preset.with_overrides(prediction_type="velocity")


def test_the_diffusion_probe_measures_every_stage_on_a_batch(data):
    from switchvla.training.diffusion_probe import ONE_STEP_TIMES, SAMPLING_STEPS, probe

    torch.manual_seed(0)
    model = families.build_model(tiny("diffusion")).eval()
    inputs, targets = fixed_batch(data)
    figures = probe(model, inputs, targets)
    assert set(figures["sampled"]) == {str(n) for n in SAMPLING_STEPS}
    assert set(figures["one_step"]) == {str(t) for t in ONE_STEP_TIMES}
    values = [*figures["sampled"].values(), figures["chain_from_target"]]
    values += [v for row in figures["one_step"].values() for v in row.values()]
    assert all(np.isfinite(values)) and figures["samples"] == 8
