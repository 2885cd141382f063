"""Reading a URDF description: package paths, name prefixes, limits and collision geometry.

Both simulator and controller models are built from the same URDF text, so every edit
(prefixing, mesh substitution) happens here once.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robots.transforms import pose_matrix
from switchvla.errors import ConfigError

#: Where robot configs keep descriptions of their own (composed URDFs, gripper URDFs).
ASSETS_DIR = Path(__file__).resolve().parents[1] / "configs" / "robot" / "assets"

#: Mesh formats MuJoCo compiles and the capsule fitter reads itself. Others (DAE) are converted
#: to OBJ through coal's assimp loader, the mesh library Pinocchio's packages ship.
NATIVE_MESH_FORMATS = (".stl", ".obj")
CONVERTED_MESH_FORMATS = (".dae",)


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


def resolve_named_package_uris(text: str) -> str:
    """Replace each `package://<name>/...` by the installed share folder of `<name>`: a
    description outside a package (under configs/robot/assets) may still use package meshes."""
    return re.sub(r"package://([^/\"']+)/", lambda m: f"{package_share_dir(m.group(1))}/", text)


def description_path(path: str, package: str | None, where: str) -> Path:
    """A URDF/SRDF path as a config gives it: absolute, relative to the package's share
    folder, or relative to configs/robot/assets; the error names `where` and what was tried."""
    candidate = Path(path).expanduser()
    tried: list[Path] = []
    if candidate.is_absolute():
        tried.append(candidate)
    else:
        if package is not None:
            tried.append(package_share_dir(package) / candidate)
        tried.append(ASSETS_DIR / candidate)
    for option in tried:
        if option.is_file():
            return option
    raise ConfigError(f"{where}: {path!r} not found; looked at {[str(t) for t in tried]}")


def joint_types(urdf_text: str) -> dict[str, str]:
    """Every joint's type (revolute, prismatic, fixed, ...), by name."""
    return {j.get("name"): j.get("type") for j in ET.fromstring(urdf_text).iter("joint")}


def link_names(urdf_text: str) -> set[str]:
    return {link.get("name") for link in ET.fromstring(urdf_text).iter("link")}


def attach_urdf(
    arm_text: str,
    gripper_text: str,
    *,
    parent: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float],
) -> str:
    """The arm URDF with the gripper URDF's tree fixed on link `parent` at `xyz`/`rpy`."""
    arm, gripper = ET.fromstring(arm_text), ET.fromstring(gripper_text)
    arm_links = {link.get("name") for link in arm.iter("link")}
    if parent not in arm_links:
        raise ConfigError(
            f"robot.gripper.mount.parent: {parent!r} is not a link of the arm; "
            f"links: {sorted(arm_links)}"
        )
    children = {c.get("link") for c in gripper.iter("child")}
    links = [link.get("name") for link in gripper.findall("link")]
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ConfigError(f"robot.gripper.mount.urdf must have one root link, found {roots}")
    names = {e.get("name") for e in arm if e.tag in ("link", "joint")}
    clash = sorted(names & {e.get("name") for e in gripper if e.tag in ("link", "joint")})
    if clash:
        raise ConfigError(f"robot.gripper.mount.urdf reuses the arm's names {clash}")
    known_materials = {m.get("name") for m in arm.findall("material")}
    for element in gripper:
        if element.tag == "material" and element.get("name") in known_materials:
            continue
        if element.tag in ("link", "joint", "material"):
            arm.append(element)
    joint = ET.SubElement(arm, "joint", name=f"{roots[0]}_mount", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=roots[0])
    ET.SubElement(
        joint,
        "origin",
        xyz=" ".join(repr(float(v)) for v in xyz),
        rpy=" ".join(repr(float(v)) for v in rpy),
    )
    return ET.tostring(arm, encoding="unicode")


def mesh_files(urdf_text: str) -> list[str]:
    return [m.get("filename") for m in ET.fromstring(urdf_text).iter("mesh")]


def check_mesh_formats(urdf_text: str) -> None:
    """Every mesh (after `convert_meshes`) exists and is STL or OBJ: one line naming the file."""
    for filename in mesh_files(urdf_text):
        path = Path(filename)
        suffix = path.suffix.lower()
        if suffix not in NATIVE_MESH_FORMATS:
            raise ConfigError(
                f"robot mesh {filename}: format {suffix or '(none)'} is not supported; valid: "
                f"{list(NATIVE_MESH_FORMATS + CONVERTED_MESH_FORMATS)} (add a "
                "robot.mesh_substitutions entry to use another file)"
            )
        if not path.is_file():
            raise ConfigError(f"robot mesh {filename} not found")


