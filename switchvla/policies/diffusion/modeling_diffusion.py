"""Diffusion Policy (Chi et al.), language-conditioned, on the project's state observation.

    global condition = [normalised joints | normalised object poses | W pooled MiniLM(l_cur)]
    U-Net(noisy chunk, diffusion step, global condition) -> the noise (epsilon prediction)

Training: DDPM with 100 steps and the squared-cosine schedule, MSE on the clean chunk (or on
epsilon, `prediction_type`). Inference: DDIM from pure noise in `num_steps` (default 10) steps,
each a U-Net pass. The condition is Chi et
al.'s low-dimensional one (the observation vector, concatenated) with the instruction added as
its pooled sentence feature: the frozen MiniLM features the other policies read, so a paraphrase
lands near the trained instruction for this baseline too.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from switchvla.policies.common.language import pooled_features
from switchvla.policies.diffusion.configuration_diffusion import DiffusionConfig
from switchvla.policies.diffusion.ddim import (
    add_noise,
    clean_estimate,
    ddim_step,
    sampling_steps,
    squared_cosine_alpha_bars,
)
from switchvla.policies.diffusion.unet import ConditionalUnet1D
from switchvla.policies.switchvla.configuration_switchvla import MINILM_DIM
from switchvla.policies.switchvla.modeling_switchvla import (
    POSE_DIM,
    ModelInputs,
    Prediction,
    Targets,
)


class DiffusionModel(nn.Module):
    def __init__(self, config: DiffusionConfig, *, load_pretrained: bool = True) -> None:
        """`load_pretrained` is SwitchVLAModel's signature; nothing here is pretrained."""
        super().__init__()
        config.validate()
        self.config = config
        self.instruction_proj = nn.Linear(MINILM_DIM, config.instruction_dim)
        cond_dim = config.state_dim + POSE_DIM * len(config.object_names) + config.instruction_dim
        self.unet = ConditionalUnet1D(
            config.action_dim,
            cond_dim,
            list(config.down_dims),
            config.step_embed_dim,
            config.kernel_size,
            config.groups,
        )
        self.register_buffer(
            "alpha_bars", squared_cosine_alpha_bars(config.train_steps), persistent=False
        )

    def condition(self, inputs: ModelInputs) -> torch.Tensor:
        """(B, cond_dim) the global condition of the U-Net's FiLM layers."""
        if inputs.object_poses is None:
            raise ValueError("the state observation needs inputs.object_poses")
        dtype = inputs.state.dtype
        instruction = self.instruction_proj(pooled_features(inputs.l_cur).to(dtype))
        return torch.cat([inputs.state, inputs.object_poses.to(dtype), instruction], dim=-1)

    # --- training -------------------------------------------------------------------------------
    def forward(
        self,
        inputs: ModelInputs,
        targets: Targets,
        generator: torch.Generator | None = None,
    ) -> dict[str, torch.Tensor]:
        """Loss: MSE of the prediction (clean chunk or noise) at a uniform step (`action` =
        `total`)."""
        actions = targets.actions.float()
        device = actions.device
        noise = torch.randn(actions.shape, generator=generator, device=device)
        steps = torch.randint(
            0, self.config.train_steps, (len(actions),), generator=generator, device=device
        )
        noisy = add_noise(actions, noise, steps, self.alpha_bars)
        predicted = self.unet(noisy, steps, self.condition(inputs))
        target = actions if self.config.prediction_type == "sample" else noise
        loss = F.mse_loss(predicted.float(), target)
        return {"action": loss, "total": loss}

    # --- inference ------------------------------------------------------------------------------
    @torch.no_grad()
    def sample(
        self,
        inputs: ModelInputs,
        noise: torch.Tensor | None = None,
        num_steps: int | None = None,
        generator: torch.Generator | None = None,
    ) -> Prediction:
        """DDIM from `noise` (drawn from `generator` where None) in `num_steps` steps."""
        config = self.config
        batch, device = len(inputs.state), inputs.state.device
        if noise is None:
            shape = (batch, config.chunk_size, config.action_dim)
            noise = torch.randn(shape, generator=generator, device=device)
        cond = self.condition(inputs)
        alpha_bars = self.alpha_bars.cpu()
        timesteps = sampling_steps(
            config.train_steps, num_steps or config.num_inference_steps, config.timestep_spacing
        )
        x = noise.float()
        for index, t in enumerate(timesteps):
            t_prev = timesteps[index + 1] if index + 1 < len(timesteps) else -1
            step = torch.full((batch,), t, device=device, dtype=torch.long)
            output = self.unet(x, step, cond).float()
            x0 = clean_estimate(
                x, output, t, alpha_bars, config.prediction_type, config.clip_sample
            )
            x = ddim_step(x, x0, t, t_prev, alpha_bars)
        return Prediction(actions=x, contact_probability=None, behavior_probabilities=None)

    @torch.no_grad()
    def predict_conditions(self, inputs: ModelInputs) -> tuple[None, None]:
        """No contact or behavior head."""
        return None, None
