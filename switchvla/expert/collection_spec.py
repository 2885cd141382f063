"""The recording spec of a scripted collection: what every episode of a `collect` dataset shares.

`collect` stores it in the dataset spec when it creates a dataset and compares it when it
resumes one, so that episodes rendered from another wrist-camera mount, at another size or
rate, or driven with other noise or start states are refused instead of appended under a
`meta/` that describes the first ones. The recording holds:

- the config sections that shape an episode, flattened to the keys a hydra override names
  (`robot.*`, `scene.*`, `sim.*`, `controller.*`, `criteria.*`): the robot and its wrist
  camera mount, the scene, its objects, regions and top camera, the cameras and render size,
  control rate and physics, the safety filter, the phase and success criteria;
- the options that change how an episode is made, under their flag names: `--noise-sigma`,
  `--noise-tau`, `--noise-fade` (tau and fade are null while sigma is 0: no noise, so they do
  not matter), `--prelude-fraction`, `--miss-fraction`, `--region-scale`.

Not in it: `--seed-base`, `--tasks`, `--episodes-per-task`, `--workers`, `--max-failures`.
They choose which and how many episodes, not how one is made; episodes are keyed by (task,
seed), so another seed base adds other seeds of the same distribution and never a duplicate.

The spec also holds the robot's identity (name, command names, arm mounts, gripper units;
`robots.identity`), which the writer compares for every dataset, collected or not.

Datasets created before the recording was stored hold only the layout (scene, cameras, image
size, rate, wrist and top camera, compared by the writer) and, in their episodes' extras, the
noise and start-state options (`legacy_mismatches`); nothing else about them can be checked.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from switchvla.config import AppConfig
from switchvla.data.spec import DatasetSpec
from switchvla.expert.noise import NoiseSettings

#: Config sections whose values shape a recorded episode.
RECORDED_SECTIONS = ("robot", "scene", "sim", "controller", "criteria")


@dataclass(frozen=True)
class CollectOptions:
    """The `collect` options that change how an episode is made (not which ones are made)."""

    noise: NoiseSettings | None = None  # None: no noise
    prelude_fraction: float = 0.0
    miss_fraction: float = 0.0
    region_scale: float = 1.0

    def flags(self) -> dict[str, Any]:
        """The options under their command-line names, as the recording stores them."""
        noise = self.noise if self.noise is not None and self.noise.sigma > 0 else None
        return {
            "--noise-sigma": float(noise.sigma) if noise else 0.0,
            "--noise-tau": float(noise.tau) if noise else None,
            "--noise-fade": float(noise.fade_s) if noise else None,
            "--prelude-fraction": float(self.prelude_fraction),
            "--miss-fraction": float(self.miss_fraction),
            "--region-scale": float(self.region_scale),
        }


def _flatten(tree: Any, prefix: str) -> dict[str, Any]:
    """Nested mappings -> {dotted key: leaf}; lists and empty mappings are leaves."""
    if not isinstance(tree, Mapping) or not tree:
        return {prefix: tree}
    leaves: dict[str, Any] = {}
    for key, value in tree.items():
        leaves.update(_flatten(value, f"{prefix}.{key}"))
    return leaves


def recording(config: AppConfig, options: CollectOptions) -> dict[str, Any]:
    """The recording of a collection with `config` (after any region overrides) and `options`."""
    fields: dict[str, Any] = {}
    for section in RECORDED_SECTIONS:
        fields.update(_flatten(config.raw.get(section) or {}, section))
    fields.update(options.flags())
    return fields


def collection_spec(config: AppConfig, options: CollectOptions) -> DatasetSpec:
    """The dataset spec of a collection, from the config alone: known before any episode is
    recorded, so a resume is refused before any simulator starts."""
    return DatasetSpec(
        scene=config.scene.name,
        joint_names=tuple(config.robot.command_names),
        cameras=tuple(config.sim.cameras),
        image_size=(config.sim.image_height, config.sim.image_width),
        object_names=tuple(obj.name for obj in config.scene.objects),
        arm_names=tuple(arm.name for arm in config.robot.arms),
        fps=int(round(config.sim.control_hz)),
        robot_type=config.robot.name,
        robot=config.robot.identity.to_dict(),
        wrist_camera=config.robot.wrist_camera.to_dict(),
        top_camera=config.scene.top_camera.to_dict(),
        recording=recording(config, options),
    )


def legacy_mismatches(
    extras: Mapping[str, Any], options: CollectOptions
) -> list[tuple[str, Any, Any]]:
    """(flag, dataset's value, this run's) for the options that differ from those a dataset
    without a stored recording noted in its first episode's extras (`collect` wrote the
    start-state options only when not at their defaults, the noise only when on)."""
    noise = extras.get("noise") or {}
    before = {
        "--noise-sigma": float(noise.get("sigma", 0.0)),
        "--noise-tau": noise.get("tau"),
        "--noise-fade": noise.get("fade_s"),
        "--prelude-fraction": float(extras.get("prelude_fraction", 0.0)),
        "--miss-fraction": float(extras.get("miss_fraction", 0.0)),
        "--region-scale": float(extras.get("region_scale", 1.0)),
    }
    now = options.flags()
    return [(flag, value, now[flag]) for flag, value in before.items() if value != now[flag]]
