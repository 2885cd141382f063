"""Hydra composition of `configs/` into typed records.

Code deeper than the entry points receives dataclasses, never raw dicts; errors in a config name
the field and the valid choices.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from robots.description import RobotConfig
from switchvla.errors import ConfigError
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
            raise ConfigError(f"unknown {key} {value!r}; valid: {choices}")


def compose_config(overrides: list[str] | None = None) -> dict[str, Any]:
    """The composed config as a plain dict (hydra defaults + overrides)."""
    overrides = list(overrides or [])
    _check_choices(overrides)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            cfg = compose(config_name="config", overrides=overrides)
        return _with_robot_filter(OmegaConf.to_container(cfg, resolve=True))
    except (HydraException, OmegaConfBaseException) as error:
        # A key typo, bad override syntax or interpolation: hydra says which, over lines.
        lines = [line.strip().rstrip(".") for line in str(error).splitlines() if line.strip()]
        raise ConfigError("hydra overrides: " + "; ".join(lines)) from error


def _with_robot_filter(raw: dict[str, Any]) -> dict[str, Any]:
    """The robot's own safety-filter settings (`robot.filter`, e.g. a gentler collision gain
    for an arm whose servos trail faster targets) over `controller`: the filter is tuned per
    robot, so they win over configs/controller; change them as `robot.filter.<key>=`."""
    robot, controller = raw.get("robot"), raw.get("controller")
    settings = robot.get("filter") if isinstance(robot, dict) else None
    if settings and isinstance(controller, dict):
        if not isinstance(settings, dict):
            raise ConfigError(f"robot.filter must map controller keys to values, got {settings!r}")
        raw["controller"] = {**controller, **settings}
    return raw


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
        """Every field converted and range-checked; a bad one is a `ConfigError` naming it."""

        def field(name: str, kind: Callable[[Any], Any], default: Any = None) -> Any:
            if name not in raw and default is None:
                raise ConfigError(f"sim config lacks field {name!r}")
            value = raw.get(name, default)
            if kind in (int, float) and (isinstance(value, bool) or not _numeric(value, kind)):
                raise ConfigError(f"sim.{name} must be {_KINDS[kind]}, got {value!r}")
            if kind is bool and not isinstance(value, bool):
                raise ConfigError(f"sim.{name} must be true or false, got {value!r}")
            if kind is tuple and not isinstance(value, list | tuple):
                raise ConfigError(f"sim.{name} must be a list, got {value!r}")
            return tuple(value) if kind is tuple else kind(value)

        config = SimConfig(
            control_hz=field("control_hz", float),
            physics_dt=field("physics_dt", float),
            integrator=field("integrator", str),
            image_height=field("image_height", int),
            image_width=field("image_width", int),
            cameras=field("cameras", tuple),
            render=field("render", bool),
            safety_filter=field("safety_filter", bool, True),
            noslip_iterations=field("noslip_iterations", int, 0),
            sleep=field("sleep", bool, True),
            ramp_segments=field("ramp_segments", int, 4),
        )
        if config.integrator not in SimConfig.INTEGRATORS:
            raise ConfigError(
                f"sim.integrator {config.integrator!r} invalid; valid: {SimConfig.INTEGRATORS}"
            )
        if not math.isfinite(config.control_hz) or config.control_hz <= 0:
            raise ConfigError(
                f"sim.control_hz must be a finite number > 0, got {config.control_hz}"
            )
        if not 0 < config.physics_dt <= 0.5 / config.control_hz:
            raise ConfigError("sim.physics_dt must be positive and at most half a control period")
        if config.ramp_segments < 1:
            raise ConfigError("sim.ramp_segments must be at least 1")
        if config.noslip_iterations < 0:
            raise ConfigError("sim.noslip_iterations must be at least 0")
        if config.image_height < 16 or config.image_width < 16:
            raise ConfigError("sim.image_height and sim.image_width must be at least 16")
        return config


_KINDS = {int: "an integer", float: "a finite number"}


def _numeric(value: Any, kind: type) -> bool:
    """Whether `value` (a YAML scalar) is a finite `kind`; `2.0` counts as an integer."""
    if kind is int:
        return isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    return isinstance(value, (int, float)) and math.isfinite(value)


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
    """The composed config, typed; a value no part accepts is a `ConfigError` naming it."""
    raw = compose_config(overrides)
    for group in ("robot", "scene", "sim"):
        if not isinstance(raw.get(group), dict):
            raise ConfigError(f"{group} must be a config group, got {raw.get(group)!r}")
    robot = _typed("robot", RobotConfig.from_dict, raw["robot"])
    scene = _typed("scene", SceneConfig.from_dict, raw["scene"])
    _check_home(robot, scene, raw)
    controller = raw.get("controller", {})
    _typed("controller", _check_controller, controller)
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"seed must be an integer, got {seed!r}")
    return AppConfig(
        robot=robot,
        scene=scene,
        sim=_typed("sim", SimConfig.from_dict, raw["sim"]),
        controller=controller,
        tasks=_typed(
            "scene.tasks",
            lambda arms: load_tasks(list(scene.task_entries), scene, arms),
            tuple(a.name for a in robot.arms),
        ),
        criteria=_typed("criteria", Criteria.from_dict, raw.get("criteria")),
        seed=seed,
        output_dir=str(raw.get("output_dir", "outputs")),
        raw=raw,
    )


_HOMES_CHECKED: set[str] = set()


def _check_home(robot: RobotConfig, scene: SceneConfig, raw: dict[str, Any]) -> None:
    """The robot's home pose is collision-free in the controller's model of this scene (self,
    arm-arm, table and fixtures), else a one-line error naming the overlapping pairs. Checked
    once per robot and scene config in a process (building the capsule model takes ~0.2 s)."""
    key = json.dumps([raw["robot"], raw["scene"]], sort_keys=True, default=str)
    if key in _HOMES_CHECKED:
        return
    from robots.pinocchio_model import RobotKinematics, home_overlaps

    kinematics = RobotKinematics(robot, scene.world_from_table, scene.obstacles())
    overlaps = home_overlaps(kinematics)
    if overlaps:
        more = f" and {len(overlaps) - 6} more" if len(overlaps) > 6 else ""
        raise ConfigError(
            f"robot.home_arm of {robot.name!r} is not collision-free in scene {scene.name!r}: "
            f"{', '.join(overlaps[:6])}{more}; move the home pose or mounts, give a link whose "
            "one capsule is too coarse several (robot.collision.capsules_per_link), or list a "
            "pair that overlaps at every configuration in robot.collision.extra_disabled_pairs"
        )
    _HOMES_CHECKED.add(key)


def _check_controller(raw: dict[str, Any]) -> None:
    """The safety filter's own checks, run here so that a bad `controller.*` override fails
    before any simulator is built (the filter is built inside the environment)."""
    from control.safety_filter_config import SafetyFilterConfig

    SafetyFilterConfig.from_dict(raw)


def _typed(group: str, parse: Callable[[Any], Any], raw: Any) -> Any:
    """`parse(raw)`, with the parsers' complaints about a value or its shape (ValueError,
    TypeError, KeyError, AttributeError) as a `ConfigError`."""
    try:
        return parse(raw)
    except ConfigError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError) as error:
        message = str(error.args[0]) if isinstance(error, KeyError) and error.args else str(error)
        named = message.startswith(group.split(".")[0])
        raise ConfigError(message if named else f"{group}: {message}") from error
