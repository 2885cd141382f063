"""The network on the tiny preset: losses and gradients, variants, the block-causal expert, and
the `from_pretrained` path on a tiny random Florence-2 saved to a temp folder."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from switchvla.policies.common.language import InstructionEncoder
from switchvla.policies.switchvla.configuration_switchvla import make_config
from switchvla.policies.switchvla.modeling_switchvla import ModelInputs, SwitchVLAModel, Targets

B = 3


def inputs_for(config, encoder, seed: int = 0) -> tuple[ModelInputs, Targets]:
    g = torch.Generator().manual_seed(seed)
    tokens = encoder(["pick up lemon place on plate", "slide open upper cabinet"] * 2)
    size = config.image_size
    inputs = ModelInputs(
        state=torch.randn(B, 16, generator=g),
        l_cur=tokens.select([0, 1, 0]),
        l_pre=tokens.select([1, 1, 0]),
        c_pre=torch.tensor([0.0, 1.0, 1.0]),
        images=torch.randint(0, 256, (B, len(config.cameras), size, size, 3), generator=g).to(
            torch.uint8
        ),
        object_poses=torch.randn(B, 7 * len(config.object_names), generator=g)
        if config.observation == "state"
        else None,
    )
    targets = Targets(
        actions=torch.randn(B, config.chunk_size, 16, generator=g),
        contact=torch.tensor([0.0, 1.0, 1.0]),
        behavior=torch.tensor([0, 1, 2]),
    )
    return inputs, targets


def test_forward_backward_gives_finite_losses_and_gradients(tiny_config, encoder):
    torch.manual_seed(0)
    model = SwitchVLAModel(tiny_config)
    inputs, targets = inputs_for(tiny_config, encoder)
    losses = model(inputs, targets, generator=torch.Generator().manual_seed(0))
    assert set(losses) == {"action", "contact", "behavior", "total"}
    expected = losses["action"] + 1e-2 * losses["contact"] + 1e-4 * losses["behavior"]
    torch.testing.assert_close(losses["total"], expected)
    losses["total"].backward()
    trainable = [(n, p) for n, p in model.named_parameters() if p.requires_grad]
    without = [n for n, p in trainable if p.grad is None]
    assert not without, f"parameters without gradient: {without}"
    assert all(torch.isfinite(p.grad).all() for _, p in trainable)


def test_keypoint_tokens_join_each_cameras_tokens_and_learn(tiny_config, encoder):
    config = tiny_config.with_overrides(keypoint_channels=4)
    assert config.observation_tokens == tiny_config.observation_tokens + len(config.cameras)
    torch.manual_seed(0)
    model = SwitchVLAModel(config)
    inputs, targets = inputs_for(config, encoder)
    tokens, keypoints = model.observation_tokens(inputs)
    assert tokens.shape[1] == config.observation_tokens
    assert keypoints.shape == (B, config.keypoint_features) == (B, len(config.cameras) * 8)
    losses = model(inputs, targets, generator=torch.Generator().manual_seed(0))
    losses["total"].backward()
    grads = [p.grad for p in model.keypoint_encoder.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert any(g.abs().sum() > 0 for g in grads)
    # the keypoints also reach the expert's proprio token directly, not only via the encoder
    assert model.keypoint_state_proj.weight.grad.abs().sum() > 0
    with torch.no_grad():
        encoded = model.encode(inputs)
        prefix = model.prefix_embeddings(encoded, inputs.state)
        encoded.keypoints = encoded.keypoints + 0.5
        moved = model.prefix_embeddings(encoded, inputs.state)
    torch.testing.assert_close(moved[:, :-1], prefix[:, :-1])
    assert not torch.allclose(moved[:, -1], prefix[:, -1])
    with pytest.raises(ValueError, match="keypoint_channels"):
        tiny_config.with_overrides(keypoint_channels=-1)


def test_spatial_softmax_finds_a_bright_spot():
    from switchvla.policies.common.keypoints import SpatialSoftmax

    maps = torch.zeros(1, 1, 9, 9)
    maps[0, 0, 2, 6] = 50.0  # row 2 (y), column 6 (x)
    x, y = SpatialSoftmax()(maps)[0]
    assert x == pytest.approx(0.5, abs=1e-3) and y == pytest.approx(-0.5, abs=1e-3)


def test_object_position_loss_trains_the_images_to_say_where_objects_are(tiny_config, encoder):
    """The auxiliary head adds its weighted MSE to the total, its gradient reaches the vision
    tower, and inference outputs keep their layout (contact and behavior unchanged)."""
    config = tiny_config.with_overrides(
        object_names=["lemon", "plate"], object_position_loss_weight=0.5
    )
    torch.manual_seed(0)
    model = SwitchVLAModel(config)
    inputs, targets = inputs_for(config, encoder)
    targets.object_xy = torch.randn(B, 4)
    losses = model(inputs, targets, generator=torch.Generator().manual_seed(0))
    expected = (
        losses["action"]
        + 1e-2 * losses["contact"]
        + 1e-4 * losses["behavior"]
        + 0.5 * losses["object_position"]
    )
    torch.testing.assert_close(losses["total"], expected)
    model.zero_grad()
    losses["object_position"].backward()
    vision = [p.grad for p in model.vision_tower.parameters() if p.requires_grad]
    assert any(g is not None and g.abs().sum() > 0 for g in vision)
    prediction = model.sample(inputs, generator=torch.Generator().manual_seed(0))
    assert prediction.behavior_probabilities.shape == (B, 3)
    assert prediction.contact_probability.shape == (B,)
    targets.object_xy = None
    with pytest.raises(ValueError, match="object_xy"):
        model(inputs, targets)
    with pytest.raises(ValueError, match=r"object_names.*object-position loss"):
        tiny_config.with_overrides(object_position_loss_weight=0.5)


def test_object_position_head_reads_the_keypoints_where_the_model_has_them(tiny_config, encoder):
    """With keypoints the auxiliary head supervises the keypoint encoder directly (keypoints
    and joints in), so its gradient does not have to pass the encoder and the expert."""
    config = tiny_config.with_overrides(
        object_names=["lemon", "plate"], object_position_loss_weight=0.5, keypoint_channels=4
    )
    torch.manual_seed(0)
    model = SwitchVLAModel(config)
    assert model.object_head[0].in_features == config.keypoint_features + config.state_dim
    inputs, targets = inputs_for(config, encoder)
    targets.object_xy = torch.randn(B, 4)
    losses = model(inputs, targets, generator=torch.Generator().manual_seed(0))
    model.zero_grad()
    losses["object_position"].backward()
    keypoint = [p.grad for p in model.keypoint_encoder.parameters()]
    assert all(g is not None and g.abs().sum() > 0 for g in keypoint)
    expert = [p.grad for p in model.language_model.decoder.parameters()]
    assert all(g is None or g.abs().sum() == 0 for g in expert)


@pytest.mark.parametrize(
    ("flags", "heads"),
    [
        ({"use_previous_instruction": False, "use_contact": False, "use_behavior": False}, set()),
        ({"use_behavior": False}, {"contact"}),
    ],
)
def test_table5_variants(encoder, flags, heads):
    config = make_config("tiny", **flags)
    model = SwitchVLAModel(config)
    inputs, targets = inputs_for(config, encoder)
    losses = model(inputs, targets)
    assert set(losses) == {"action", "total"} | heads
    prediction = model.sample(inputs)
    assert prediction.actions.shape == (B, config.chunk_size, 16)
    assert (prediction.contact_probability is None) == ("contact" not in heads)
    assert prediction.behavior_probabilities is None


def test_state_observation_uses_object_poses(encoder):
    config = make_config("tiny", observation="state", object_names=["lemon", "plate"])
    model = SwitchVLAModel(config)
    assert model.vision_tower is None
    inputs, targets = inputs_for(config, encoder)
    inputs.images = None
    assert torch.isfinite(model(inputs, targets)["total"])


def test_condition_heads_do_not_see_the_noisy_actions(tiny_config, encoder):
    """Block-causal expert: contact/behavior are the same for any noise and flow time."""
    model = SwitchVLAModel(tiny_config).eval()
    inputs, _ = inputs_for(tiny_config, encoder)
    with torch.no_grad():
        encoded = model.encode(inputs)
        shape = (B, tiny_config.chunk_size, 16)
        _, hidden_a = model.decode(encoded, inputs.state, torch.randn(shape), torch.full((B,), 0.9))
        _, hidden_b = model.decode(encoded, inputs.state, torch.randn(shape), torch.full((B,), 0.1))
        heads_a, heads_b = model.condition_outputs(hidden_a), model.condition_outputs(hidden_b)
    torch.testing.assert_close(heads_a, heads_b)


def test_predict_conditions_equals_the_heads_of_a_full_sample(tiny_config, encoder):
    model = SwitchVLAModel(tiny_config).eval()
    inputs, _ = inputs_for(tiny_config, encoder)
    full = model.sample(inputs, num_steps=2)
    contact, behavior = model.predict_conditions(inputs)
    torch.testing.assert_close(contact, full.contact_probability)
    torch.testing.assert_close(behavior, full.behavior_probabilities)


def test_condition_changes_the_prediction(tiny_config, encoder):
    model = SwitchVLAModel(tiny_config).eval()
    inputs, _ = inputs_for(tiny_config, encoder)
    noise = torch.randn(B, tiny_config.chunk_size, 16)
    first = model.sample(inputs, noise=noise).actions
    assert torch.equal(model.sample(inputs, noise=noise).actions, first)  # same in: same out
    flipped = replace(inputs, c_pre=1.0 - inputs.c_pre)
    swapped = ["slide open upper cabinet", "pick up lemon place on plate"] * 2  # l_cur was
    other_task = replace(inputs, l_cur=encoder(swapped[:B]))  # lemon, cabinet, lemon
    for changed in (flipped, other_task):
        difference = (model.sample(changed, noise=noise).actions - first).abs()
        # Every sample's chunk moves. The same inputs give bit-identical chunks (above), so a
        # mean change of 1e-6 is the condition's (an untrained net: about 3e-5, not float noise).
        assert (difference.flatten(1).mean(1) > 1e-6).all(), difference.flatten(1).mean(1)


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match=r"observation.*valid"):
        make_config("tiny", observation="depth")
    with pytest.raises(ValueError, match="unknown model preset"):
        make_config("huge")
    with pytest.raises(ValueError, match="use_behavior"):
        make_config("tiny", use_contact=False)


def test_from_pretrained_loads_a_local_florence2_folder(tmp_path, tiny_config):
    """The real loading code, on a tiny random Florence-2 and the MiniLM tokenizer as BART's."""
    from transformers import Florence2ForConditionalGeneration

    from switchvla.policies.common.florence2 import florence2_config
    from switchvla.policies.common.language import _load_minilm

    config = tiny_config.with_overrides(language="bart", text={"vocab_size": 30522})
    torch.manual_seed(1)
    reference = Florence2ForConditionalGeneration(florence2_config(config))
    reference.save_pretrained(tmp_path / "florence2")
    _load_minilm()[0].save_pretrained(tmp_path / "florence2")
    pretrained = config.with_overrides(pretrained_path=str(tmp_path / "florence2"))
    model = SwitchVLAModel(pretrained)
    ours = model.vision_tower.state_dict()
    for name, value in reference.model.vision_tower.state_dict().items():
        torch.testing.assert_close(ours[name], value)
    torch.testing.assert_close(
        model.language_model.shared.weight, reference.model.language_model.shared.weight
    )
    tokens = InstructionEncoder(pretrained)(["pick up lemon place on plate"])
    assert tokens.values.dtype == torch.long and tokens.values.shape == (1, 20)
    inputs, targets = inputs_for(pretrained, InstructionEncoder(pretrained))
    assert torch.isfinite(model(inputs, targets)["total"])
    with pytest.raises(ValueError, match="does not match"):
        SwitchVLAModel(pretrained.with_overrides(text={"encoder_layers": 2}))


