"""The robot description: one typed record per robot config, the source of both models.

Nothing robot-specific lives in code: link, joint and frame names, mounts, gains, cameras and
collision settings all come from `configs/robot/<name>.yaml`.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from robots.identity import MountIdentity, RobotIdentity, command_layout
from robots.transforms import pose_matrix
from robots.urdf import (
    JointLimits,
    attach_urdf,
    check_mesh_formats,
    convert_meshes,
    description_path,
    joint_limits,
    joint_types,
    link_names,
    package_share_dir,
    prefix_names,
    resolve_named_package_uris,
    resolve_package_uris,
)
from switchvla.errors import ConfigError

#: Order of the blocks of every command and state vector: all arm joints arm by arm, then one
#: gripper value per arm, in the same arm order. For the dual Panda that is 7 + 7 + 1 + 1 = 16.
COMMAND_ORDER = ("arm joints, arm by arm", "one gripper value per arm")


@dataclass(frozen=True)
class ArmMount:
    name: str
    prefix: str
    base_xyz: tuple[float, float, float]
    base_rpy: tuple[float, float, float]

    @property
    def base_matrix(self) -> np.ndarray:
        return pose_matrix(self.base_xyz, self.base_rpy)


#: Gripper joint types the command map understands (one actuated joint, mimics follow).
GRIPPER_JOINT_TYPES = ("prismatic", "revolute")


@dataclass(frozen=True)
class GraspGeometry:
    """How the gripper takes things, in its own terms: the expert, the labelers, the regrasp
    and the judge read these rather than assuming the Panda's hand.

    Openings are in gripper command units (the actuated joint's position, as the config's
    `command_units` says); heights and margins in metres."""

    #: Directions of the TCP frame (unit axes in that frame) that point along the approach and
    #: along which the fingers close; the expert plans in a frame with z = approach, y = closing.
    approach_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    closing_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    #: Lowest TCP height above the table for a top grasp (the fitted finger capsules plus the
    #: IK's clearance from the table).
    min_height: float = 0.034
    #: Opening beyond an object's half-width (per finger) when letting go of it, in metres.
    release_margin: float = 0.015
    #: At or below this opening the gripper is shut on nothing; at or above `open_threshold`
    #: it is open (the gripper labeler's and the VLM filter's thresholds).
    empty_closed: float = 0.003
    open_threshold: float = 0.037

    @property
    def tcp_from_grasp(self) -> np.ndarray:
        """Rotation whose columns are the planning frame's x, y (closing), z (approach) axes
        in the TCP frame; the identity when the TCP frame already is that frame."""
        z = np.asarray(self.approach_axis, dtype=float)
        y = np.asarray(self.closing_axis, dtype=float)
        return np.column_stack([np.cross(y, z), y, z])


@dataclass(frozen=True)
class GripperConfig:
    """One actuated joint (prismatic or revolute) plus mimic joints, on the arm's flange.

    Commands are the actuated joint's position (`command_units`); `normalised` and `command`
    map them to and from 0 closed .. 1 open over [`closed`, `open`] (by default the joint's
    range), so tools that speak in fractions need no knowledge of the units."""

    joint: str
    mimic_joints: tuple[str, ...]
    kp: float
    force_limit: float
    pad_friction: tuple[float, float, float]
    finger_links: tuple[str, ...] = ()
    hand_frame: str = ""
    tcp_frame: str = ""
    command_units: str = "m"
    closed: float | None = None  # joint position when closed; None: the joint's lower limit
    open: float | None = None  # joint position when open; None: the joint's upper limit
    grasp: GraspGeometry = field(default_factory=GraspGeometry)
    #: An optional separate description attached to the arm's flange (see `GripperMount`).
    mount: GripperMount | None = None

    def normalised(self, command: np.ndarray | float, limits: JointLimits) -> np.ndarray:
        """0 closed .. 1 open, from the joint position."""
        closed, opened = self.range(limits)
        return (np.asarray(command, dtype=float) - closed) / (opened - closed)

    def command(self, fraction: np.ndarray | float, limits: JointLimits) -> np.ndarray:
        """The joint position for a 0 closed .. 1 open fraction."""
        closed, opened = self.range(limits)
        return closed + np.asarray(fraction, dtype=float) * (opened - closed)

    def range(self, limits: JointLimits) -> tuple[float, float]:
        """(closed, open) joint positions."""
        closed = limits.lower if self.closed is None else self.closed
        opened = limits.upper if self.open is None else self.open
        return float(closed), float(opened)


@dataclass(frozen=True)
class GripperMount:
    """A gripper description (URDF, optional SRDF) fixed on the arm's `parent` link at
    `xyz`/`rpy`; its root link is the URDF's first link without a parent joint."""

    urdf: str
    parent: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    package: str | None = None
    srdf: str | None = None


