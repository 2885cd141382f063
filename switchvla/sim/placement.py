"""Where an object may start a trial: on the table top, clear of what stands on it.

A scenario may fix an object's (x, y, yaw) in the table frame. The simulator takes any pose it
is given, so a pose off the table (the object falls and reads as the policy's drop) or on top
of another object (the lemon already on the plate: a free success) would silently change what
a trial measures. This module says, from the scene's own config, which poses are sound:

- the placeable area is the table top shrunk by the object's footprint radius, so the whole
  footprint rests on the table;
- a fixture or a sliding door's panel (over its whole travel) whose underside is lower than
  the object's top is a keep-out box;
- objects are circles of their footprint radius (as the environment's sampler sees them); a
  fixed object must not overlap another fixed one, nor any spot where an object left to the
  sampler may start (its region, widened by both radii and the sampler's clearance), so
  every seed draws a layout and none puts the two on each other.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from switchvla.sim.scene_config import ObjectConfig, SceneConfig

#: Minimum clearance (m) the environment's sampler keeps between object footprints.
PLACEMENT_CLEARANCE = 0.02


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle in the table frame, seen from above."""

    name: str
    center: tuple[float, float]
    half: tuple[float, float]

    def distance(self, x: float, y: float) -> float:
        """Distance from (x, y) to the rectangle; 0 inside."""
        dx = max(abs(x - self.center[0]) - self.half[0], 0.0)
        dy = max(abs(y - self.center[1]) - self.half[1], 0.0)
        return math.hypot(dx, dy)

    def span(self) -> str:
        (cx, cy), (hx, hy) = self.center, self.half
        return f"x {cx - hx:.3f}..{cx + hx:.3f}, y {cy - hy:.3f}..{cy + hy:.3f}"


def placeable_area(scene: SceneConfig, obj: ObjectConfig) -> Box:
    """Where `obj`'s origin may be so its whole footprint is on the table top."""
    r = obj.footprint_radius
    t = scene.table
    half = (0.5 * t.size[0] - r, 0.5 * t.size[1] - r)
    return Box("table", (float(t.center_xy[0]), float(t.center_xy[1])), half)


def keep_out_boxes(scene: SceneConfig, obj: ObjectConfig) -> tuple[Box, ...]:
    """Fixtures and door panels (swept over their travel) low enough to hit `obj`."""
    top = obj.half_height + obj.top_height
    boxes = []
    for fixture in scene.fixtures:
        if fixture.xyz[2] - 0.5 * fixture.size[2] < top:
            half = (0.5 * fixture.size[0], 0.5 * fixture.size[1])
            boxes.append(Box(fixture.name, (fixture.xyz[0], fixture.xyz[1]), half))
    for door in scene.sliding_doors:
        if door.closed_xyz[2] - 0.5 * door.panel_size[2] < top:
            low, high = door.travel
            mid, reach = 0.5 * (low + high), 0.5 * (high - low)
            center = tuple(door.closed_xyz[i] + door.axis[i] * mid for i in range(2))
            half = tuple(0.5 * door.panel_size[i] + abs(door.axis[i]) * reach for i in range(2))
            boxes.append(Box(door.name, center, half))
    return tuple(boxes)


def _start_region(obj: ObjectConfig) -> Box:
    return Box(obj.name, tuple(obj.region.center), tuple(obj.region.half_extent))


def _pose_text(pose: tuple[float, float, float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in pose) + "]"


def placement_problems(
    scene: SceneConfig, poses: Mapping[str, tuple[float, float, float]]
) -> list[tuple[str, str]]:
    """(object, reason) for every fixed pose in `poses` that is not sound; empty if all are.

    `poses` maps object names of `scene` to finite (x, y, yaw); unknown names are the caller's
    to refuse first. Objects not in `poses` are taken to start anywhere in their regions."""
    problems = []
    names = list(poses)
    for i, name in enumerate(names):
        obj = scene.object(name)
        x, y = float(poses[name][0]), float(poses[name][1])
        r = obj.footprint_radius
        where = _pose_text(poses[name])
        area = placeable_area(scene, obj)
        if area.distance(x, y) > 0.0:
            problems.append(
                (
                    name,
                    f"{where} is off the table: with its footprint (radius {r:.3f} m) on the "
                    f"table top, {name} may start at {area.span()}",
                )
            )
            continue
        for box in keep_out_boxes(scene, obj):
            if box.distance(x, y) < r:
                problems.append((name, f"{where} overlaps {box.name} ({box.span()})"))
        for other in scene.objects:
            if other.name == name:
                continue
            need = r + other.footprint_radius
            if other.name in poses:
                if names.index(other.name) < i:
                    continue  # the pair was checked from the other side
                ox, oy = float(poses[other.name][0]), float(poses[other.name][1])
                apart = math.hypot(x - ox, y - oy)
                if apart < need:
                    problems.append(
                        (
                            name,
                            f"{where} overlaps {other.name} at {_pose_text(poses[other.name])}: "
                            f"centres {apart:.3f} m apart, their footprints need {need:.3f} m",
                        )
                    )
            else:
                region = _start_region(other)
                need += PLACEMENT_CLEARANCE
                if region.distance(x, y) < need:
                    problems.append(
                        (
                            name,
                            f"{where} overlaps where {other.name} may start ({region.span()}, "
                            f"footprints need {need:.3f} m between centres); move it, or fix "
                            f"{other.name}'s pose too",
                        )
                    )
    return problems
