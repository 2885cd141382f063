"""Distances of the robot's checked collision pairs, with witness points and Jacobian rows.

One call evaluates the pairs of `RobotKinematics.pairs` at a command vector:

* narrow phase: coal, through `pinocchio.computeDistances`, which loops over the active pairs
  in C++ (about 0.16 µs a capsule pair). Reading a result back into Python costs more than
  computing it (0.2 µs a distance, 1.1 µs for a witness point and normal), so only the
  distances of active pairs are read, and witnesses only for pairs within the query distance.
* broad phase: a certified motion bound. Each full evaluation (every pair active) becomes the
  reference; afterwards a pair stays inactive while its reference distance minus the most the
  move since the reference can have brought it closer (`approach_bound`) is still beyond the
  query distance. Far pairs then cost nothing: coal skips them and Python never reads them.
  When more than half the pairs would be active the evaluation is a full one again.

The motion bound. Along a straight-line move dq in joint space, a point of a body moves at
most sum_j R_j |dq_j|, with R_j the largest distance from joint j's axis to any point of that
body at any configuration (bounded from the joint offsets along the chain, prismatic travel and
the shape's extent), and by |dq_j| for a prismatic joint. Distances are 1-Lipschitz in the
bodies' positions, so a pair's distance shrinks by at most the sum of both bodies' bounds.

Jacobian of a distance (derived once, used by the collision limit). Let p1, p2 be the witness
points on the first and second body and n the unit normal from first to second, so that
d = n . (p2 - p1). Moving the bodies, the witness points slide on the surfaces, but to first
order that sliding is tangent (n is normal to both surfaces there), so

    dd/dq = n^T (J_p2 - J_p1),

with J_p the Jacobian of the body-fixed point currently at p. Pinocchio's `data.J` (after
`computeJointJacobians`) holds, per joint, the world-frame twist (v_O, w) of the body at the
world origin, so the point velocity is v_p = v_O + w x p and

    n^T J_p = n^T J_lin + (p x n)^T J_ang     (on the columns of the joints supporting the body).

The choice of the point along the normal line does not matter: moving p by t n adds
w x (t n), which is orthogonal to n. Command-space rows are the joint-space rows times the
selection matrix S (dq = S dcommand; the gripper column drives both fingers, but each finger's
rows see only its own joint, so the masking happens before S).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from robots.pinocchio_model import RobotKinematics

#: The kinds of checked pairs, as named by `RobotKinematics.pairs`.
PAIR_KINDS = ("self", "cross", "environment")

#: Fraction of pairs above which an evaluation re-references with every pair active.
FULL_EVALUATION_FRACTION = 0.5

# (p x n)^T w = sum_ab p_a n_b eps_abc w_c: row (a, b) of the contracted angular Jacobian is
# eps_abc times row c of J_ang (row 3 + c of the 6-row Jacobian), zero when a == b.
_SKEW_ROWS = np.array([3, 5, 4, 5, 3, 3, 4, 3, 3])  # c for (a, b) = 00 01 02 10 11 12 20 21 22
_SKEW_SIGNS = np.array([0.0, 1.0, -1.0, -1.0, 0.0, 1.0, 1.0, -1.0, 0.0])[:, None]


@dataclass(frozen=True)
class PairDistances:
    """Distances of all pairs at one command, and the geometry of the near ones.

    `distance[i]` is exact where `exact[i]`, otherwise a certified lower bound that is at least
    the query distance of that pair. `near` lists the pairs with an exact distance below their
    query distance; `normal`, `point1`, `point2` (K, 3) and `rows` (K, command_dim; the Jacobian
    of the distance with respect to the command, when asked for) are given for those pairs, in
    the order of `near`.
    """

    distance: np.ndarray
    exact: np.ndarray
    near: np.ndarray
    normal: np.ndarray
    point1: np.ndarray
    point2: np.ndarray
    rows: np.ndarray | None

    @property
    def minimum(self) -> float:
        return float(self.distance.min()) if self.distance.size else float("inf")


def _shape_extent(shape) -> float:
    """Radius of a sphere about the shape's origin that contains it."""
    if isinstance(shape, coal.Capsule):
        return float(shape.halfLength + shape.radius)
    if isinstance(shape, coal.Box):
        return float(np.linalg.norm(shape.halfSide))
    if isinstance(shape, coal.Sphere):
        return float(shape.radius)
    shape.computeLocalAABB()
    return float(np.linalg.norm(shape.aabb_center) + shape.aabb_radius)