def test_cached_expert_matches_the_full_decoder_pass(tiny_config, encoder):
    """Inference caches the prefix and the cross-attention; training runs the full decoder."""
    from switchvla.policies.common.flow_matching import euler_sample
    from switchvla.policies.switchvla.expert_cache import CachedExpert

    torch.manual_seed(1)
    model = SwitchVLAModel(tiny_config).eval()
    inputs, _ = inputs_for(tiny_config, encoder)
    assert not bool(inputs.l_cur.mask.all())  # padded instruction tokens are masked
    noise = torch.randn(B, tiny_config.chunk_size, 16)
    with torch.no_grad():
        encoded = model.encode(inputs)
        velocity, hidden = model.decode(encoded, inputs.state, noise, torch.full((B,), 0.7))
        heads = model.condition_outputs(hidden)
        expert = CachedExpert(
            model.language_model.decoder,
            model.prefix_embeddings(encoded, inputs.state),
            encoded.hidden,
            encoded.mask,
        )
        cached = model.action_head(
            expert.actions(model.action_embeddings(noise, torch.full((B,), 0.7)))
        )
        torch.testing.assert_close(cached, velocity, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(model.condition_outputs(expert.prefix_hidden), heads)

        def full_velocity(x, t):
            return model.decode(encoded, inputs.state, x, t)[0]

        reference = euler_sample(full_velocity, noise, tiny_config.num_inference_steps)
        sampled = model.sample(inputs, noise=noise).actions
    torch.testing.assert_close(sampled, reference, atol=1e-5, rtol=1e-5)
