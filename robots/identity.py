"""Which robot a dataset or a checkpoint was made on: the fields that make its numbers mean what
they mean.

A command vector is only meaningful for the robot whose joints it names, in the layout they were
recorded in, with the arms mounted where they were, and with the gripper value in the units it
was recorded in. Two robots may share a command size (the dual Panda and the dual xArm7 both
have 16), so the size alone cannot tell a dataset or a policy of one from the other's. The
identity is that small record, made from a robot config in one place (`from_config`), stored as
JSON by datasets (`DatasetSpec.robot`), policy checkpoints and pose estimators, and compared
when one is reused on a robot (`differences`). Servo gains, collision settings, the home pose
and the cameras are not in it: they change how a robot moves or is seen, not what its commands
mean (the cameras travel on their own).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any


def command_layout(
    prefixes: Sequence[str], arm_joints: Sequence[str], gripper_joint: str
) -> tuple[str, ...]:
    """The command names in layout order: every arm's joints arm by arm, then one gripper per
    arm in the same order (`RobotConfig.command_names` and the identity share this)."""
    arms = [prefix + joint for prefix in prefixes for joint in arm_joints]
    return tuple(arms + [prefix + gripper_joint for prefix in prefixes])


@dataclass(frozen=True)
class MountIdentity:
    """Where one arm's base sits on the table (table-top frame, metres and radians)."""

    arm: str
    base_xyz: tuple[float, float, float]
    base_rpy: tuple[float, float, float]

    @staticmethod
    def of(arm: str, base_xyz: Iterable[Any], base_rpy: Iterable[Any]) -> MountIdentity:
        """An arm's mount from the numbers of a robot config (three of each, as floats)."""
        return MountIdentity(arm, _triple(base_xyz, "base_xyz"), _triple(base_rpy, "base_rpy"))

    def to_dict(self) -> dict[str, list[float]]:
        return {"base_xyz": list(self.base_xyz), "base_rpy": list(self.base_rpy)}


def _triple(values: Iterable[Any], where: str) -> tuple[float, float, float]:
    out = tuple(float(v) for v in values)
    if len(out) != 3:
        raise ValueError(f"robot identity {where} needs 3 values, got {list(out)}")
    return out  # type: ignore[return-value]


@dataclass(frozen=True)
class RobotIdentity:
    """A robot's name, command names, arm mounts and gripper joint with its command units."""

    name: str
    joint_names: tuple[str, ...]  # the command layout, e.g. 16 names for two 7-joint arms
    mounts: tuple[MountIdentity, ...]  # in arm order
    gripper_joint: str
    gripper_units: str

    @staticmethod
    def from_section(raw: Mapping[str, Any]) -> RobotIdentity:
        """The identity of a `robot:` section as a run's resolved config holds it (without
        loading its URDF): what checkpoints written before identities were still record. A
        missing `command_units` is metres, the robot config's default."""
        try:
            arms = dict(raw["arms"])
            gripper = dict(raw["gripper"])
            prefixes = [str(arms[name]["prefix"]) for name in arms]
            return RobotIdentity(
                name=str(raw["name"]),
                joint_names=command_layout(
                    prefixes, [str(j) for j in raw["arm_joints"]], str(gripper["joint"])
                ),
                mounts=tuple(
                    MountIdentity(
                        str(name),
                        _triple(mount["base_xyz"], "base_xyz"),
                        _triple(mount["base_rpy"], "base_rpy"),
                    )
                    for name, mount in arms.items()
                ),
                gripper_joint=str(gripper["joint"]),
                gripper_units=str(gripper.get("command_units", "m")),
            )
        except (KeyError, TypeError) as error:
            raise ValueError(f"robot section lacks or mistypes {error}") from None

    # --- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The JSON form datasets and checkpoints store."""
        return {
            "name": self.name,
            "joint_names": list(self.joint_names),
            "mounts": {m.arm: m.to_dict() for m in self.mounts},
            "gripper": {"joint": self.gripper_joint, "command_units": self.gripper_units},
        }

    @staticmethod
    def from_dict(raw: Mapping[str, Any]) -> RobotIdentity:
        """Read `to_dict`'s form back; a field missing or unknown is a `ValueError`."""
        needed = ("name", "joint_names", "mounts", "gripper")
        missing = [k for k in needed if k not in raw]
        unknown = sorted(set(raw) - set(needed))
        if missing or unknown:
            raise ValueError(f"robot identity lacks {missing} / has unknown {unknown}")
        try:
            gripper = dict(raw["gripper"])
            identity = RobotIdentity(
                name=str(raw["name"]),
                joint_names=tuple(str(n) for n in raw["joint_names"]),
                mounts=tuple(
                    MountIdentity(
                        str(arm),
                        _triple(mount["base_xyz"], f"mounts.{arm}.base_xyz"),
                        _triple(mount["base_rpy"], f"mounts.{arm}.base_rpy"),
                    )
                    for arm, mount in dict(raw["mounts"]).items()
                ),
                gripper_joint=str(gripper["joint"]),
                gripper_units=str(gripper["command_units"]),
            )
        except (KeyError, TypeError) as error:
            raise ValueError(f"robot identity lacks or mistypes {error}") from None
        if not identity.joint_names or not identity.mounts:
            raise ValueError("robot identity needs joint_names and mounts")
        return identity

    # --- comparison ---------------------------------------------------------------------------
    def differences(self, other: RobotIdentity) -> list[tuple[str, Any, Any]]:
        """(field, ours, other's) for each field that differs, mounts arm by arm: what an error
        names when a dataset or checkpoint of one robot meets another."""
        found: list[tuple[str, Any, Any]] = []
        if self.name != other.name:
            found.append(("name", self.name, other.name))
        if self.joint_names != other.joint_names:
            found.append(("joint_names", list(self.joint_names), list(other.joint_names)))
        ours = {m.arm: m for m in self.mounts}
        theirs = {m.arm: m for m in other.mounts}
        if list(ours) != list(theirs):
            found.append(("mounts", list(ours), list(theirs)))
        for arm in (a for a in ours if a in theirs):
            for part in ("base_xyz", "base_rpy"):
                a, b = getattr(ours[arm], part), getattr(theirs[arm], part)
                if a != b:
                    found.append((f"mounts.{arm}.{part}", list(a), list(b)))
        if self.gripper_joint != other.gripper_joint:
            found.append(("gripper.joint", self.gripper_joint, other.gripper_joint))
        if self.gripper_units != other.gripper_units:
            found.append(("gripper.command_units", self.gripper_units, other.gripper_units))
        return found


def describe(
    differences: Sequence[tuple[str, Any, Any]], ours: str, theirs: str, prefix: str = "robot."
) -> str:
    """One line naming each difference; a list of names is shown from its first differing
    entry (16 joint names twice would bury the point)."""
    parts = []
    for name, a, b in differences:
        if isinstance(a, list) and isinstance(b, list) and name.endswith("joint_names"):
            k = next(
                (i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y),
                min(len(a), len(b)),
            )
            shown_a = repr(a[k]) if k < len(a) else "(none)"
            shown_b = repr(b[k]) if k < len(b) else "(none)"
            parts.append(
                f"{prefix}{name} ({len(a)} vs {len(b)}) differ from #{k}: {shown_a} {ours}, "
                f"{shown_b} {theirs}"
            )
        else:
            parts.append(f"{prefix}{name} {a!r} {ours}, {b!r} {theirs}")
    return "; ".join(parts)