@dataclass(frozen=True)
class ActuatorConfig:
    kp: tuple[float, ...]
    dampratio: float
    armature: float


@dataclass(frozen=True)
class CameraMount:
    """Where a camera sits on a robot body (URDF xyz/rpy; MuJoCo looks along its -z) and its
    vertical field of view in degrees. Datasets and checkpoints record it: a policy is only
    valid for the views it was trained on."""

    body: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    fovy: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "body": self.body,
            "xyz": [float(v) for v in self.xyz],
            "rpy": [float(v) for v in self.rpy],
            "fovy": float(self.fovy),
        }

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> CameraMount:
        return CameraMount(
            **camera_fields(raw, "camera mount", strings=("body",), vectors=("xyz", "rpy"))
        )

    def overrides(self, key: str = "robot.wrist_camera") -> list[str]:
        """Hydra overrides that set `key` to this mount."""
        return field_overrides(key, self.to_dict())


def camera_fields(
    raw: dict[str, Any], what: str, *, vectors: tuple[str, ...], strings: tuple[str, ...] = ()
) -> dict[str, Any]:
    """A recorded camera's fields, checked: `strings`, 3-vectors `vectors` and a vertical field
    of view `fovy` in (0, 180) degrees; errors name `what` and the field."""
    needed = (*strings, *vectors, "fovy")
    unknown = sorted(set(raw) - set(needed))
    missing = [name for name in needed if name not in raw]
    if unknown or missing:
        raise ValueError(
            f"{what} lacks {missing} / has unknown {unknown}; needs {', '.join(needed)}"
        )
    values: dict[str, Any] = {name: str(raw[name]) for name in strings}
    for name in vectors:
        values[name] = tuple(float(v) for v in raw[name])
        if len(values[name]) != 3:
            raise ValueError(f"{what} {name} needs 3 values, got {list(values[name])}")
    values["fovy"] = float(raw["fovy"])
    if not 0.0 < values["fovy"] < 180.0:
        raise ValueError(f"{what} fovy {values['fovy']} must lie in (0, 180) degrees")
    return values


def field_overrides(key: str, values: dict[str, Any]) -> list[str]:
    """`{"xyz": [0.1, 0, 1]}` under `key` -> `["key.xyz=[0.1,0.0,1.0]"]`: hydra overrides that
    reproduce a recorded record exactly (floats by repr, lists without spaces)."""

    def text(value: Any) -> str:
        if isinstance(value, (list, tuple)):
            return "[" + ",".join(text(v) for v in value) + "]"
        return repr(value) if isinstance(value, float) else str(value)

    return [f"{key}.{name}={text(value)}" for name, value in values.items()]


@dataclass(frozen=True)
class CollisionConfig:
    capsule_padding: float
    environment_exempt_links: tuple[str, ...]
    extra_disabled_pairs: tuple[tuple[str, str], ...] = ()
    #: Capsules fitted to a link's collision geometry where one is too coarse (link name, in
    #: the arm's URDF, to a count >= 1; the rest get one): `robots.capsule_fit.fit_capsules`.
    capsules_per_link: dict[str, int] = field(default_factory=dict)


def _capsule_counts(raw: Any) -> dict[str, int]:
    """`collision.capsules_per_link`: link name -> a whole number of capsules >= 1."""
    if not isinstance(raw, dict):
        raise ConfigError(
            f"robot.collision.capsules_per_link: a mapping link -> count, got {raw!r}"
        )
    counts = {}
    for link, count in raw.items():
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ConfigError(
                f"robot.collision.capsules_per_link.{link}: a whole number >= 1, got {count!r}"
            )
        counts[str(link)] = count
    return counts


