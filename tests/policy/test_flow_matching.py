"""Flow matching (pi0 conventions) and a tiny model learning a toy chunk distribution."""

from __future__ import annotations

import torch

from switchvla.policies.common.flow_matching import (
    euler_sample,
    interpolate,
    sample_time,
    sinusoidal_embedding,
)
from switchvla.policies.switchvla.modeling_switchvla import ModelInputs, SwitchVLAModel, Targets


def test_time_is_beta_1_5_1_scaled_into_0_001_1():
    t = sample_time(20000, generator=torch.Generator().manual_seed(0))
    assert float(t.min()) >= 1e-3 and float(t.max()) <= 1.0
    # Beta(1.5, 1) has mean 0.6 (then scaled by 0.999 and shifted by 0.001).
    assert abs(float(t.mean()) - (0.6 * 0.999 + 0.001)) < 0.01


def test_path_endpoints_and_velocity():
    actions, noise = torch.randn(2, 5, 3), torch.randn(2, 5, 3)
    x1, u = interpolate(actions, noise, torch.ones(2))
    x0, _ = interpolate(actions, noise, torch.zeros(2))
    torch.testing.assert_close(x1, noise)
    torch.testing.assert_close(x0, actions)
    torch.testing.assert_close(u, noise - actions)


def test_euler_with_the_true_velocity_recovers_the_data():
    actions, noise = torch.randn(4, 6, 2), torch.randn(4, 6, 2)
    result = euler_sample(lambda x, t: noise - actions, noise, num_steps=10)
    torch.testing.assert_close(result, actions)


def test_sinusoidal_embedding_shape_and_range():
    features = sinusoidal_embedding(torch.tensor([0.0, 0.5, 1.0]), 16)
    assert features.shape == (3, 16)
    assert float(features.abs().max()) <= 1.0
    assert not torch.allclose(features[0], features[1])


def test_tiny_model_learns_a_toy_target(tiny_config, encoder):
    """Chunks are +ramp (over the joints) with c_pre = 0 and -ramp with c_pre = 1: after a few
    hundred steps, 10 Euler steps from fresh noise land near the right chunk of each condition."""
    torch.manual_seed(0)
    config = tiny_config
    model = SwitchVLAModel(config)
    optimizer = torch.optim.Adam(model.parameters(), lr=5e-3)
    tokens = encoder(["pick up lemon place on plate"])
    ramp = torch.linspace(-1.0, 1.0, 16)[None, :].expand(config.chunk_size, -1)
    size, batch = config.image_size, 16
    images = torch.full((batch, 3, size, size, 3), 128, dtype=torch.uint8)
    generator = torch.Generator().manual_seed(0)

    def batch_for(c_pre: torch.Tensor) -> tuple[ModelInputs, Targets]:
        sign = (1.0 - 2.0 * c_pre)[:, None, None]
        inputs = ModelInputs(
            state=torch.zeros(len(c_pre), 16),
            l_cur=tokens.select([0] * len(c_pre)),
            l_pre=tokens.select([0] * len(c_pre)),
            c_pre=c_pre,
            images=images[: len(c_pre)],
        )
        return inputs, Targets(sign * ramp, c_pre, torch.zeros(len(c_pre), dtype=torch.long))

    for _ in range(200):
        inputs, targets = batch_for(torch.randint(0, 2, (batch,), generator=generator).float())
        loss = model(inputs, targets, generator=generator)["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    model.eval()
    inputs, targets = batch_for(torch.tensor([0.0, 1.0] * 4))
    prediction = model.sample(inputs, generator=generator)
    error = float((prediction.actions - targets.actions).pow(2).mean())
    baseline = float(targets.actions.pow(2).mean())  # predicting zeros
    assert error < 0.3 * baseline, (error, baseline)
    signs = torch.sign(prediction.actions) == torch.sign(targets.actions)
    assert float(signs.float().mean()) > 0.85
    assert prediction.contact_probability is not None
    assert bool(((prediction.contact_probability > 0.5).float() == targets.contact).all())