class Proximity:
    """Evaluates the checked pairs of a `RobotKinematics` on its own Pinocchio data.

    It keeps its own `Data` and `GeometryData`, so sharing the kinematics with other users
    (the simulator, IK) never changes its results mid-step.
    """

    def __init__(self, kinematics: RobotKinematics) -> None:
        self.kinematics = kinematics
        model = self.model = kinematics.model
        self.data = model.createData()
        self.geometry = kinematics.geometry
        self.geometry_data = pin.GeometryData(self.geometry)
        self._q = pin.neutral(model)
        self._q_of_command = kinematics.q_of_command
        self._mimic_q, self._mimic_command = kinematics.mimic_q, kinematics.mimic_command
        self._selection = kinematics.selection
        objects = list(self.geometry.geometryObjects)
        self.names = tuple(f"{p.first}~{p.second}" for p in kinematics.pairs)
        self.kinds = tuple(p.kind for p in kinematics.pairs)
        self.n_pairs = len(kinematics.pairs)

        pair_geoms = [self.geometry.collisionPairs[p.index] for p in kinematics.pairs]
        self.first = np.array([cp.first for cp in pair_geoms], dtype=int)
        self.second = np.array([cp.second for cp in pair_geoms], dtype=int)
        results = list(self.geometry_data.distanceResults)  # references, updated in place
        self._results = [results[p.index] for p in kinematics.pairs]
        self._pair_index = [p.index for p in kinematics.pairs]

        mask = np.zeros((len(objects), model.nv))  # the joints that move each geometry
        for g, obj in enumerate(objects):
            for joint in model.supports[obj.parentJoint]:
                if joint > 0:
                    start = model.joints[joint].idx_v
                    mask[g, start : start + model.joints[joint].nv] = 1.0
        # Row masks of both sides of every pair, the first negated: a row is their sum.
        self._pair_masks = np.stack((-mask[self.first], mask[self.second]))
        geometry_motion = self._geometry_motion(objects) @ self._selection
        #: (P, command_dim): per pair, this times |dcommand| bounds how much closer the pair can
        #: get over a straight-line move (see `approach_bound`).
        self.approach_matrix = geometry_motion[self.first] + geometry_motion[self.second]

        # Broad-phase state: the reference evaluation and the pairs active in coal.
        self._activation = np.zeros((len(objects), len(objects)), dtype=bool)
        self._pair_cells = (
            np.minimum(self.first, self.second),
            np.maximum(self.first, self.second),
        )
        self._active = np.ones(self.n_pairs, dtype=bool)
        self._set_active(self._active)
        self._reference: tuple[np.ndarray, np.ndarray] | None = None

    def _geometry_motion(self, objects: list) -> np.ndarray:
        """(G, nv): how far any point of each geometry moves per unit motion of each joint."""
        model = self.model
        motion = np.zeros((len(objects), model.nv))
        for g, obj in enumerate(objects):
            chain = [j for j in model.supports[obj.parentJoint] if j > 0]
            extent = np.linalg.norm(obj.placement.translation) + _shape_extent(obj.geometry)
            for position, joint in enumerate(chain):
                kind = model.joints[joint].shortname()
                column = model.joints[joint].idx_v
                if kind.startswith("JointModelP"):
                    motion[g, column] = 1.0
                    continue
                if not kind.startswith("JointModelR"):
                    raise ValueError(f"joint type {kind} not supported by the motion bound")
                radius = extent
                for distal in chain[position + 1 :]:
                    radius += np.linalg.norm(model.jointPlacements[distal].translation)
                    if model.joints[distal].shortname().startswith("JointModelP"):
                        q = model.joints[distal].idx_q
                        radius += max(
                            abs(model.lowerPositionLimit[q]), abs(model.upperPositionLimit[q])
                        )
                motion[g, column] = radius
        return motion

    def approach_bound(self, step: np.ndarray) -> np.ndarray:
        """(P,): an upper bound (m) on how much each pair's distance can shrink over `step`."""
        return self.approach_matrix @ np.abs(step)

    # --- evaluation ----------------------------------------------------------------------------
    def _set_active(self, active: np.ndarray) -> None:
        cells = self._activation
        cells[self._pair_cells] = active
        self.geometry_data.setActiveCollisionPairs(self.geometry, cells, True)
        self._active = active

    def evaluate(
        self,
        command: np.ndarray,
        within: np.ndarray | float,
        jacobian: bool = False,
        near_limit: np.ndarray | float | None = None,
    ) -> PairDistances:
        """All pair distances at `command`; exact ones with witnesses for pairs under `within`.

        `within` is a query distance per pair (or one for all). With `jacobian`, the rows of the
        near pairs' distances with respect to the command are returned too. `near_limit`, if
        given, is a tighter distance (per pair or one) for choosing the near pairs (those that
        get witnesses and rows) among the exact ones.
        """
        q = self._q
        q[self._q_of_command] = command
        q[self._mimic_q] = command[self._mimic_command]

        active, bound = self._broad_phase(command, within)
        if jacobian:
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
            pin.computeDistances(self.geometry, self.geometry_data)
        else:
            pin.computeDistances(self.model, self.data, self.geometry, self.geometry_data, q)

        results = self._results
        if active is None:  # a full evaluation: becomes the reference
            distance = np.array([r.min_distance for r in results])
            exact = np.ones(self.n_pairs, dtype=bool)
            self._reference = (np.array(command, dtype=float), distance.copy())
        else:
            distance, exact = bound, active.copy()
            index = np.flatnonzero(active)
            distance[index] = [results[i].min_distance for i in index.tolist()]

        limit = within if near_limit is None else near_limit
        near = np.flatnonzero(exact & (distance < limit))
        count = near.size
        if count == 0:
            empty = np.zeros((0, 3))
            rows = np.zeros((0, self._selection.shape[1])) if jacobian else None
            return PairDistances(distance, exact, near, empty, empty, empty, rows)
        listed = near.tolist()
        point1 = np.array([results[i].getNearestPoint1() for i in listed])
        normal = np.array([results[i].normal for i in listed])
        point2 = point1 + distance[near, None] * normal  # coal: p2 - p1 = d n
        rows = self._rows(near, normal, point1, point2) if jacobian else None
        return PairDistances(distance, exact, near, normal, point1, point2, rows)

    def exact_distances(self, command: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Exact distances of just `pairs` at `command` (one coal call each, no broad phase)."""
        q = self._q
        q[self._q_of_command] = command
        q[self._mimic_q] = command[self._mimic_command]
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        geometry, data, index = self.geometry, self.geometry_data, self._pair_index
        return np.array(
            [pin.computeDistance(geometry, data, index[i]).min_distance for i in pairs.tolist()]
        )

    def _broad_phase(
        self, command: np.ndarray, within: np.ndarray | float
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Pairs that need coal at `command` (None: all of them), and lower bounds for the rest."""
        full = self._reference is None
        if not full:
            reference, distance = self._reference
            bound = distance - self.approach_bound(command - reference)
            active = bound < within
            full = np.count_nonzero(active) > FULL_EVALUATION_FRACTION * self.n_pairs
        if full:
            if not self._active.all():
                self._set_active(np.ones(self.n_pairs, dtype=bool))
            return None, None
        if not np.array_equal(active, self._active):
            self._set_active(active)
        return active, bound

    def _rows(
        self, near: np.ndarray, normal: np.ndarray, point1: np.ndarray, point2: np.ndarray
    ) -> np.ndarray:
        """Command-space rows n^T (J_p2 - J_p1) of the near pairs (after `computeJointJacobians`).

        Both witness points in one stacked pass: row_p = n^T J_lin + (p x n)^T J_ang, where
        (p x n)^T J_ang = sum_ab p_a n_b eps_abc J_ang_c, one matmul of the outer products p n^T
        with the Levi-Civita-contracted angular Jacobian.
        """
        jac = self.data.J
        count = near.size
        points = np.concatenate((point1, point2))  # (2K, 3)
        normals = np.concatenate((normal, normal))
        outer = (points[:, :, None] * normals[:, None, :]).reshape(2 * count, 9)
        skew = jac[_SKEW_ROWS] * _SKEW_SIGNS  # (9, nv): eps_abc J_ang_c for each (a, b)
        rows = (normals @ jac[:3] + outer @ skew).reshape(2, count, -1)
        rows *= np.take(self._pair_masks, near, axis=1)
        return (rows[0] + rows[1]) @ self._selection
