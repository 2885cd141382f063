"""Typed scene records: the table, static fixtures, sliding doors, objects and zones."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robots.description import camera_fields, field_overrides
from robots.obstacles import BoxObstacle

#: Object shapes; `size` means: box half-extents (x, y, z); cylinder (radius, half-height);
#: ellipsoid semi-axes; sphere (radius,); plate (radius, base half-height, rim height,
#: rim thickness): a disc with a raised rim that a gripper can pinch.
SHAPES = ("box", "cylinder", "ellipsoid", "sphere", "plate")


@dataclass(frozen=True)
class TableConfig:
    size: tuple[float, float, float]
    center_xy: tuple[float, float]
    height: float
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class CameraConfig:
    """The scene's fixed camera: position and look-at point in the table-top frame, vertical
    field of view in degrees. Datasets and checkpoints record it, as the wrist mount: a policy
    is only valid for the view it was trained on."""

    xyz: tuple[float, float, float]
    lookat: tuple[float, float, float]
    fovy: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "xyz": [float(v) for v in self.xyz],
            "lookat": [float(v) for v in self.lookat],
            "fovy": float(self.fovy),
        }

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> CameraConfig:
        camera = CameraConfig(**camera_fields(raw, "top camera", vectors=("xyz", "lookat")))
        if np.allclose(camera.xyz, camera.lookat):
            raise ValueError(f"top camera xyz and lookat coincide: {list(camera.xyz)}")
        return camera

    def overrides(self, key: str = "scene.top_camera") -> list[str]:
        """Hydra overrides that set `key` to this camera."""
        return field_overrides(key, self.to_dict())


@dataclass(frozen=True)
class FixtureConfig:
    name: str
    size: tuple[float, float, float]
    xyz: tuple[float, float, float]
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class SlidingDoorConfig:
    name: str
    panel_size: tuple[float, float, float]
    closed_xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    travel: tuple[float, float]
    damping: float
    handle_size: tuple[float, float, float]
    handle_offset: tuple[float, float, float]
    rgba: tuple[float, ...]
    handle_rgba: tuple[float, ...]
    grasp_pitch: float = 0.0  # rad the approach to the handle is pitched down from level


@dataclass(frozen=True)
class Region:
    """Where an object starts: centre +- half_extent in x, y (table frame), yaw range (rad)."""

    center: tuple[float, float]
    half_extent: tuple[float, float]
    yaw: tuple[float, float]

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        x, y = np.asarray(self.center) + rng.uniform(-1, 1, 2) * np.asarray(self.half_extent)
        return float(x), float(y), float(rng.uniform(*self.yaw))


@dataclass(frozen=True)
class ObjectConfig:
    name: str
    shape: str
    size: tuple[float, ...]
    mass: float
    rgba: tuple[float, ...]
    region: Region

    @property
    def half_height(self) -> float:
        """Height of the object's origin above the table when resting upright."""
        if self.shape == "sphere":
            return float(self.size[0])
        if self.shape == "plate":
            return float(self.size[1])
        return float(self.size[-1])

    @property
    def top_height(self) -> float:
        """Height of the object's top above its origin when upright."""
        if self.shape == "plate":
            return float(self.size[1] + self.size[2])
        return self.half_height

    @property
    def footprint_radius(self) -> float:
        """Radius of a circle around the object's origin that covers it seen from above."""
        if self.shape == "box":
            return float(np.hypot(self.size[0], self.size[1]))
        return float(self.size[0])


@dataclass(frozen=True)
class ZoneConfig:
    name: str
    size: tuple[float, float]
    xy: tuple[float, float]
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class SceneConfig:
    name: str
    table: TableConfig
    top_camera: CameraConfig
    fixtures: tuple[FixtureConfig, ...]
    sliding_doors: tuple[SlidingDoorConfig, ...]
    objects: tuple[ObjectConfig, ...]
    zones: tuple[ZoneConfig, ...]
    task_entries: tuple[dict, ...] = ()  # typed by switchvla.tasks.spec.load_tasks

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> SceneConfig:
        name = raw.get("name", "?")
        try:
            objects = []
            for obj_name, obj in raw["objects"].items():
                if obj["shape"] not in SHAPES:
                    raise ValueError(
                        f"scene {name!r}: objects.{obj_name}.shape {obj['shape']!r} invalid; "
                        f"valid: {SHAPES}"
                    )
                region = obj["region"]
                objects.append(
                    ObjectConfig(
                        name=obj_name,
                        shape=obj["shape"],
                        size=tuple(float(v) for v in obj["size"]),
                        mass=float(obj["mass"]),
                        rgba=tuple(obj["rgba"]),
                        region=Region(
                            center=tuple(region["center"]),
                            half_extent=tuple(region["half_extent"]),
                            yaw=tuple(region["yaw"]),
                        ),
                    )
                )
            return SceneConfig(
                name=name,
                table=TableConfig(
                    size=tuple(raw["table"]["size"]),
                    center_xy=tuple(raw["table"]["center_xy"]),
                    height=float(raw["table"]["height"]),
                    rgba=tuple(raw["table"]["rgba"]),
                ),
                top_camera=CameraConfig.from_dict(dict(raw["top_camera"])),
                fixtures=tuple(FixtureConfig(**f) for f in raw.get("fixtures", [])),
                sliding_doors=tuple(SlidingDoorConfig(**d) for d in raw.get("sliding_doors", [])),
                objects=tuple(objects),
                zones=tuple(ZoneConfig(**z) for z in raw.get("zones", [])),
                task_entries=tuple(dict(t) for t in raw.get("tasks", [])),
            )
        except KeyError as missing:
            raise ValueError(f"scene {name!r} lacks field {missing}") from None
        except TypeError as error:
            raise ValueError(f"scene {name!r}: {error}") from None

    def object(self, name: str) -> ObjectConfig:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise ValueError(f"unknown object {name!r}; valid: {[o.name for o in self.objects]}")

    def zone(self, name: str) -> ZoneConfig:
        for zone in self.zones:
            if zone.name == name:
                return zone
        raise ValueError(f"unknown zone {name!r}; valid: {[z.name for z in self.zones]}")

    def door(self, name: str) -> SlidingDoorConfig:
        for door in self.sliding_doors:
            if door.name == name:
                return door
        raise ValueError(f"unknown door {name!r}; valid: {[d.name for d in self.sliding_doors]}")

    @property
    def world_from_table(self) -> np.ndarray:
        """The table-top frame in the world: the floor is at z = 0, the table top at its height."""
        transform = np.eye(4)
        transform[2, 3] = self.table.height
        return transform

    def obstacles(self) -> tuple[BoxObstacle, ...]:
        """Static boxes for the controller's collision model, in the world frame."""
        t, h = self.table, self.table.height
        table = BoxObstacle("table", t.size, (t.center_xy[0], t.center_xy[1], h - 0.5 * t.size[2]))
        fixtures = (
            BoxObstacle(f.name, f.size, (f.xyz[0], f.xyz[1], f.xyz[2] + h)) for f in self.fixtures
        )
        return (table, *fixtures)
