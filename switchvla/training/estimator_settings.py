"""How a pose estimator is trained (budget, losses), and what its report calls an approach."""

from __future__ import annotations

from dataclasses import dataclass

#: A held-out frame is an approach frame of an object that still rests where its episode
#: began (within `RESTING_M`) with a TCP within `APPROACH_M` of it: where the estimate's error
#: decides whether the fingers close around it or land on it.
APPROACH_M, RESTING_M = 0.1, 0.005


@dataclass(frozen=True)
class EstimatorTraining:
    steps: int = 4000
    batch_size: int = 64
    lr: float = 1e-3
    lr_min: float = 1e-5  # cosine decay to this at `steps`
    weight_decay: float = 1e-4
    holdout_fraction: float = 0.2  # by episode, as the policy trainer splits
    split_seed: int = 0
    seed: int = 0
    eval_every: int = 500
    keypoint_channels: int = 32
    hidden: int = 512
    joints: bool = True
    #: Side of the square frames the estimator reads, px (the cameras render 128): a 1.4 m
    #: table across 64 px is 2.2 cm a pixel, about the error that fails a pick.
    image_size: int = 64
    #: Loss weight of the quaternion entries against the positions'. A 2 cm position error is
    #: what fails a pick; weighed as much as the positions (1.0) the orientation came out no
    #: better on workstation2's boxes and the positions worse
    #: (docs/experiments/16-ws2-pose-pipeline.md).
    quaternion_weight: float = 0.1
    #: An estimator to start from (its weights and normalisation; a fresh optimiser and
    #: schedule): fine-tuning on added data, e.g. closed-loop rollouts (`experiments.rollouts`).
    init_from: str | None = None
    #: Wrist heads that read the target relative to the hand (`PoseEstimatorConfig`).
    hand_relative: bool = False
    #: Weight of the heads' variance likelihood in the loss.
    variance_weight: float = 0.1