@dataclass(frozen=True)
class RobotConfig:
    name: str
    package: str | None
    urdf: str
    srdf: str | None
    mesh_substitutions: dict[str, str]
    arm_joints: tuple[str, ...]
    gripper: GripperConfig
    arms: tuple[ArmMount, ...]
    home_arm: tuple[float, ...]
    home_gripper: float
    actuator: ActuatorConfig
    wrist_camera: CameraMount
    collision: CollisionConfig
    arm_acceleration_limit: tuple[float, ...] = ()
    colors: dict[str, tuple[float, ...]] = field(default_factory=dict)

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> RobotConfig:
        """Build from a plain (hydra/OmegaConf-resolved) dict, naming any missing field."""
        try:
            arms = tuple(
                ArmMount(
                    name=name,
                    prefix=str(mount["prefix"]),
                    base_xyz=tuple(mount["base_xyz"]),
                    base_rpy=tuple(mount["base_rpy"]),
                )
                for name, mount in raw["arms"].items()
            )
            collision = raw["collision"]
            config = RobotConfig(
                name=raw["name"],
                package=raw.get("package"),
                urdf=raw["urdf"],
                srdf=raw.get("srdf"),
                mesh_substitutions=dict(raw.get("mesh_substitutions", {})),
                arm_joints=tuple(raw["arm_joints"]),
                gripper=_gripper_from_dict(raw),
                arms=arms,
                home_arm=tuple(float(v) for v in raw["home_arm"]),
                home_gripper=float(raw["home_gripper"]),
                actuator=ActuatorConfig(
                    kp=tuple(float(v) for v in raw["actuator"]["kp"]),
                    dampratio=float(raw["actuator"]["dampratio"]),
                    armature=float(raw["actuator"]["armature"]),
                ),
                wrist_camera=CameraMount.from_dict(raw["wrist_camera"]),
                collision=CollisionConfig(
                    capsule_padding=float(collision["capsule_padding"]),
                    environment_exempt_links=tuple(collision.get("environment_exempt_links", ())),
                    extra_disabled_pairs=tuple(
                        tuple(pair) for pair in collision.get("extra_disabled_pairs", ())
                    ),
                    capsules_per_link=_capsule_counts(collision.get("capsules_per_link") or {}),
                ),
                arm_acceleration_limit=tuple(float(v) for v in raw["arm_acceleration_limit"]),
                colors={k: tuple(v) for k, v in raw.get("colors", {}).items()},
            )
        except KeyError as missing:
            raise ConfigError(
                f"robot config {raw.get('name', '?')!r} lacks field {missing}"
            ) from None
        config.validate()
        return config

    def validate(self) -> None:
        """Refuse, with one line naming the field, what would crash or mislead later."""
        n = len(self.arm_joints)
        if len(self.actuator.kp) != n:
            raise ConfigError(f"robot.actuator.kp has {len(self.actuator.kp)} values, expected {n}")
        if len(self.arm_acceleration_limit) != n:
            raise ConfigError(
                f"robot.arm_acceleration_limit has {len(self.arm_acceleration_limit)} values, "
                f"expected {n}"
            )
        if len(self.home_arm) != n:
            raise ConfigError(f"robot.home_arm has {len(self.home_arm)} values, expected {n}")
        if not self.arms:
            raise ConfigError("robot.arms must name at least one arm")
        names = self.joint_limits
        for joint in self.arm_joints:
            if joint not in names:
                raise ConfigError(
                    f"robot.arm_joints: {joint!r} is not a movable joint of the URDF; "
                    f"movable: {sorted(names)}"
                )
        self._validate_gripper()
        check_mesh_formats(self.urdf_text)

    def _validate_gripper(self) -> None:
        grip = self.gripper
        types = joint_types(self.urdf_text)
        for field_name, joint in (
            ("robot.gripper.joint", grip.joint),
            *(("robot.gripper.mimic_joints", j) for j in grip.mimic_joints),
        ):
            kind = types.get(joint)
            if kind is None:
                raise ConfigError(
                    f"{field_name}: {joint!r} is not a joint of the URDF; joints: {sorted(types)}"
                )
            if kind not in GRIPPER_JOINT_TYPES:
                raise ConfigError(
                    f"{field_name}: {joint!r} is a {kind} joint; a gripper joint must be one of "
                    f"{list(GRIPPER_JOINT_TYPES)} (with a <limit>)"
                )
            if joint not in self.joint_limits:
                raise ConfigError(f"{field_name}: {joint!r} has no <limit> in the URDF")
        links = link_names(self.urdf_text)
        for field_name, link in (
            ("robot.gripper.hand_frame", grip.hand_frame),
            ("robot.gripper.tcp_frame", grip.tcp_frame),
            *(("robot.gripper.finger_links", f) for f in grip.finger_links),
        ):
            if link not in links:
                raise ConfigError(f"{field_name}: {link!r} is not a link of the URDF")
        if not grip.finger_links:
            raise ConfigError("robot.gripper.finger_links must name the finger links")
        limits = self.joint_limits[grip.joint]
        closed, opened = grip.range(limits)
        inside = limits.lower <= min(closed, opened) and max(closed, opened) <= limits.upper
        if closed == opened or not inside:
            raise ConfigError(
                f"robot.gripper closed/open ({closed}, {opened}) must differ and lie in the "
                f"joint's range [{limits.lower}, {limits.upper}]"
            )
        g = grip.grasp
        approach, closing = np.asarray(g.approach_axis), np.asarray(g.closing_axis)
        if not (
            np.isclose(np.linalg.norm(approach), 1.0)
            and np.isclose(np.linalg.norm(closing), 1.0)
            and abs(float(approach @ closing)) < 1e-9
        ):
            raise ConfigError(
                "robot.gripper.grasp.approach_axis and closing_axis must be orthogonal unit "
                f"vectors, got {list(g.approach_axis)} and {list(g.closing_axis)}"
            )
        if not limits.lower <= self.home_gripper <= limits.upper:
            raise ConfigError(
                f"robot.home_gripper {self.home_gripper} outside the gripper joint's range "
                f"[{limits.lower}, {limits.upper}]"
            )

    # --- the parts named by the config -------------------------------------------------------
    @property
    def finger_links(self) -> tuple[str, ...]:
        return self.gripper.finger_links

    @property
    def hand_frame(self) -> str:
        return self.gripper.hand_frame

    @property
    def tcp_frame(self) -> str:
        return self.gripper.tcp_frame

    @property
    def grasp(self) -> GraspGeometry:
        return self.gripper.grasp

    @property
    def gripper_range(self) -> tuple[float, float]:
        """(closed, open) gripper commands, in the gripper's command units."""
        return self.gripper.range(self.joint_limits[self.gripper.joint])

    # --- derived -----------------------------------------------------------------------------
    @cached_property
    def share_dir(self) -> Path | None:
        """The arm package's share folder; None when the config names no package."""
        return None if self.package is None else package_share_dir(self.package)

    @cached_property
    def urdf_path(self) -> Path:
        return description_path(self.urdf, self.package, "robot.urdf")

    @cached_property
    def urdf_text(self) -> str:
        """The arm URDF (with the gripper attached when it is a separate description), with
        absolute mesh paths and the configured mesh substitutions."""
        text = self._resolved(self.urdf_path, self.package)
        mount = self.gripper.mount
        if mount is not None:
            gripper_path = description_path(mount.urdf, mount.package, "robot.gripper.mount.urdf")
            text = attach_urdf(
                text,
                self._resolved(gripper_path, mount.package),
                parent=mount.parent,
                xyz=mount.xyz,
                rpy=mount.rpy,
            )
        for old, new in self.mesh_substitutions.items():
            text = text.replace(old, new)
        return convert_meshes(text)

    def _resolved(self, path: Path, package: str | None) -> str:
        text = path.read_text()
        if package is not None:  # the historical form, kept byte for byte
            text = resolve_package_uris(text, package_share_dir(package).parent)
        return resolve_named_package_uris(text)

    def arm_urdf_text(self, arm: ArmMount) -> str:
        return prefix_names(self.urdf_text, arm.prefix)

    @cached_property
    def joint_limits(self) -> dict[str, JointLimits]:
        return joint_limits(self.urdf_text)

    @cached_property
    def srdf_disabled_pairs(self) -> tuple[tuple[str, str], ...]:
        pairs: list[tuple[str, str]] = []
        sources = [(self.srdf, self.package, "robot.srdf")]
        if self.gripper.mount is not None:
            mount = self.gripper.mount
            sources.append((mount.srdf, mount.package, "robot.gripper.mount.srdf"))
        for srdf, package, where in sources:
            if srdf is None:
                continue
            root = ET.fromstring(description_path(srdf, package, where).read_text())
            pairs += [(e.get("link1"), e.get("link2")) for e in root.iter("disable_collisions")]
        return tuple(pairs) + tuple(self.collision.extra_disabled_pairs)

    # --- the command layout ------------------------------------------------------------------
    @property
    def arm_dof(self) -> int:
        return len(self.arm_joints)

    @property
    def n_arms(self) -> int:
        return len(self.arms)

    @property
    def command_dim(self) -> int:
        return self.n_arms * (self.arm_dof + 1)

    def arm_slice(self, arm_index: int) -> slice:
        return slice(arm_index * self.arm_dof, (arm_index + 1) * self.arm_dof)

    def gripper_index(self, arm_index: int) -> int:
        return self.n_arms * self.arm_dof + arm_index

    @property
    def gripper_indices(self) -> list[int]:
        """Every arm's gripper entry of a command, in arm order."""
        return [self.gripper_index(i) for i in range(self.n_arms)]

    @cached_property
    def command_names(self) -> tuple[str, ...]:
        return command_layout(
            [arm.prefix for arm in self.arms], self.arm_joints, self.gripper.joint
        )

    @cached_property
    def identity(self) -> RobotIdentity:
        """What datasets and checkpoints record of this robot (`robots.identity`)."""
        return RobotIdentity(
            name=self.name,
            joint_names=tuple(self.command_names),
            mounts=tuple(MountIdentity.of(a.name, a.base_xyz, a.base_rpy) for a in self.arms),
            gripper_joint=self.gripper.joint,
            gripper_units=self.gripper.command_units,
        )

    def arm_index(self, name: str) -> int:
        for index, arm in enumerate(self.arms):
            if arm.name == name:
                return index
        raise ValueError(f"unknown arm {name!r}; valid: {[a.name for a in self.arms]}")

    @cached_property
    def command_lower(self) -> np.ndarray:
        return self._command_bound("lower")

    @cached_property
    def command_upper(self) -> np.ndarray:
        return self._command_bound("upper")

    @cached_property
    def command_velocity_limit(self) -> np.ndarray:
        return self._command_bound("velocity")

    def _command_bound(self, attribute: str) -> np.ndarray:
        arm = [getattr(self.joint_limits[j], attribute) for j in self.arm_joints]
        grip = getattr(self.joint_limits[self.gripper.joint], attribute)
        return np.array(arm * self.n_arms + [grip] * self.n_arms, dtype=float)

    @cached_property
    def home_command(self) -> np.ndarray:
        return np.array(list(self.home_arm) * self.n_arms + [self.home_gripper] * self.n_arms)


