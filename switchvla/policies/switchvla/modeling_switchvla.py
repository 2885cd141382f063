"""SwitchVLA: a Vision-Language-Contact encoder and a conditional execution expert.

    VLC encoder (BART encoder of Florence-2) over
        [DaViT tokens (+ a keypoint token) per camera | l_pre (20) | l_cur (20) | c_pre (1)]
    execution expert (BART decoder of Florence-2) over
        [5 condition tokens | 1 proprio token (+ keypoints) | K noisy action tokens],
        cross-attending to it
    heads (2-layer SiLU MLPs)
        condition tokens -> contact logit (BCE) and behavior logits (3-way CE)
        action tokens    -> flow-matching velocity (MSE)
        an optional auxiliary head -> each object's table xy (MSE), from the keypoints and
                            the joints where the model has keypoints, else the condition tokens

Choices the paper leaves open, and why:
- The 5 condition tokens are compressed (a linear map over the token axis, 41 -> 5) from the
  encoder's *outputs* at the condition positions, so they carry what the encoder fused from the
  images: contact and behavior depend on the scene, not only on the instructions. Padding
  positions are zeroed before the compression.
- The expert's attention is block-causal (pi0's prefix/suffix): the condition and proprio tokens
  attend only to each other (and to the encoder), action tokens attend to everything. Contact
  and behavior therefore do not depend on the flow noise or time: one pass gives them, and the
  same numbers come out of every Euler step.
- Noisy actions and the flow time are fused per token by a 2-layer MLP on
  [W a, sinusoid(t)] (pi0's action-time MLP).
- Keypoints (where in each image a learned feature peaks) also join the proprio token, beside
  the joints: the expert reads the objects' placement where it reads the arm's, not through the
  encoder, whose attention did not carry it to the condition tokens (measured: the object head
  on the condition tokens learned only what the joints predict).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from switchvla.policies.common.florence2 import build_parts
from switchvla.policies.common.flow_matching import (
    euler_sample,
    interpolate,
    sample_time,
    sinusoidal_embedding,
)
from switchvla.policies.common.images import PixelNormalizer
from switchvla.policies.common.keypoints import KeypointEncoder
from switchvla.policies.common.language import InstructionTokens
from switchvla.policies.switchvla.configuration_switchvla import MINILM_DIM, SwitchVLAConfig
from switchvla.policies.switchvla.expert_cache import CachedExpert

N_BEHAVIORS = 3
POSE_DIM = 7  # position + quaternion per object


@dataclass
class ModelInputs:
    """One batch of conditions; states and poses already normalised, images uint8."""

    state: torch.Tensor  # (B, state_dim)
    l_cur: InstructionTokens
    l_pre: InstructionTokens | None = None
    c_pre: torch.Tensor | None = None  # (B,) in {0, 1}
    images: torch.Tensor | None = None  # (B, n_cameras, S, S, 3) uint8
    object_poses: torch.Tensor | None = None  # (B, n_objects * 7)

    def to(self, device: torch.device | str) -> ModelInputs:
        def move(x):
            return None if x is None else x.to(device)

        return ModelInputs(
            state=self.state.to(device),
            l_cur=self.l_cur.to(device),
            l_pre=move(self.l_pre),
            c_pre=move(self.c_pre),
            images=move(self.images),
            object_poses=move(self.object_poses),
        )


@dataclass
class Targets:
    actions: torch.Tensor  # (B, K, action_dim), normalised
    contact: torch.Tensor  # (B,) c_t in {0, 1}
    behavior: torch.Tensor  # (B,) long in {0 forward, 1 rollback, 2 advance}
    object_xy: torch.Tensor | None = None  # (B, 2 * objects) normalised (auxiliary loss)

    def to(self, device: torch.device | str) -> Targets:
        return Targets(
            self.actions.to(device),
            self.contact.to(device),
            self.behavior.to(device),
            None if self.object_xy is None else self.object_xy.to(device),
        )


@dataclass
class Prediction:
    actions: torch.Tensor  # (B, K, action_dim), normalised
    contact_probability: torch.Tensor | None  # (B,)
    behavior_probabilities: torch.Tensor | None  # (B, 3)


@dataclass
class Encoded:
    hidden: torch.Tensor  # (B, L, d) encoder output
    mask: torch.Tensor  # (B, L) bool
    condition: torch.Tensor  # (B, 5, d) compressed condition tokens
    keypoints: torch.Tensor | None = None  # (B, cameras * 2 * keypoint_channels) in [-1, 1]

    @property
    def cross_mask(self) -> torch.Tensor:
        """(B, 1, 1, L) bool: the 4-D form transformers passes through as-is (no rebuilding of
        the padding mask at each of the expert's Euler steps)."""
        return self.mask[:, None, None, :]


def two_layer_mlp(d_in: int, hidden: int, d_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(d_in, hidden), nn.SiLU(), nn.Linear(hidden, d_out))


class SwitchVLAModel(nn.Module):
    def __init__(self, config: SwitchVLAConfig, *, load_pretrained: bool = True) -> None:
        super().__init__()
        config.validate()
        self.config = config
        d = config.d_model
        parts = build_parts(config, load_pretrained=load_pretrained)
        self.vision_tower, self.projector = parts.vision_tower, parts.projector
        self.language_model = parts.language_model
        if config.observation == "state":
            self.object_embed = nn.Linear(POSE_DIM, d)
            self.object_index = nn.Embedding(len(config.object_names), d)
        if config.keypoints:
            self.keypoint_encoder = KeypointEncoder(config.keypoint_channels)
            self.keypoint_proj = nn.Linear(2 * config.keypoint_channels, d)
            self.keypoint_state_proj = nn.Linear(config.keypoint_features, d)
        if config.language == "minilm":
            self.instruction_proj = nn.Linear(MINILM_DIM, d)
            # The BART token table is unused: freeze it so DDP sees no unused trainable weight.
            self.language_model.shared.requires_grad_(False)
        if config.use_contact:
            self.contact_embed = nn.Linear(1, d)  # the one-layer contact MLP
        self.condition_compress = nn.Linear(
            config.condition_length, config.compressed_condition_tokens
        )
        self.state_embed = nn.Linear(config.state_dim, d)
        self.action_embed = nn.Linear(config.action_dim, d)
        self.action_time_mlp = two_layer_mlp(2 * d, d, d)
        hidden = config.head_hidden or d
        self.action_head = two_layer_mlp(d, hidden, config.action_dim)
        self.n_condition_outputs = int(config.use_contact) + N_BEHAVIORS * int(config.use_behavior)
        self.condition_head = (
            two_layer_mlp(config.compressed_condition_tokens * d, hidden, self.n_condition_outputs)
            if self.n_condition_outputs
            else None
        )
        object_inputs = (
            config.keypoint_features + config.state_dim
            if config.keypoints
            else config.compressed_condition_tokens * d
        )
        self.object_head = (
            two_layer_mlp(object_inputs, hidden, 2 * len(config.object_names))
            if config.object_position_loss_weight > 0
            else None
        )
        self.pixels = PixelNormalizer()
        prefix = config.compressed_condition_tokens + 1
        mask = torch.ones(config.decoder_length, config.decoder_length, dtype=torch.bool)
        mask[:prefix, prefix:] = False  # condition/proprio tokens never see the noisy actions
        self.register_buffer("decoder_mask", mask.view(1, 1, *mask.shape), persistent=False)

    # --- the VLC encoder ----------------------------------------------------------------------
    def observation_tokens(self, inputs: ModelInputs) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(B, observation_tokens, d) encoder tokens, and the keypoints (B, keypoint_features)
        where the model has them."""
        config = self.config
        if config.observation == "state":
            if inputs.object_poses is None:
                raise ValueError("the state observation needs inputs.object_poses")
            poses = inputs.object_poses.view(len(inputs.state), -1, POSE_DIM)
            return self.object_embed(poses) + self.object_index.weight[None], None
        if inputs.images is None:
            raise ValueError("the rgb observation needs inputs.images")
        images = inputs.images
        batch, cameras, height, width, _ = images.shape
        if cameras != len(config.cameras) or (height, width) != (config.image_size,) * 2:
            raise ValueError(
                f"images {tuple(images.shape)}; expected (B, {len(config.cameras)}, "
                f"{config.image_size}, {config.image_size}, 3)"
            )
        pixels = self.pixels(images)
        grid = self.vision_tower(pixels).last_hidden_state
        tokens = self.projector(grid)  # (B * cameras, cells + 1, d)
        keypoints = None
        if config.keypoints:  # + one token of where each keypoint map peaks
            keypoints = self.keypoint_encoder(pixels)  # (B * cameras, 2 * channels)
            token = self.keypoint_proj(keypoints).unsqueeze(1)
            tokens = torch.cat([tokens, token.to(tokens.dtype)], dim=1)
            keypoints = keypoints.reshape(batch, -1)
        return tokens.reshape(batch, cameras * tokens.shape[1], tokens.shape[2]), keypoints

    def embed_instruction(self, tokens: InstructionTokens) -> torch.Tensor:
        if self.config.language == "minilm":
            if not tokens.values.is_floating_point():
                raise ValueError("the minilm language backend takes float token features")
            return self.instruction_proj(tokens.values)
        if tokens.values.is_floating_point():
            raise ValueError("the bart language backend takes token ids")
        return self.language_model.shared(tokens.values)

    def encode(self, inputs: ModelInputs) -> Encoded:
        config = self.config
        observation, keypoints = self.observation_tokens(inputs)
        batch, device = observation.shape[0], observation.device
        parts = [observation]
        masks = [torch.ones(batch, observation.shape[1], dtype=torch.bool, device=device)]
        if config.use_previous_instruction:
            if inputs.l_pre is None:
                raise ValueError("this model needs the previous instruction (inputs.l_pre)")
            parts.append(self.embed_instruction(inputs.l_pre))
            masks.append(inputs.l_pre.mask)
        parts.append(self.embed_instruction(inputs.l_cur))
        masks.append(inputs.l_cur.mask)
        if config.use_contact:
            if inputs.c_pre is None:
                raise ValueError("this model needs the previous contact state (inputs.c_pre)")
            contact = inputs.c_pre.to(observation.dtype).view(batch, 1, 1)
            parts.append(self.contact_embed(contact))
            masks.append(torch.ones(batch, 1, dtype=torch.bool, device=device))
        embeds = torch.cat([p.to(observation.dtype) for p in parts], dim=1)
        mask = torch.cat(masks, dim=1)
        hidden = self.language_model.encoder(
            inputs_embeds=embeds, attention_mask=mask.long()
        ).last_hidden_state
        start = observation.shape[1]
        condition = hidden[:, start:] * mask[:, start:, None].to(hidden.dtype)
        condition = self.condition_compress(condition.transpose(1, 2)).transpose(1, 2)
        return Encoded(hidden, mask, condition, keypoints)

    # --- the conditional execution expert -----------------------------------------------------
    def prefix_embeddings(self, encoded: Encoded, state: torch.Tensor) -> torch.Tensor:
        """(B, 6, d): the 5 condition tokens and the proprio token (joints + keypoints)."""
        proprio = self.state_embed(state.to(encoded.hidden.dtype))
        if encoded.keypoints is not None:
            proprio = proprio + self.keypoint_state_proj(encoded.keypoints.to(proprio.dtype))
        return torch.cat([encoded.condition, proprio.unsqueeze(1).to(encoded.condition.dtype)], 1)

    def action_embeddings(self, noisy: torch.Tensor, time: torch.Tensor) -> torch.Tensor:
        """(B, K, d): each noisy action fused with the flow time (pi0's action-time MLP)."""
        time_features = sinusoidal_embedding(time, self.config.d_model).to(noisy.dtype)
        time_features = time_features[:, None, :].expand(-1, noisy.shape[1], -1)
        actions = self.action_embed(noisy)
        return self.action_time_mlp(torch.cat([actions, time_features.to(actions.dtype)], -1))

    def condition_outputs(self, prefix_hidden: torch.Tensor) -> torch.Tensor | None:
        """The condition head's outputs side by side: [contact, behavior (3)]."""
        if self.condition_head is None:
            return None
        return self.condition_head(
            prefix_hidden[:, : self.config.compressed_condition_tokens].flatten(1)
        )

    def object_positions(
        self, encoded: Encoded, state: torch.Tensor, prefix_hidden: torch.Tensor
    ) -> torch.Tensor | None:
        """(B, 2 * objects) the auxiliary head's object xy (training only), from the keypoints
        and the joints (the wrist cameras' keypoints mean nothing without the arm's pose), or
        from the condition tokens of a model without keypoints."""
        if self.object_head is None:
            return None
        if encoded.keypoints is not None:
            features = torch.cat([encoded.keypoints, state.to(encoded.keypoints.dtype)], -1)
        else:
            features = prefix_hidden[:, : self.config.compressed_condition_tokens].flatten(1)
        return self.object_head(features).float()

    def decode(
        self, encoded: Encoded, state: torch.Tensor, noisy: torch.Tensor, time: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Velocity (B, K, A) of the noisy chunk at flow time t, and the decoder's hidden
        states (B, 6 + K, d)."""
        prefix = self.prefix_embeddings(encoded, state)
        actions = self.action_embeddings(noisy, time)
        sequence = torch.cat([prefix, actions.to(prefix.dtype)], dim=1)
        hidden = self.language_model.decoder(
            inputs_embeds=sequence,
            attention_mask=self.decoder_mask,
            encoder_hidden_states=encoded.hidden,
            encoder_attention_mask=encoded.cross_mask,
        ).last_hidden_state
        velocity = self.action_head(hidden[:, prefix.shape[1] :])
        return velocity, hidden

    def split_heads(
        self, heads: torch.Tensor | None
    ) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """(contact logit (B,), behavior logits (B, 3)) from `condition_outputs`; None for a
        head the config does not have."""
        if heads is None:
            return None, None
        heads = heads.float()
        contact = heads[:, 0] if self.config.use_contact else None
        offset = int(self.config.use_contact)
        behavior = heads[:, offset : offset + N_BEHAVIORS] if self.config.use_behavior else None
        return contact, behavior

    # --- training -------------------------------------------------------------------------------
    def forward(
        self,
        inputs: ModelInputs,
        targets: Targets,
        noise: torch.Tensor | None = None,
        time: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
    ) -> dict[str, torch.Tensor]:
        """Losses: total = w_a MSE(velocity) + w_c BCE(contact) + w_b CE(behavior)
        (+ w_o MSE(object xy), the auxiliary loss, where configured)."""
        config = self.config
        actions = targets.actions
        device = actions.device
        if noise is None:
            noise = torch.randn(actions.shape, generator=generator, device=device)
        if time is None:
            time = sample_time(
                len(actions),
                alpha=config.time_beta_alpha,
                t_min=config.time_min,
                generator=generator,
                device=device,
            )
        noisy, velocity_target = interpolate(actions, noise, time)
        encoded = self.encode(inputs)
        velocity, hidden = self.decode(encoded, inputs.state, noisy, time)
        losses = {"action": F.mse_loss(velocity.float(), velocity_target.float())}
        total = config.action_loss_weight * losses["action"]
        contact, behavior = self.split_heads(self.condition_outputs(hidden))
        positions = self.object_positions(encoded, inputs.state, hidden)
        if positions is not None:
            if targets.object_xy is None:
                raise ValueError("the object-position loss needs targets.object_xy")
            losses["object_position"] = F.mse_loss(positions, targets.object_xy.float())
            total = total + config.object_position_loss_weight * losses["object_position"]
        if contact is not None:
            losses["contact"] = F.binary_cross_entropy_with_logits(contact, targets.contact.float())
            total = total + config.contact_loss_weight * losses["contact"]
        if behavior is not None:
            losses["behavior"] = F.cross_entropy(behavior, targets.behavior.long())
            total = total + config.behavior_loss_weight * losses["behavior"]
        losses["total"] = total
        return losses

    # --- inference ------------------------------------------------------------------------------
    @torch.no_grad()
    def sample(
        self,
        inputs: ModelInputs,
        noise: torch.Tensor | None = None,
        num_steps: int | None = None,
        generator: torch.Generator | None = None,
    ) -> Prediction:
        """Actions by Euler integration of the learned flow (10 steps), contact and behavior.

        The prefix and the cross-attention keys and values are computed once per chunk
        (`CachedExpert`); each Euler step runs only the action tokens.
        """
        config = self.config
        batch = len(inputs.state)
        device = inputs.state.device
        encoded, expert = self._cached_expert(inputs)
        if noise is None:
            shape = (batch, config.chunk_size, config.action_dim)
            noise = torch.randn(shape, generator=generator, device=device)

        def velocity(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            hidden = expert.actions(self.action_embeddings(x, t).to(encoded.hidden.dtype))
            return self.action_head(hidden).float()

        actions = euler_sample(velocity, noise.float(), num_steps or config.num_inference_steps)
        contact, behavior = self._conditions(expert)
        return Prediction(
            actions=actions, contact_probability=contact, behavior_probabilities=behavior
        )

    @torch.no_grad()
    def predict_conditions(
        self, inputs: ModelInputs
    ) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """Contact probability (B,) and behavior probabilities (B, 3) without the actions:
        the condition tokens never attend to the action tokens."""
        return self._conditions(self._cached_expert(inputs)[1])

    def _cached_expert(self, inputs: ModelInputs) -> tuple[Encoded, CachedExpert]:
        encoded = self.encode(inputs)
        expert = CachedExpert(
            self.language_model.decoder,
            self.prefix_embeddings(encoded, inputs.state),
            encoded.hidden,
            encoded.mask,
        )
        return encoded, expert

    def _conditions(self, expert: CachedExpert) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        contact, behavior = self.split_heads(self.condition_outputs(expert.prefix_hidden))
        return (
            None if contact is None else torch.sigmoid(contact),
            None if behavior is None else behavior.softmax(-1),
        )


def count_parameters(model: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)
