"""Held-out figures of a model: sampled-chunk error, flow loss, contact and behavior accuracy.

The held-out batches, the flow noise and the flow times are fixed (seeded), so successive
evaluations of one run differ only by the weights. Action error is the MSE of chunks sampled
with the inference Euler steps against the targets, in normalised units (1.0 = predicting the
mean), overall and per behavior.

`contact_acc_switch_flipped` is the contact accuracy on the rollback and advance samples with
the previous contact c_pre inverted (`contact_acc_switch` beside it, unflipped): a head that
copies c_pre after a switch scores ~0.5 here while `contact_acc` stays near 1.0, and at run
time, where c_pre is the policy's own last prediction, such a head never lets go of a contact.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace

import torch

from switchvla.policies.common.language import InstructionTokens
from switchvla.policies.switchvla.modeling_switchvla import SwitchVLAModel
from switchvla.policies.switchvla.sampling import ADVANCE, FORWARD, ROLLBACK
from switchvla.training.batches import Batch, to_model

BEHAVIOR_NAMES = {FORWARD: "forward", ROLLBACK: "rollback", ADVANCE: "advance"}


@torch.no_grad()
def evaluate(
    model: SwitchVLAModel,
    batches: list[Batch],
    tokens: InstructionTokens,
    device: torch.device | str = "cpu",
    seed: int = 0,
) -> dict[str, float]:
    if not batches:
        return {}
    model.eval()
    generator = torch.Generator(device=device).manual_seed(seed)
    sums: dict[str, float] = defaultdict(float)
    counts: dict[str, float] = defaultdict(float)
    for batch in batches:
        inputs, targets = to_model(batch, tokens, device)
        n = len(batch)
        prediction = model.sample(inputs, generator=generator)
        error = (prediction.actions - targets.actions).pow(2).mean(dim=(1, 2))
        sums["action_mse"] += float(error.sum())
        counts["action_mse"] += n
        for behavior, name in BEHAVIOR_NAMES.items():
            chosen = targets.behavior == behavior
            sums[f"action_mse_{name}"] += float(error[chosen].sum())
            counts[f"action_mse_{name}"] += float(chosen.sum())
        losses = model(inputs, targets, generator=generator)
        sums["flow_loss"] += float(losses["action"]) * n
        counts["flow_loss"] += n
        if "object_position" in losses:  # normalised units: 1.0 = the mean placement
            sums["object_xy_mse"] += float(losses["object_position"]) * n
            counts["object_xy_mse"] += n
        if prediction.contact_probability is not None:
            hits = (prediction.contact_probability >= 0.5).float() == targets.contact
            sums["contact_acc"] += float(hits.sum())
            counts["contact_acc"] += n
        switch = targets.behavior != FORWARD
        if prediction.contact_probability is not None and bool(switch.any()):
            flipped = replace(inputs, c_pre=1.0 - inputs.c_pre)
            contact_flipped, _ = model.predict_conditions(flipped)
            for name, probability in (
                ("contact_acc_switch", prediction.contact_probability),
                ("contact_acc_switch_flipped", contact_flipped),
            ):
                hits = (probability[switch] >= 0.5).float() == targets.contact[switch]
                sums[name] += float(hits.sum())
                counts[name] += float(switch.sum())
        if prediction.behavior_probabilities is not None:
            hits = prediction.behavior_probabilities.argmax(-1) == targets.behavior
            sums["behavior_acc"] += float(hits.sum())
            counts["behavior_acc"] += n
    return {k: sums[k] / counts[k] for k in sums if counts[k] > 0}
