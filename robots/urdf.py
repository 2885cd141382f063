"""Reading a URDF description: package paths, name prefixes, limits and collision geometry.

Both simulator and controller models are built from the same URDF text, so every edit
(prefixing, mesh substitution) happens here once.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robots.transforms import pose_matrix


def package_share_dir(package: str) -> Path:
    """Locate the installed share folder of a robot-description package.

    cmeel packages (example-robot-data) install under `<site-packages>/cmeel.prefix/share`.
    """
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / package
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"robot description package {package!r} not found under any cmeel.prefix/share on "
        "sys.path; install it (e.g. `pip install example-robot-data`)"
    )


def resolve_package_uris(text: str, share_root: Path) -> str:
    """Replace `package://` URIs by absolute paths under the share root."""
    return text.replace("package://", f"{share_root}/")


def prefix_names(urdf_text: str, prefix: str) -> str:
    """Prefix every link and joint name (and the references to them) in a URDF."""
    root = ET.fromstring(urdf_text)
    for element in root.iter():
        if element.tag in ("link", "joint") and "name" in element.attrib:
            element.set("name", prefix + element.get("name"))
        if element.tag in ("parent", "child") and "link" in element.attrib:
            element.set("link", prefix + element.get("link"))
        if element.tag == "mimic" and "joint" in element.attrib:
            element.set("joint", prefix + element.get("joint"))
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class JointLimits:
    lower: float
    upper: float
    velocity: float
    effort: float


def joint_limits(urdf_text: str) -> dict[str, JointLimits]:
    """Position, velocity and effort limits of every limited joint, by name."""
    limits = {}
    for joint in ET.fromstring(urdf_text).iter("joint"):
        limit = joint.find("limit")
        if limit is None:
            continue
        limits[joint.get("name")] = JointLimits(
            lower=float(limit.get("lower", "-inf")),
            upper=float(limit.get("upper", "inf")),
            velocity=float(limit.get("velocity", "inf")),
            effort=float(limit.get("effort", "inf")),
        )
    return limits


def _origin_matrix(element: ET.Element | None) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in element.get("rpy", "0 0 0").split()]
    return pose_matrix(xyz, rpy)


def read_stl_vertices(path: Path) -> np.ndarray:
    """Vertices (N, 3) of a binary or ASCII STL file."""
    data = path.read_bytes()
    if data[:5] == b"solid" and b"facet" in data[:512]:
        rows = [line.split()[1:4] for line in data.decode().splitlines() if "vertex" in line]
        return np.asarray(rows, dtype=float)
    count = int.from_bytes(data[80:84], "little")
    record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    facets = np.frombuffer(data, dtype=record, count=count, offset=84)
    return facets["v"].reshape(-1, 3).astype(float)


def _box_corners(size: list[float]) -> np.ndarray:
    half = np.asarray(size) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return signs * half


def collision_points(urdf_text: str) -> dict[str, np.ndarray]:
    """Points on each link's collision geometry, in the link frame (meshes and boxes).

    Used to fit the controller's capsules to exactly what the simulator collides with.
    """
    points: dict[str, np.ndarray] = {}
    for link in ET.fromstring(urdf_text).iter("link"):
        clouds = []
        for collision in link.findall("collision"):
            transform = _origin_matrix(collision.find("origin"))
            geometry = collision.find("geometry")
            mesh, box = geometry.find("mesh"), geometry.find("box")
            if mesh is not None:
                local = read_stl_vertices(Path(mesh.get("filename")))
                scale = [float(v) for v in mesh.get("scale", "1 1 1").split()]
                local = local * np.asarray(scale)
            elif box is not None:
                local = _box_corners([float(v) for v in box.get("size").split()])
            else:
                continue
            clouds.append(local @ transform[:3, :3].T + transform[:3, 3])
        if clouds:
            points[link.get("name")] = np.concatenate(clouds)
    return points
