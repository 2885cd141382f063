"""The controller's model of the robot: both arms merged in one Pinocchio model, with capsules.

Built from the same prefixed URDF text as the MuJoCo model, so frame names match one to one.
Commands (COMMAND_ORDER) map to Pinocchio configurations: each arm joint to its own q entry,
each gripper value to the driven finger and to its mimic fingers.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from robots.capsule_fit import Capsule, fit_capsules
from robots.description import RobotConfig
from robots.obstacles import BoxObstacle
from robots.transforms import align_z_to
from robots.urdf import collision_points
from switchvla.errors import ConfigError


@dataclass(frozen=True)
class CollisionPair:
    """A checked pair of geometries, with the kind of contact it guards against."""

    index: int  # index in the Pinocchio GeometryModel's collisionPairs
    first: str
    second: str
    kind: str  # "self" (same arm), "cross" (arm-arm) or "environment"


#: A link with several capsules names them `<link>#0`, `<link>#1`, ...
PIECE = "#"


def link_of(geometry_name: str) -> str:
    """The link a capsule belongs to (its name without the `#k` of a link's k-th capsule)."""
    return geometry_name.split(PIECE, 1)[0]


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(matrix[:3, :3].copy(), matrix[:3, 3].copy())


def _capsule_placement(capsule: Capsule) -> np.ndarray:
    transform = np.eye(4)
    axis = capsule.b - capsule.a
    if np.linalg.norm(axis) > 1e-9:
        transform[:3, :3] = align_z_to(axis)
    transform[:3, 3] = 0.5 * (capsule.a + capsule.b)
    return transform


class RobotKinematics:
    """Pinocchio model, data and capsule collision model of a (multi-)arm robot config."""

    def __init__(
        self,
        config: RobotConfig,
        world_from_table: np.ndarray | None = None,
        obstacles: tuple[BoxObstacle, ...] = (),
    ) -> None:
        self.config = config
        self.world_from_table = np.eye(4) if world_from_table is None else world_from_table
        self.obstacles = obstacles
        self.model = pin.Model()
        self.arm_models = []
        for arm in config.arms:
            arm_model = pin.buildModelFromXML(config.arm_urdf_text(arm))
            placement = _se3(self.world_from_table @ arm.base_matrix)
            self.model = pin.appendModel(self.model, arm_model, 0, placement)
            self.arm_models.append(arm_model)
        self.data = self.model.createData()
        self._build_command_map()
        self.hand_frames = [self.frame_id(arm.prefix + config.hand_frame) for arm in config.arms]
        self.tcp_frames = [self.frame_id(arm.prefix + config.tcp_frame) for arm in config.arms]
        self.capsules: dict[str, Capsule] = {}
        self.geometry = self._build_geometry()
        self.pairs = self._build_pairs()
        self.geometry_data = pin.GeometryData(self.geometry)

    # --- names and the command map -----------------------------------------------------------
    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise ValueError(f"frame {name!r} not in the robot model")
        return self.model.getFrameId(name)

    def _q_index(self, joint_name: str) -> int:
        if not self.model.existJointName(joint_name):
            raise ValueError(f"joint {joint_name!r} not in the robot model")
        return self.model.joints[self.model.getJointId(joint_name)].idx_q

    def _build_command_map(self) -> None:
        """q[q_of_command[i]] = command[i]; q[mimic_q[k]] = command[mimic_command[k]]."""
        config = self.config
        q_of_command = [self._q_index(name) for name in config.command_names]
        mimic_q, mimic_command = [], []
        for arm_index, arm in enumerate(config.arms):
            for joint in config.gripper.mimic_joints:
                mimic_q.append(self._q_index(arm.prefix + joint))
                mimic_command.append(config.gripper_index(arm_index))
        self.q_of_command = np.array(q_of_command)
        self.mimic_q = np.array(mimic_q, dtype=int)
        self.mimic_command = np.array(mimic_command, dtype=int)
        # dq = S @ dcommand: columns of command-space Jacobians are J @ S.
        self.selection = np.zeros((self.model.nv, config.command_dim))
        self.selection[self.q_of_command, np.arange(config.command_dim)] = 1.0
        self.selection[self.mimic_q, self.mimic_command] = 1.0

    def q_from_command(self, command: np.ndarray) -> np.ndarray:
        q = pin.neutral(self.model)
        q[self.q_of_command] = command
        q[self.mimic_q] = command[self.mimic_command]
        return q

    # --- kinematics --------------------------------------------------------------------------
    def forward(self, command: np.ndarray) -> None:
        """Update frame placements (and geometry placements) for a command vector."""
        q = self.q_from_command(np.asarray(command, dtype=float))
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)

    def frame_pose(self, frame: int) -> np.ndarray:
        """4x4 world pose of a frame after `forward`."""
        return self.data.oMf[frame].homogeneous.copy()

    def frame_poses(self, command: np.ndarray, frames: list[int]) -> np.ndarray:
        """(len(frames), 4, 4) world poses of `frames` at `command`; only these frames are
        placed (no full frame or geometry update as in `forward`), for many recorded commands."""
        q = self.q_from_command(np.asarray(command, dtype=float))
        pin.forwardKinematics(self.model, self.data, q)
        return np.stack(
            [pin.updateFramePlacement(self.model, self.data, f).homogeneous for f in frames]
        )

    def tcp_positions(self, command: np.ndarray) -> np.ndarray:
        """(arms, 3) world positions of every arm's tool centre point at `command`."""
        return self.frame_poses(command, self.tcp_frames)[:, :3, 3]

    def hand_pose(self, command: np.ndarray, arm_index: int) -> np.ndarray:
        self.forward(command)
        return self.frame_pose(self.hand_frames[arm_index])

    def tcp_pose(self, command: np.ndarray, arm_index: int) -> np.ndarray:
        """4x4 world pose of an arm's tool centre point at `command`."""
        self.forward(command)
        return self.frame_pose(self.tcp_frames[arm_index])

    # --- collision geometry ------------------------------------------------------------------
    def _build_geometry(self) -> pin.GeometryModel:
        geometry = pin.GeometryModel()
        collision = self.config.collision
        counts = collision.capsules_per_link
        for arm in self.config.arms:
            clouds = collision_points(self.config.arm_urdf_text(arm))
            unknown = sorted(set(counts) - {link[len(arm.prefix) :] for link in clouds})
            if unknown:
                raise ConfigError(
                    f"robot.collision.capsules_per_link names {unknown}, not links with "
                    f"collision geometry; valid: {sorted(k[len(arm.prefix) :] for k in clouds)}"
                )
            for link, points in clouds.items():
                count = counts.get(link[len(arm.prefix) :], 1)
                capsules = fit_capsules(points, count, padding=collision.capsule_padding)
                frame = self.model.frames[self.frame_id(link)]
                for index, capsule in enumerate(capsules):
                    name = link if len(capsules) == 1 else f"{link}{PIECE}{index}"
                    self.capsules[name] = capsule
                    shape = coal.Capsule(capsule.radius, capsule.length)  # (radius, full length)
                    placement = frame.placement * _se3(_capsule_placement(capsule))
                    geometry.addGeometryObject(
                        pin.GeometryObject(
                            name, frame.parentJoint, self.frame_id(link), placement, shape
                        )
                    )
        for obstacle in self.obstacles:
            shape = coal.Box(*obstacle.size)
            geometry.addGeometryObject(
                pin.GeometryObject(obstacle.name, 0, 0, _se3(obstacle.matrix), shape)
            )
        return geometry

    def _arm_of(self, link: str) -> int | None:
        for index, arm in enumerate(self.config.arms):
            if link.startswith(arm.prefix):
                return index
        return None

    def _build_pairs(self) -> list[CollisionPair]:
        config = self.config
        disabled = {frozenset(pair) for pair in config.srdf_disabled_pairs}
        exempt = set(config.collision.environment_exempt_links)
        names = [g.name for g in self.geometry.geometryObjects]
        pairs: list[CollisionPair] = []
        for i, j in itertools.combinations(range(len(names)), 2):
            first, second = names[i], names[j]
            arm_i, arm_j = self._arm_of(first), self._arm_of(second)
            objects = self.geometry.geometryObjects
            if objects[i].parentJoint == 0 and objects[j].parentJoint == 0:
                continue  # both fixed to the world: their distance never changes
            if arm_i is None or arm_j is None:
                link = link_of(first if arm_i is not None else second).split("/")[-1]
                if link in exempt:
                    continue
                kind = "environment"
            elif arm_i == arm_j:
                local = frozenset(
                    (
                        link_of(first)[len(config.arms[arm_i].prefix) :],
                        link_of(second)[len(config.arms[arm_j].prefix) :],
                    )
                )
                if local in disabled or self._adjacent(first, second):
                    continue
                kind = "self"
            else:
                kind = "cross"
            self.geometry.addCollisionPair(pin.CollisionPair(i, j))
            pairs.append(CollisionPair(len(pairs), first, second, kind))
        return pairs

    def _adjacent(self, first: str, second: str) -> bool:
        """Links on the same joint or on a parent/child joint pair never count as collisions."""
        a = self.model.frames[self.frame_id(link_of(first))].parentJoint
        b = self.model.frames[self.frame_id(link_of(second))].parentJoint
        return a == b or self.model.parents[a] == b or self.model.parents[b] == a

    def distances(self, command: np.ndarray) -> np.ndarray:
        """Signed distance (m) of every checked pair at a command vector."""
        self.forward(command)
        pin.computeDistances(self.geometry, self.geometry_data)
        return np.array([r.min_distance for r in self.geometry_data.distanceResults])


def home_overlaps(kinematics: RobotKinematics) -> list[str]:
    """The checked pairs whose capsules touch or overlap at the robot's home pose, as
    "first~second (d mm)": a home pose the controller would hold at from the first step."""
    distances = kinematics.distances(kinematics.config.home_command)
    return [
        f"{pair.first}~{pair.second} ({1000 * d:.1f} mm)"
        for pair, d in zip(kinematics.pairs, distances, strict=True)
        if d <= 0.0
    ]