def convert_meshes(urdf_text: str) -> str:
    """`urdf_text` with every DAE mesh replaced by an OBJ copy (through coal's assimp loader,
    cached by content hash): MuJoCo reads STL and OBJ only, and misreads a DAE as a broken
    STL (`buffer is smaller than requested size`)."""
    root = ET.fromstring(urdf_text)
    changed = False
    for mesh in root.iter("mesh"):
        path = Path(mesh.get("filename"))
        if path.suffix.lower() in CONVERTED_MESH_FORMATS and path.is_file():
            mesh.set("filename", str(_obj_copy(path)))
            changed = True
    return ET.tostring(root, encoding="unicode") if changed else urdf_text


def _obj_copy(path: Path) -> Path:
    try:
        import coal
    except ImportError:  # pragma: no cover - coal comes with pin
        raise ConfigError(
            f"robot mesh {path}: reading {path.suffix} needs coal (assimp); install pin or "
            "substitute an STL/OBJ file in robot.mesh_substitutions"
        ) from None
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "switchvla" / "meshes"
    target = cache / f"{path.stem}-{digest}.obj"
    if target.is_file():
        return target
    try:
        model = coal.MeshLoader().load(str(path), np.ones(3))
    except Exception as error:  # assimp reports unreadable files as runtime errors
        raise ConfigError(f"robot mesh {path}: cannot be read ({error})") from None
    vertices = np.asarray(model.vertices())
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices]
    for i in range(model.num_tris):
        t = model.tri_indices(i)
        lines.append(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}")
    cache.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, target)
    return target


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


def read_obj_vertices(path: Path) -> np.ndarray:
    """Vertices (N, 3) of a Wavefront OBJ file."""
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.asarray(rows, dtype=float)


def read_mesh_vertices(path: Path) -> np.ndarray:
    """Vertices of an STL or OBJ file (others through `convert_meshes` first)."""
    suffix = path.suffix.lower()
    if suffix == ".stl":
        return read_stl_vertices(path)
    if suffix == ".obj":
        return read_obj_vertices(path)
    raise ConfigError(
        f"robot mesh {path}: format {suffix} is not supported; valid: {list(NATIVE_MESH_FORMATS)}"
    )


def _cylinder_points(radius: float, length: float, count: int = 64) -> np.ndarray:
    """Both rim circles of a URDF cylinder (axis z): they span its convex hull."""
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    ring = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
    # Chords between samples cut inside the circle: scale out so the polygon covers it.
    ring /= np.cos(np.pi / count)
    ends = [np.column_stack([ring, np.full(count, h)]) for h in (-0.5 * length, 0.5 * length)]
    return np.concatenate(ends)


def _sphere_points(radius: float, count: int = 200) -> np.ndarray:
    """Points on a sphere (a Fibonacci lattice), pushed out slightly to cover it."""
    i = np.arange(count) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / count)
    azimuth = np.pi * (1.0 + 5.0**0.5) * i
    unit = np.column_stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)]
    )
    return 1.02 * radius * unit


def _box_corners(size: list[float]) -> np.ndarray:
    half = np.asarray(size) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return signs * half


def collision_points(urdf_text: str) -> dict[str, np.ndarray]:
    """Points on each link's collision geometry, in the link frame (meshes, boxes, cylinders
    and spheres; anything else is refused rather than left out of the collision model).

    Used to fit the controller's capsules to exactly what the simulator collides with.
    """
    points: dict[str, np.ndarray] = {}
    for link in ET.fromstring(urdf_text).iter("link"):
        clouds = []
        for collision in link.findall("collision"):
            transform = _origin_matrix(collision.find("origin"))
            geometry = collision.find("geometry")
            mesh, box = geometry.find("mesh"), geometry.find("box")
            cylinder, sphere = geometry.find("cylinder"), geometry.find("sphere")
            if mesh is not None:
                local = read_mesh_vertices(Path(mesh.get("filename")))
                scale = [float(v) for v in mesh.get("scale", "1 1 1").split()]
                local = local * np.asarray(scale)
            elif box is not None:
                local = _box_corners([float(v) for v in box.get("size").split()])
            elif cylinder is not None:
                local = _cylinder_points(
                    float(cylinder.get("radius")), float(cylinder.get("length"))
                )
            elif sphere is not None:
                local = _sphere_points(float(sphere.get("radius")))
            else:
                shape = [child.tag for child in geometry]
                raise ConfigError(
                    f"robot link {link.get('name')!r}: collision geometry {shape} is not "
                    "supported; valid: mesh, box, cylinder, sphere"
                )
            clouds.append(local @ transform[:3, :3].T + transform[:3, 3])
        if clouds:
            points[link.get("name")] = np.concatenate(clouds)
    return points
