"""The robot description: one typed record per robot config, the source of both models.

Nothing robot-specific lives in code: link, joint and frame names, mounts, gains, cameras and
collision settings all come from `configs/robot/<name>.yaml`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from robots.transforms import pose_matrix
from robots.urdf import (
    JointLimits,
    joint_limits,
    package_share_dir,
    prefix_names,
    resolve_package_uris,
)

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


@dataclass(frozen=True)
class GripperConfig:
    joint: str
    mimic_joints: tuple[str, ...]
    kp: float
    force_limit: float
    pad_friction: tuple[float, float, float]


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


@dataclass(frozen=True)
class RobotConfig:
    name: str
    package: str
    urdf: str
    srdf: str
    mesh_substitutions: dict[str, str]
    arm_joints: tuple[str, ...]
    gripper: GripperConfig
    finger_links: tuple[str, ...]
    hand_frame: str
    tcp_frame: str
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
                package=raw["package"],
                urdf=raw["urdf"],
                srdf=raw["srdf"],
                mesh_substitutions=dict(raw.get("mesh_substitutions", {})),
                arm_joints=tuple(raw["arm_joints"]),
                gripper=GripperConfig(
                    joint=raw["gripper"]["joint"],
                    mimic_joints=tuple(raw["gripper"].get("mimic_joints", ())),
                    kp=float(raw["gripper"]["kp"]),
                    force_limit=float(raw["gripper"]["force_limit"]),
                    pad_friction=tuple(raw["gripper"]["pad_friction"]),
                ),
                finger_links=tuple(raw["finger_links"]),
                hand_frame=raw["hand_frame"],
                tcp_frame=raw["tcp_frame"],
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
                ),
                arm_acceleration_limit=tuple(float(v) for v in raw["arm_acceleration_limit"]),
                colors={k: tuple(v) for k, v in raw.get("colors", {}).items()},
            )
        except KeyError as missing:
            raise ValueError(
                f"robot config {raw.get('name', '?')!r} lacks field {missing}"
            ) from None
        config.validate()
        return config

    def validate(self) -> None:
        n = len(self.arm_joints)
        if len(self.actuator.kp) != n:
            raise ValueError(f"robot.actuator.kp has {len(self.actuator.kp)} values, expected {n}")
        if len(self.arm_acceleration_limit) != n:
            raise ValueError(
                f"robot.arm_acceleration_limit has {len(self.arm_acceleration_limit)} values, "
                f"expected {n}"
            )
        if len(self.home_arm) != n:
            raise ValueError(f"robot.home_arm has {len(self.home_arm)} values, expected {n}")
        if not self.arms:
            raise ValueError("robot.arms must name at least one arm")
        names = self.joint_limits
        for joint in (*self.arm_joints, self.gripper.joint):
            if joint not in names:
                raise ValueError(f"robot joint {joint!r} not in the URDF; known: {sorted(names)}")

    # --- derived -----------------------------------------------------------------------------
    @cached_property
    def share_dir(self) -> Path:
        return package_share_dir(self.package)

    @cached_property
    def urdf_text(self) -> str:
        """The URDF with absolute mesh paths and the configured mesh substitutions."""
        text = resolve_package_uris((self.share_dir / self.urdf).read_text(), self.share_dir.parent)
        for old, new in self.mesh_substitutions.items():
            text = text.replace(old, new)
        return text

    def arm_urdf_text(self, arm: ArmMount) -> str:
        return prefix_names(self.urdf_text, arm.prefix)

    @cached_property
    def joint_limits(self) -> dict[str, JointLimits]:
        return joint_limits(self.urdf_text)

    @cached_property
    def srdf_disabled_pairs(self) -> tuple[tuple[str, str], ...]:
        root = ET.fromstring((self.share_dir / self.srdf).read_text())
        pairs = [(e.get("link1"), e.get("link2")) for e in root.iter("disable_collisions")]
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
        arms = [arm.prefix + j for arm in self.arms for j in self.arm_joints]
        grippers = [arm.prefix + self.gripper.joint for arm in self.arms]
        return tuple(arms + grippers)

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
