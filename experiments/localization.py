"""`python -m experiments.localization --dataset D`: can a vision tower say where objects lie?

A policy that aims at an object's region instead of at the object has not learned to read the
object's placement from its images. This job asks the question without the policy around it:
it trains an image encoder alone to regress every object's table xy at the start of each
demonstration (the arm at its start pose, every object where it was placed) and reports the
held-out error in centimetres, against predicting the mean placement. Encoders:

    davit           the policy's own DaViT tower and Florence-2 projector (the `--preset`
                    model's sizes), its tokens flattened into a 2-layer head
    spatial_softmax `keypoints.KeypointEncoder`: a 3-layer CNN whose 32 feature maps become
                    expected (x, y) keypoints, into the same head

Samples are the first `--frames-per-episode` frames of every episode (held-out episodes by the
trainer's split); images are the training frame cache's (the same pixels the policy sees).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm import tqdm

from switchvla.data.errors import DatasetError
from switchvla.data.union import DatasetUnion
from switchvla.policies.common.images import PixelNormalizer
from switchvla.policies.common.keypoints import KeypointEncoder
from switchvla.policies.switchvla.configuration_switchvla import make_config
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM, two_layer_mlp
from switchvla.training.frame_cache import open_frame_caches
from switchvla.training.splits import split_episodes

ENCODERS = ("davit", "spatial_softmax")


@dataclass(frozen=True)
class LocalizationSettings:
    encoder: str = "davit"
    preset: str = "cpu"
    steps: int = 1500
    batch_size: int = 32
    lr: float = 1e-3
    frames_per_episode: int = 10
    holdout_fraction: float = 0.2
    seed: int = 0


class Placements:
    """Start-of-episode frames and every object's xy there, split by episode."""

    def __init__(
        self,
        dataset: str,
        cameras: list[str],
        size: int,
        cache_dir: Path,
        s: LocalizationSettings,
    ) -> None:
        union = DatasetUnion.open(dataset)
        if union.arrays.object_poses is None:
            raise ValueError(f"dataset {dataset} records no object poses")
        self.objects = list(union.spec.object_names)
        self.frames = open_frame_caches(union.readers, cameras, size, cache_dir)
        train, held = split_episodes(
            [e.task_index for e in union.episodes], s.holdout_fraction, s.seed
        )
        poses = union.arrays.object_poses.reshape(union.num_frames, -1, POSE_DIM)[:, :, :2]

        def pick(episodes: list[int]) -> np.ndarray:
            return np.concatenate(
                [
                    np.arange(e.from_index, min(e.to_index, e.from_index + s.frames_per_episode))
                    for e in (union.episodes[k] for k in episodes)
                ]
            )

        self.train, self.held = pick(train), pick(held)
        xy = poses.reshape(union.num_frames, -1)
        self.mean = xy[self.train].mean(axis=0)
        self.std = np.maximum(xy[self.train].std(axis=0), 1e-4)
        self.targets = ((xy - self.mean) / self.std).astype(np.float32)

    def batch(self, frames: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        order = np.argsort(frames)
        images = np.empty((len(frames), *self.frames.shape[1:]), dtype=np.uint8)
        images[order] = self.frames[frames[order]]
        return torch.from_numpy(images), torch.from_numpy(self.targets[frames])


class PlacementRegressor(nn.Module):
    """Images of every camera -> normalised xy of every object."""

    def __init__(self, encoder: str, preset: str, cameras: int, outputs: int) -> None:
        super().__init__()
        if encoder not in ENCODERS:
            raise ValueError(f"encoder {encoder!r}; valid: {list(ENCODERS)}")
        self.encoder = encoder
        self.pixels = PixelNormalizer()
        config = make_config(preset)
        if encoder == "davit":
            from switchvla.policies.common.florence2 import build_parts

            parts = build_parts(config, load_pretrained=False)
            self.tower, self.projector = parts.vision_tower, parts.projector
            features = config.image_tokens_per_camera * config.d_model
        else:
            self.tower = KeypointEncoder(32)
            features = 64
        self.head = two_layer_mlp(cameras * features, 256, outputs)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        b = images.shape[0]
        pixels = self.pixels(images)
        if self.encoder == "davit":
            features = self.projector(self.tower(pixels).last_hidden_state)
        else:
            features = self.tower(pixels)
        return self.head(features.reshape(b, -1))


def run(dataset: str, cache_dir: Path, s: LocalizationSettings) -> dict:
    config = make_config(s.preset)
    data = Placements(dataset, list(config.cameras), config.image_size, cache_dir, s)
    torch.manual_seed(s.seed)
    model = PlacementRegressor(s.encoder, s.preset, len(config.cameras), len(data.mean))
    optimizer = torch.optim.AdamW(model.parameters(), lr=s.lr, weight_decay=1e-4)
    rng = np.random.default_rng(s.seed)
    started = time.perf_counter()
    for _ in tqdm(range(s.steps), desc=f"localize ({s.encoder})"):
        images, targets = data.batch(rng.choice(data.train, size=s.batch_size))
        loss = F.mse_loss(model(images), targets)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    model.eval()
    with torch.no_grad():
        predicted = torch.cat(
            [model(data.batch(data.held[i : i + 64])[0]) for i in range(0, len(data.held), 64)]
        ).numpy()
    truth = data.targets[data.held]
    error_cm = np.abs(predicted - truth) * data.std * 100.0  # per object coordinate
    spread_cm = np.abs(truth) * data.std * 100.0  # predicting the mean placement
    per_object = {
        name: {
            "rmse_cm": float(np.sqrt((error_cm[:, 2 * k : 2 * k + 2] ** 2).mean())),
            "mean_placement_rmse_cm": float(np.sqrt((spread_cm[:, 2 * k : 2 * k + 2] ** 2).mean())),
        }
        for k, name in enumerate(data.objects)
    }
    return {
        "encoder": s.encoder,
        "preset": s.preset,
        "steps": s.steps,
        "train_samples": len(data.train),
        "held_out_samples": len(data.held),
        "held_out_normalised_mse": float(((predicted - truth) ** 2).mean()),
        "objects": per_object,
        "elapsed_s": time.perf_counter() - started,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.localization",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    defaults = LocalizationSettings()
    parser.add_argument("--dataset", required=True, help="a dataset written by switchvla.collect")
    parser.add_argument("--encoder", choices=ENCODERS, default=defaults.encoder)
    parser.add_argument("--preset", default=defaults.preset, help="model preset (image size)")
    parser.add_argument("--steps", type=int, default=defaults.steps)
    parser.add_argument("--frames-per-episode", type=int, default=defaults.frames_per_episode)
    parser.add_argument("--cache-dir", type=Path, default=Path("outputs/localization/cache"))
    parser.add_argument("--threads", type=int, default=2, help="torch threads")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.frames_per_episode < 1:
        parser.error("--steps and --frames-per-episode must be >= 1")
    torch.set_num_threads(args.threads)
    settings = LocalizationSettings(
        encoder=args.encoder,
        preset=args.preset,
        steps=args.steps,
        frames_per_episode=args.frames_per_episode,
    )
    try:
        result = run(args.dataset, args.cache_dir, settings)
    except (ValueError, DatasetError, FileNotFoundError) as error:
        raise SystemExit(f"error: {error}") from None
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for name, row in result["objects"].items():
            print(
                f"{name:14s} held-out {row['rmse_cm']:.2f} cm "
                f"(mean placement {row['mean_placement_rmse_cm']:.2f} cm)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
