"""Hydra composition of `configs/` into typed records.

Code deeper than the entry points receives dataclasses, never raw dicts; errors in a config name
the field and the valid choices.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from robots.description import RobotConfig
from switchvla.sim.scene_config import SceneConfig
from switchvla.tasks.monitor import Criteria
from switchvla.tasks.spec import TaskSpec, load_tasks

#: The configs folder; `SWITCHVLA_CONFIGS` points elsewhere (e.g. a user's own robot configs).
CONFIG_DIR = Path(
    os.environ.get("SWITCHVLA_CONFIGS", Path(__file__).resolve().parents[1] / "configs")
)


def group_choices(group: str) -> list[str]:
    """The config names available in a group folder (e.g. the scenes)."""
    folder = CONFIG_DIR / group
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []


def override_key(override: str) -> str:
    """The dotted key a hydra override sets: `+a.b=1`, `~a.b`, `a.b=1` -> `a.b`."""
    return override.partition("=")[0].lstrip("+~")


def _check_choices(overrides: list[str]) -> None:
    for override in overrides:
        key, value = override_key(override), override.partition("=")[2]
        if "." in key or not (CONFIG_DIR / key).is_dir():
            continue
        choices = group_choices(key)
        if value not in choices:
            raise ValueError(f"unknown {key} {value!r}; valid: {choices}")


def compose_config(overrides: list[str] | None = None) -> dict[str, Any]:
    """The composed config as a plain dict (hydra defaults + overrides)."""
    overrides = list(overrides or [])
    _check_choices(overrides)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose(config_name="config", overrides=overrides)
    return OmegaConf.to_container(cfg, resolve=True)


def _flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> {dotted key: leaf}; lists and empty dicts are leaves."""
    if not isinstance(tree, dict) or (not tree and prefix):
        return {prefix: tree}
    leaves: dict[str, Any] = {}
    for key, value in tree.items():
        leaves.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return leaves


def _override_value(value: Any) -> str:
    """A leaf as hydra's override grammar reads it back."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple):
        return "[" + ",".join(_override_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_override_value(v)}" for k, v in value.items()) + "}"
    return str(value)


def overrides_between(base: dict[str, Any], config: dict[str, Any]) -> list[str]:
    """The hydra overrides that turn the composed `base` into `config` (`+key=` for a key
    `base` lacks), so that a saved run config can be replayed as a command line."""
    before, after = _flatten(base), _flatten(config)
    return [
        f"{'' if key in before else '+'}{key}={_override_value(value)}"
        for key, value in after.items()
        if key not in before or before[key] != value
    ]


@dataclass(frozen=True)
class SimConfig:
    control_hz: float
    physics_dt: float
    integrator: str
    image_height: int
    image_width: int
    cameras: tuple[str, ...]
    render: bool
    safety_filter: bool
    noslip_iterations: int = 0
    sleep: bool = True
    ramp_segments: int = 4

    INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> SimConfig:
        try:
            config = SimConfig(
                control_hz=float(raw["control_hz"]),
                physics_dt=float(raw["physics_dt"]),
                integrator=str(raw["integrator"]),
                image_height=int(raw["image_height"]),
                image_width=int(raw["image_width"]),
                cameras=tuple(raw["cameras"]),
                render=bool(raw["render"]),
                safety_filter=bool(raw.get("safety_filter", True)),
                noslip_iterations=int(raw.get("noslip_iterations", 0)),
                sleep=bool(raw.get("sleep", True)),
                ramp_segments=int(raw.get("ramp_segments", 4)),
            )
        except KeyError as missing:
            raise ValueError(f"sim config lacks field {missing}") from None
        if config.integrator not in SimConfig.INTEGRATORS:
            raise ValueError(
                f"sim.integrator {config.integrator!r} invalid; valid: {SimConfig.INTEGRATORS}"
            )
        if not 0 < config.physics_dt <= 0.5 / config.control_hz:
            raise ValueError("sim.physics_dt must be positive and at most half a control period")
        if config.ramp_segments < 1:
            raise ValueError("sim.ramp_segments must be at least 1")
        if config.image_height < 16 or config.image_width < 16:
            raise ValueError("sim.image_height and sim.image_width must be at least 16")
        return config


@dataclass(frozen=True)
class AppConfig:
    """Everything an entry point needs, typed."""

    robot: RobotConfig
    scene: SceneConfig
    sim: SimConfig
    controller: dict[str, Any]
    tasks: tuple[TaskSpec, ...]
    criteria: Criteria
    seed: int
    output_dir: str
    raw: dict[str, Any]


def load_config(overrides: list[str] | None = None) -> AppConfig:
    raw = compose_config(overrides)
    robot = RobotConfig.from_dict(raw["robot"])
    scene = SceneConfig.from_dict(raw["scene"])
    return AppConfig(
        robot=robot,
        scene=scene,
        sim=SimConfig.from_dict(raw["sim"]),
        controller=raw.get("controller", {}),
        tasks=load_tasks(list(scene.task_entries), scene, tuple(a.name for a in robot.arms)),
        criteria=Criteria.from_dict(raw.get("criteria")),
        seed=int(raw.get("seed", 0)),
        output_dir=str(raw.get("output_dir", "outputs")),
        raw=raw,
    )
