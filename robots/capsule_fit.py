"""Fit a capsule that covers a point cloud, for fast and conservative collision distances.

The axis is, among the principal directions of the points and the frame's own axes, the one
giving the smallest capsule volume; the radius is the largest distance of a point
to that axis; each end of the segment is pulled in as far as the spherical cap still covers every
point: for a point at axial position p and radial distance d, the lower end may be at most
p + sqrt(r^2 - d^2) and the upper end at least p - sqrt(r^2 - d^2).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Capsule:
    """A capsule in a link frame: the segment from `a` to `b`, swept by a sphere of `radius`."""

    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))


def _capsule_along(points: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> Capsule:
    centered = points - origin
    axial = centered @ axis
    radial = np.linalg.norm(centered - np.outer(axial, axis), axis=1)
    radius = float(radial.max())
    cap = np.sqrt(np.maximum(radius**2 - radial**2, 0.0))
    low = float(np.min(axial + cap))
    high = float(np.max(axial - cap))
    if low > high:  # a nearly spherical cloud: a single sphere covers it
        low = high = 0.5 * (low + high)
    return Capsule(a=origin + low * axis, b=origin + high * axis, radius=radius)


def _volume(capsule: Capsule) -> float:
    r = capsule.radius
    return np.pi * r**2 * capsule.length + 4.0 / 3.0 * np.pi * r**3


def fit_capsule(points: np.ndarray, padding: float = 0.0) -> Capsule:
    """The smallest covering capsule of `points` (N, 3) over the candidate axes, radius + padding.

    The axis passes through the centre of the points' bounding box, which hugs asymmetric links
    better than the centroid.
    """
    points = np.asarray(points, dtype=float)
    origin = 0.5 * (points.min(axis=0) + points.max(axis=0))
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
    candidates = [*vt, *np.eye(3)]
    best = min((_capsule_along(points, origin, axis) for axis in candidates), key=_volume)
    return Capsule(a=best.a, b=best.b, radius=best.radius + padding)


def point_segment_distance(points: np.ndarray, capsule: Capsule) -> np.ndarray:
    """Distance of each point to the capsule's axis segment (for tests of coverage)."""
    ab = capsule.b - capsule.a
    denom = max(float(ab @ ab), 1e-12)
    t = np.clip((points - capsule.a) @ ab / denom, 0.0, 1.0)
    closest = capsule.a + np.outer(t, ab)
    return np.linalg.norm(points - closest, axis=1)


def fit_capsules(points: np.ndarray, count: int, padding: float = 0.0) -> list[Capsule]:
    """`count` capsules that together cover `points`: the cloud cut into slabs of equal length
    along the single best capsule's axis, each slab covered by its own smallest capsule.

    A link whose one capsule is too coarse (an elbow housing beside its upper arm: capsules
    that overlap where the meshes do not) gets several. Every point lies in some slab, so the
    union covers the cloud; each slab's capsule is at most as fat as the whole link's.
    """
    if count < 1:
        raise ValueError(f"capsule count must be at least 1, got {count}")
    points = np.asarray(points, dtype=float)
    whole = fit_capsule(points)
    if count == 1 or whole.length == 0.0:
        return [Capsule(a=whole.a, b=whole.b, radius=whole.radius + padding)]
    axis = (whole.b - whole.a) / whole.length
    axial = points @ axis
    edges = np.linspace(axial.min(), axial.max(), count + 1)
    capsules = []
    for low, high in itertools.pairwise(edges):
        slab = points[(axial >= low) & (axial <= high)]
        if len(slab) >= 2:
            capsules.append(fit_capsule(slab, padding=padding))
    return capsules
