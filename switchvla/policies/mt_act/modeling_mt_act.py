"""MT-ACT: ACT's conditional VAE transformer with language conditioning (RoboAgent).

    posterior encoder (training only) over [CLS | state | K actions]
        CLS output -> (mu, log var) of the style latent z (32-d)
    encoder over [z | state | one token per object | instruction tokens (20, masked)]
        the state and object tokens FiLM-modulated by the pooled instruction
    decoder: K learned queries cross-attending to the encoder -> the action chunk

Loss: L1(actions) + beta KL(q(z | state, actions) || N(0, I)), beta 10 (ACT). At inference z is
the prior's mean (0), so a chunk is one deterministic pass.

The inputs are the project's: normalised joints, normalised object poses (the state
observation, from the pose estimator at run time) and the frozen MiniLM token features of the
current instruction, so the baseline differs from SwitchVLA in its network only. RoboAgent
conditions ACT on the instruction both by FiLM on the observation features and by an
instruction token; here the instruction's tokens themselves join the encoder (the MiniLM
features are per token), and FiLM modulates the state and object tokens.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from switchvla.policies.common.language import InstructionTokens, pooled_features
from switchvla.policies.mt_act.configuration_mt_act import MTACTConfig
from switchvla.policies.switchvla.configuration_switchvla import MINILM_DIM
from switchvla.policies.switchvla.modeling_switchvla import (
    POSE_DIM,
    ModelInputs,
    Prediction,
    Targets,
)


def _encoder(config: MTACTConfig, layers: int) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(
        config.d_model,
        config.heads,
        config.ffn_dim,
        config.dropout,
        activation="gelu",
        batch_first=True,
        norm_first=True,
    )
    return nn.TransformerEncoder(
        layer, layers, norm=nn.LayerNorm(config.d_model), enable_nested_tensor=False
    )


def _positions(length: int, d: int) -> nn.Parameter:
    return nn.Parameter(torch.randn(1, length, d) * 0.02)


class MTACTModel(nn.Module):
    def __init__(self, config: MTACTConfig, *, load_pretrained: bool = True) -> None:
        """`load_pretrained` is SwitchVLAModel's signature; nothing here is pretrained (the
        MiniLM features come in as inputs)."""
        super().__init__()
        config.validate()
        self.config = config
        d, k, n_objects = config.d_model, config.chunk_size, len(config.object_names)
        # --- observation and instruction tokens
        self.state_embed = nn.Linear(config.state_dim, d)
        self.object_embed = nn.Linear(POSE_DIM, d)
        self.object_index = nn.Embedding(n_objects, d)
        self.instruction_proj = nn.Linear(MINILM_DIM, d)
        self.film = nn.Linear(MINILM_DIM, 2 * d) if config.film else None
        # --- the CVAE's posterior q(z | state, actions)
        self.posterior_cls = nn.Parameter(torch.zeros(1, 1, d))
        self.posterior_state = nn.Linear(config.state_dim, d)
        self.posterior_action = nn.Linear(config.action_dim, d)
        self.posterior_positions = _positions(2 + k, d)
        self.posterior = _encoder(config, config.posterior_layers)
        self.latent_stats = nn.Linear(d, 2 * config.latent_dim)
        # --- encoder and decoder
        self.latent_embed = nn.Linear(config.latent_dim, d)
        self.encoder_positions = _positions(2 + n_objects + config.max_instruction_tokens, d)
        self.encoder = _encoder(config, config.encoder_layers)
        self.queries = _positions(k, d)
        layer = nn.TransformerDecoderLayer(
            d,
            config.heads,
            config.ffn_dim,
            config.dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.decoder = nn.TransformerDecoder(layer, config.decoder_layers, norm=nn.LayerNorm(d))
        self.action_head = nn.Linear(d, config.action_dim)

    # --- pieces ---------------------------------------------------------------------------------
    def observation_tokens(self, inputs: ModelInputs) -> torch.Tensor:
        """(B, 1 + objects, d): the joints' token and one per object, FiLM-modulated."""
        if inputs.object_poses is None:
            raise ValueError("the state observation needs inputs.object_poses")
        batch = len(inputs.state)
        poses = inputs.object_poses.view(batch, -1, POSE_DIM)
        objects = self.object_embed(poses) + self.object_index.weight[None]
        tokens = torch.cat([self.state_embed(inputs.state).unsqueeze(1), objects], dim=1)
        if self.film is not None:
            scale, shift = self.film(pooled_features(inputs.l_cur)).unsqueeze(1).chunk(2, -1)
            tokens = tokens * (1.0 + scale) + shift
        return tokens

    def instruction_tokens(self, tokens: InstructionTokens) -> torch.Tensor:
        if not tokens.values.is_floating_point():
            raise ValueError("MT-ACT reads float MiniLM token features")
        return self.instruction_proj(tokens.values)

    def posterior_latent(
        self, state: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu, log var), each (B, latent_dim), of q(z | state, action chunk)."""
        cls = self.posterior_cls.expand(len(state), -1, -1)
        sequence = torch.cat(
            [cls, self.posterior_state(state).unsqueeze(1), self.posterior_action(actions)], 1
        )
        hidden = self.posterior(sequence + self.posterior_positions)
        mu, log_var = self.latent_stats(hidden[:, 0]).chunk(2, dim=-1)
        return mu, log_var

    def decode(self, inputs: ModelInputs, latent: torch.Tensor) -> torch.Tensor:
        """(B, K, action_dim) normalised actions for a (B, latent_dim) z."""
        observation = self.observation_tokens(inputs)
        instruction = self.instruction_tokens(inputs.l_cur)
        batch, device = len(latent), latent.device
        sequence = torch.cat(
            [self.latent_embed(latent).unsqueeze(1), observation, instruction], dim=1
        )
        sequence = sequence + self.encoder_positions[:, : sequence.shape[1]]
        # True where a key is padding (torch's convention): the instruction's padded tokens.
        padding = torch.cat(
            [
                torch.zeros(batch, 1 + observation.shape[1], dtype=torch.bool, device=device),
                ~inputs.l_cur.mask.bool(),
            ],
            dim=1,
        )
        memory = self.encoder(sequence, src_key_padding_mask=padding)
        queries = self.queries.expand(batch, -1, -1)
        hidden = self.decoder(queries, memory, memory_key_padding_mask=padding)
        return self.action_head(hidden)

    # --- training -------------------------------------------------------------------------------
    def forward(
        self,
        inputs: ModelInputs,
        targets: Targets,
        generator: torch.Generator | None = None,
    ) -> dict[str, torch.Tensor]:
        """Losses: total = L1(actions) + kl_weight KL (ACT's sum over latent dims, batch
        mean). `action` is the L1 term."""
        actions = targets.actions
        mu, log_var = self.posterior_latent(inputs.state, actions)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        latent = mu + (0.5 * log_var).exp() * eps
        predicted = self.decode(inputs, latent)
        l1 = F.l1_loss(predicted.float(), actions.float())
        kl = (-0.5 * (1.0 + log_var - mu.pow(2) - log_var.exp())).float().sum(-1).mean()
        return {"action": l1, "kl": kl, "total": l1 + self.config.kl_weight * kl}

    # --- inference ------------------------------------------------------------------------------
    @torch.no_grad()
    def sample(
        self,
        inputs: ModelInputs,
        noise: torch.Tensor | None = None,
        num_steps: int | None = None,
        generator: torch.Generator | None = None,
    ) -> Prediction:
        """The chunk at z = 0 (one pass; `noise`, `num_steps` and `generator` are the other
        families' and unused)."""
        latent = torch.zeros(len(inputs.state), self.config.latent_dim, device=inputs.state.device)
        actions = self.decode(inputs, latent).float()
        return Prediction(actions=actions, contact_probability=None, behavior_probabilities=None)

    @torch.no_grad()
    def predict_conditions(self, inputs: ModelInputs) -> tuple[None, None]:
        """No contact or behavior head."""
        return None, None
