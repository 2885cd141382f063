"""Instruction features: fixed length, masked, cached, and paraphrases land near their task."""

from __future__ import annotations

import torch

from switchvla.policies.common.language import pooled_features
from tests.policy.helpers import TASKS


def test_tokens_are_padded_to_twenty_and_masked(encoder):
    tokens = encoder(["pick up lemon place on plate", "slide open upper cabinet"])
    assert tokens.values.shape == (2, 20, 384)
    assert tokens.mask.dtype == torch.bool
    assert 2 < int(tokens.mask[0].sum()) < 20  # [CLS] words [SEP], then padding
    again = encoder(["slide open upper cabinet"])
    assert torch.equal(again.values[0], tokens.values[1])  # cached: same tensor values


def test_paraphrase_is_closest_to_its_task(encoder):
    instructions = [instruction for _, instruction, _ in TASKS]
    tasks = torch.nn.functional.normalize(pooled_features(encoder(instructions)), dim=-1)
    paraphrase = torch.nn.functional.normalize(
        pooled_features(encoder(["put the lemon on the plate"])), dim=-1
    )
    similarity = (paraphrase @ tasks.T)[0]
    assert int(similarity.argmax()) == 0  # R1.1, lemon_to_plate
    assert float(similarity[0]) > float(similarity[1:].max()) + 0.2