def _vector(raw: Any, length: int, where: str) -> tuple[float, ...]:
    values = tuple(float(v) for v in raw)
    if len(values) != length:
        raise ConfigError(f"{where} needs {length} values, got {list(values)}")
    return values


def _gripper_from_dict(raw: dict[str, Any]) -> GripperConfig:
    """The `gripper` section; `finger_links`, `hand_frame` and `tcp_frame` may also sit at
    the top level (the layout of configs written before grippers had their own section)."""
    grip = raw["gripper"]
    if not isinstance(grip, dict):
        raise ConfigError(f"robot.gripper must be a mapping, got {grip!r}")

    def part(name: str) -> Any:
        if name in grip:
            return grip[name]
        if name in raw:
            return raw[name]
        raise KeyError(f"gripper.{name}")

    grasp_raw = dict(grip.get("grasp") or {})
    known = {f.name for f in dataclasses.fields(GraspGeometry)}
    unknown = sorted(set(grasp_raw) - known)
    if unknown:
        raise ConfigError(f"robot.gripper.grasp has unknown {unknown}; valid: {sorted(known)}")
    for axis in ("approach_axis", "closing_axis"):
        if axis in grasp_raw:
            grasp_raw[axis] = _vector(grasp_raw[axis], 3, f"robot.gripper.grasp.{axis}")
    for name in known - {"approach_axis", "closing_axis"}:
        if name in grasp_raw:
            grasp_raw[name] = float(grasp_raw[name])
    mount = None
    if grip.get("mount") is not None:
        m = grip["mount"]
        mount = GripperMount(
            urdf=str(m["urdf"]),
            parent=str(m["parent"]),
            xyz=_vector(m.get("xyz", (0, 0, 0)), 3, "robot.gripper.mount.xyz"),
            rpy=_vector(m.get("rpy", (0, 0, 0)), 3, "robot.gripper.mount.rpy"),
            package=m.get("package"),
            srdf=m.get("srdf"),
        )
    return GripperConfig(
        joint=grip["joint"],
        mimic_joints=tuple(grip.get("mimic_joints", ())),
        kp=float(grip["kp"]),
        force_limit=float(grip["force_limit"]),
        pad_friction=tuple(grip["pad_friction"]),
        finger_links=tuple(part("finger_links")),
        hand_frame=str(part("hand_frame")),
        tcp_frame=str(part("tcp_frame")),
        command_units=str(grip.get("command_units", "m")),
        closed=None if grip.get("closed") is None else float(grip["closed"]),
        open=None if grip.get("open") is None else float(grip["open"]),
        grasp=GraspGeometry(**grasp_raw),
        mount=mount,
    )
