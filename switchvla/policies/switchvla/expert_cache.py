"""The execution expert at inference, with the work that the flow's Euler steps share done once.

In the expert's block-causal attention the condition and proprio tokens (the prefix) never see
the noisy actions, and BART's decoder layers are post-norm, so the prefix's hidden states, its
self-attention keys and values, and every layer's cross-attention keys and values over the
encoder output are the same at all 10 Euler steps of a chunk. `CachedExpert` computes them
once per chunk and then runs only the K action tokens per step, through the same weights of
transformers' `BartDecoder` (pi0 caches its prefix the same way). It is exact: a test compares
it with the full decoder pass used in training.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

#: BART's learned positions are offset by 2 (a fairseq convention kept by transformers).
BART_POSITION_OFFSET = 2


@dataclass
class _LayerCache:
    self_keys: torch.Tensor  # (B, H, P, hd) the prefix's keys
    self_values: torch.Tensor
    cross_keys: torch.Tensor  # (B, H, L, hd) over the encoder output
    cross_values: torch.Tensor


def _split_heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    batch, length, width = x.shape
    return x.view(batch, length, heads, width // heads).transpose(1, 2)


def _merge_heads(x: torch.Tensor) -> torch.Tensor:
    batch, heads, length, head_dim = x.shape
    return x.transpose(1, 2).reshape(batch, length, heads * head_dim)


def _feed_forward(layer: nn.Module, hidden: torch.Tensor) -> torch.Tensor:
    update = layer.fc2(layer.activation_fn(layer.fc1(hidden)))
    return layer.final_layer_norm(hidden + update)


def _cross_attend(
    layer: nn.Module, hidden: torch.Tensor, cache: _LayerCache, mask: torch.Tensor
) -> torch.Tensor:
    attention = layer.encoder_attn
    query = _split_heads(attention.q_proj(hidden), attention.num_heads)
    out = F.scaled_dot_product_attention(
        query, cache.cross_keys, cache.cross_values, attn_mask=mask
    )
    return layer.encoder_attn_layer_norm(hidden + attention.out_proj(_merge_heads(out)))


class CachedExpert:
    """A BART decoder over [prefix | actions] where only the action tokens are recomputed."""

    def __init__(
        self,
        decoder: nn.Module,
        prefix: torch.Tensor,
        encoder_hidden: torch.Tensor,
        encoder_mask: torch.Tensor,
    ) -> None:
        """`prefix` (B, P, d) input embeddings; `encoder_mask` (B, L) bool (True: attend)."""
        self.decoder = decoder
        self.prefix_length = prefix.shape[1]
        self.cross_mask = encoder_mask[:, None, None, :]
        positions = decoder.embed_positions.weight[BART_POSITION_OFFSET:]
        self.positions = positions
        hidden = decoder.layernorm_embedding(prefix + positions[: self.prefix_length])
        self.layers: list[_LayerCache] = []
        for layer in decoder.layers:
            attention = layer.self_attn
            heads = attention.num_heads
            keys = _split_heads(attention.k_proj(hidden), heads)
            values = _split_heads(attention.v_proj(hidden), heads)
            query = _split_heads(attention.q_proj(hidden), heads)
            out = F.scaled_dot_product_attention(query, keys, values)
            hidden = layer.self_attn_layer_norm(hidden + attention.out_proj(_merge_heads(out)))
            cross = layer.encoder_attn
            cache = _LayerCache(
                self_keys=keys,
                self_values=values,
                cross_keys=_split_heads(cross.k_proj(encoder_hidden), cross.num_heads),
                cross_values=_split_heads(cross.v_proj(encoder_hidden), cross.num_heads),
            )
            hidden = _cross_attend(layer, hidden, cache, self.cross_mask)
            hidden = _feed_forward(layer, hidden)
            self.layers.append(cache)
        self.prefix_hidden = hidden

    def actions(self, action_embeds: torch.Tensor) -> torch.Tensor:
        """Output hidden states (B, K, d) of the action tokens for these input embeddings."""
        start = self.prefix_length
        positions = self.positions[start : start + action_embeds.shape[1]]
        hidden = self.decoder.layernorm_embedding(action_embeds + positions)
        for layer, cache in zip(self.decoder.layers, self.layers, strict=True):
            attention = layer.self_attn
            heads = attention.num_heads
            keys = torch.cat([cache.self_keys, _split_heads(attention.k_proj(hidden), heads)], 2)
            values = torch.cat(
                [cache.self_values, _split_heads(attention.v_proj(hidden), heads)], 2
            )
            query = _split_heads(attention.q_proj(hidden), heads)
            out = F.scaled_dot_product_attention(query, keys, values)
            hidden = layer.self_attn_layer_norm(hidden + attention.out_proj(_merge_heads(out)))
            hidden = _cross_attend(layer, hidden, cache, self.cross_mask)
            hidden = _feed_forward(layer, hidden)
        return hidden
