"""Distances of the robot's checked collision pairs, with witness points and Jacobian rows.

One call evaluates every pair of `RobotKinematics.pairs` at a command vector, cheaply:

* capsule-capsule pairs (self and cross, 160 of the dual Panda's 178) use the closed form:
  the distance of two capsules is the distance of their axis segments minus both radii, and the
  closest points of two segments have a short clamped solution (below). Vectorised over all
  pairs this costs about as much as a bounding-sphere test would, so it serves as its own broad
  phase. With `capsule_distance="coal"` these pairs go through coal instead (same numbers,
  slower; kept as the reference the tests compare against).
* capsule-box pairs (the arm against the table and fixtures) first get a lower bound, the
  distance of the capsule's bounding sphere to the box; only pairs whose bound is below the
  query distance are passed to coal (`pinocchio.computeDistance`), so far pairs cost nothing.
* any other shape pair goes to coal directly.

Going through coal for every pair from Python costs about 4 µs a pair (call plus reading the
result back), 0.7 ms for all pairs; the closed form costs about 40 µs for all capsule pairs.

Jacobian of a distance (derived once, used by the collision limit). Let p1, p2 be the witness
points on the first and second body and n = (p2 - p1) / |p2 - p1| the unit normal, so that
d = n . (p2 - p1). Moving the bodies, the witness points slide on the surfaces, but to first
order that sliding is tangent (n is normal to both surfaces there), so

    dd/dq = n^T (J_p2 - J_p1),

with J_p the Jacobian of the body-fixed point currently at p. Pinocchio's `data.J` (after
`computeJointJacobians`) holds, per joint, the world-frame twist (v_O, w) of the body at the
world origin, so the point velocity is v_p = v_O + w x p and

    n^T J_p = n^T J_lin + (p x n)^T J_ang     (on the columns of the joints supporting the body).

The choice of the point along the normal line does not matter: moving p by t n adds
w x (t n), which is orthogonal to n. Command-space rows are the joint-space rows times the
selection matrix S (dq = S dcommand; the gripper column drives both fingers).

Closest points of segments P1 + s D1 and P2 + t D2 (s, t in [0, 1]), with r = P1 - P2,
a = D1.D1, e = D2.D2, b = D1.D2, c = D1.r, f = D2.r: the unconstrained minimiser in s is
(b f - c e) / (a e - b^2), clamped to [0, 1] (0 when the segments are parallel); then
t = (b s + f) / e, and when t leaves [0, 1] it is clamped and s recomputed as the clamped
projection, s = clamp((b t - c) / a). Zero-length segments (spheres) take s = 0 or t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from robots.pinocchio_model import RobotKinematics

#: The kinds of checked pairs, as named by `RobotKinematics.pairs`.
PAIR_KINDS = ("self", "cross", "environment")

_EPS = 1e-12


@dataclass(frozen=True)
class PairDistances:
    """Distances of all pairs at one command, and the geometry of the near ones.

    `distance[i]` is exact where `exact[i]`, otherwise a lower bound that is at least the query
    distance of that pair. `near` lists the pairs with an exact distance below their query
    distance; `normal`, `point1`, `point2` and `rows` (command-space Jacobian of the distance,
    when asked for) are given for those pairs, in the order of `near`.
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


def segment_closest_parameters(
    p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Parameters (s, t) of the closest points of segments p1 + s d1 and p2 + t d2, rowwise.

    `a` and `e` are the squared lengths |d1|^2, |d2|^2 (constant per capsule, so precomputed).
    For parallel segments any s is optimal once t is clamped and s re-projected, so s is not
    special-cased there (a tiny denominator just pushes it to an end).
    """
    r = p1 - p2
    gram = np.einsum("kia,kib->kab", np.stack((d1, d2, r), axis=2), np.stack((d1, d2), axis=2))
    b, c, f = gram[:, 0, 1], gram[:, 2, 0], gram[:, 2, 1]
    return _clamped_parameters(a, b, c, e, f)


def _clamped_parameters(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, e: np.ndarray, f: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    a_safe = np.maximum(a, _EPS)
    e_safe = np.maximum(e, _EPS)
    denom = np.maximum(a * e - b * b, _EPS)
    s = np.minimum(np.maximum((b * f - c * e) / denom, 0.0), 1.0)
    t_free = (b * s + f) / e_safe
    t = np.minimum(np.maximum(t_free, 0.0), 1.0)
    s = np.where(t != t_free, np.minimum(np.maximum((b * t - c) / a_safe, 0.0), 1.0), s)
    point2 = e <= _EPS  # the second segment is a point: t = 0, s = projection of it
    if point2.any():
        s = np.where(point2, np.minimum(np.maximum(-c / a_safe, 0.0), 1.0), s)
        t = np.where(point2, 0.0, t)
    return s, t


class Proximity:
    """Evaluates the checked pairs of a `RobotKinematics` on its own Pinocchio data.

    It keeps its own `Data` and `GeometryData`, so sharing the kinematics with other users
    (the simulator, IK) never changes its results mid-step.
    """

    def __init__(self, kinematics: RobotKinematics, capsule_distance: str = "analytic") -> None:
        if capsule_distance not in ("analytic", "coal"):
            raise ValueError(
                f"capsule_distance {capsule_distance!r} unknown; valid: ['analytic', 'coal']"
            )
        self.kinematics = kinematics
        self.capsule_distance = capsule_distance
        model = kinematics.model
        self.model = model
        self.data = model.createData()
        self.geometry = kinematics.geometry
        self.geometry_data = pin.GeometryData(self.geometry)
        self._q = pin.neutral(model)
        self._placements = list(self.geometry_data.oMg)  # references, updated in place
        objects = list(self.geometry.geometryObjects)
        self.names = tuple(f"{p.first}~{p.second}" for p in kinematics.pairs)
        self.kinds = tuple(p.kind for p in kinematics.pairs)
        self.kind_index = np.array([PAIR_KINDS.index(k) for k in self.kinds], dtype=int)
        self.n_pairs = len(kinematics.pairs)

        # Capsules: slot per geometry, radius and half length.
        capsules = [g for g, o in enumerate(objects) if isinstance(o.geometry, coal.Capsule)]
        self._capsule_slot = {g: slot for slot, g in enumerate(capsules)}
        self._capsule_refs = [self._placements[g] for g in capsules]
        self._radius = np.array([objects[g].geometry.radius for g in capsules])
        self._half = np.array([objects[g].geometry.halfLength for g in capsules])

        # Joint-space column masks: the joints that move each geometry.
        self._mask = np.zeros((len(objects), model.nv))
        for g, obj in enumerate(objects):
            for joint in model.supports[obj.parentJoint]:
                if joint > 0:
                    start = model.joints[joint].idx_v
                    self._mask[g, start : start + model.joints[joint].nv] = 1.0
        self._selection = kinematics.selection

        pair_geoms = [self.geometry.collisionPairs[p.index] for p in kinematics.pairs]
        self.first = np.array([cp.first for cp in pair_geoms], dtype=int)
        self.second = np.array([cp.second for cp in pair_geoms], dtype=int)
        self._coal_index = np.array([p.index for p in kinematics.pairs], dtype=int)
        self._split_pairs(objects)

    def _split_pairs(self, objects: list) -> None:
        """Sort pairs by how they are evaluated: closed form, capsule-box bound, sphere bound."""
        slot = self._capsule_slot
        analytic, box, sphere, generic = [], [], [], []
        for i, (g1, g2) in enumerate(zip(self.first, self.second, strict=True)):
            both = g1 in slot and g2 in slot
            static_box = [
                g for g in (g1, g2)
                if objects[g].parentJoint == 0 and isinstance(objects[g].geometry, coal.Box)
            ]
            if both and self.capsule_distance == "analytic":
                analytic.append(i)
            elif both:
                sphere.append(i)
            elif len(static_box) == 1 and (g1 in slot or g2 in slot):
                box.append(i)
            else:
                generic.append(i)
        self._analytic = np.array(analytic, dtype=int)
        self._sphere = np.array(sphere, dtype=int)
        self._generic = np.array(generic, dtype=int)
        self._box = np.array(box, dtype=int)
        an = self._analytic
        self._an_s1 = np.array([slot[g] for g in self.first[an]], dtype=int)
        self._an_s2 = np.array([slot[g] for g in self.second[an]], dtype=int)
        self._an_r1, self._an_r2 = self._radius[self._an_s1], self._radius[self._an_s2]
        self._an_a = (2.0 * self._half[self._an_s1]) ** 2
        self._an_e = (2.0 * self._half[self._an_s2]) ** 2
        sp = self._sphere
        self._sp_s1 = np.array([slot[g] for g in self.first[sp]], dtype=int)
        self._sp_s2 = np.array([slot[g] for g in self.second[sp]], dtype=int)
        # Capsule-box pairs: the capsule's slot, the box's inverse pose and half extents.
        box_capsule, box_rot, box_pos, box_half = [], [], [], []
        for i in self._box:
            g1, g2 = self.first[i], self.second[i]
            capsule, box_geom = (g1, g2) if g1 in slot else (g2, g1)
            placement = objects[box_geom].placement
            box_capsule.append(slot[capsule])
            box_rot.append(placement.rotation.T)
            box_pos.append(placement.translation)
            box_half.append(np.asarray(objects[box_geom].geometry.halfSide))
        self._bx_slot = np.array(box_capsule, dtype=int)
        self._bx_rot = np.array(box_rot).reshape(-1, 3, 3)
        self._bx_pos = np.array(box_pos).reshape(-1, 3)
        self._bx_half = np.array(box_half).reshape(-1, 3)

    # --- evaluation ----------------------------------------------------------------------------
    def update(self, command: np.ndarray, jacobian: bool = False) -> None:
        """Place all geometries at `command` (and compute joint Jacobians if asked)."""
        k = self.kinematics
        q = self._q
        q[k.q_of_command] = command
        q[k.mimic_q] = command[k.mimic_command]
        if jacobian:
            pin.computeJointJacobians(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)

    def capsule_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """World end points (C, 3), (C, 3) of every capsule axis, after `update`."""
        h = np.array([ref.homogeneous for ref in self._capsule_refs])
        centre, axis = h[:, :3, 3], h[:, :3, 2]
        offset = self._half[:, None] * axis
        return centre - offset, centre + offset

    def evaluate(
        self, command: np.ndarray, within: np.ndarray | float, jacobian: bool = False
    ) -> PairDistances:
        """All pair distances at `command`; exact ones with witnesses for pairs under `within`.

        `within` is a query distance per pair (or one for all). With `jacobian`, the rows of the
        near pairs' distances with respect to the command are returned too.
        """
        within = np.broadcast_to(np.asarray(within, float), (self.n_pairs,))
        self.update(command, jacobian)
        start, end = self.capsule_segments()
        distance = np.empty(self.n_pairs)
        exact = np.zeros(self.n_pairs, dtype=bool)
        near_parts, normal_parts, p1_parts, p2_parts = [], [], [], []

        if self._analytic.size:
            idx = self._analytic
            s1, s2 = self._an_s1, self._an_s2
            a1, a2 = start[s1], start[s2]
            d1, d2 = end[s1] - a1, end[s2] - a2
            s, t = segment_closest_parameters(a1, d1, a2, d2, self._an_a, self._an_e)
            c1 = a1 + s[:, None] * d1
            c2 = a2 + t[:, None] * d2
            w = c2 - c1
            length = np.sqrt(np.einsum("ij,ij->i", w, w))
            dist = length - self._an_r1 - self._an_r2
            distance[idx] = dist
            exact[idx] = True
            sel = np.flatnonzero(dist < within[idx])
            if sel.size:
                normal = self._unit(w[sel], length[sel], c1[sel], c2[sel])
                near_parts.append(idx[sel])
                normal_parts.append(normal)
                p1_parts.append(c1[sel] + self._an_r1[sel, None] * normal)
                p2_parts.append(c2[sel] - self._an_r2[sel, None] * normal)

        candidates = [self._generic]
        if self._box.size:
            centre = 0.5 * (start[self._bx_slot] + end[self._bx_slot])
            reach = self._half[self._bx_slot] + self._radius[self._bx_slot]
            local = np.einsum("kij,kj->ki", self._bx_rot, centre - self._bx_pos)
            excess = np.maximum(np.abs(local) - self._bx_half, 0.0)
            bound = np.sqrt(np.einsum("ij,ij->i", excess, excess)) - reach
            distance[self._box] = bound
            candidates.append(self._box[bound < within[self._box]])
        if self._sphere.size:
            c1 = 0.5 * (start[self._sp_s1] + end[self._sp_s1])
            c2 = 0.5 * (start[self._sp_s2] + end[self._sp_s2])
            reach = (self._half + self._radius)[self._sp_s1] + (self._half + self._radius)[
                self._sp_s2
            ]
            bound = np.linalg.norm(c2 - c1, axis=1) - reach
            distance[self._sphere] = bound
            candidates.append(self._sphere[bound < within[self._sphere]])
        coal_pairs = np.concatenate(candidates)
        if coal_pairs.size:
            self._coal(coal_pairs, within, distance, exact, near_parts, normal_parts, p1_parts,
                       p2_parts)

        if near_parts:
            near = np.concatenate(near_parts)
            normal = np.concatenate(normal_parts)
            point1, point2 = np.concatenate(p1_parts), np.concatenate(p2_parts)
        else:
            near = np.zeros(0, dtype=int)
            normal = point1 = point2 = np.zeros((0, 3))
        rows = self._rows(near, normal, point1, point2) if jacobian else None
        return PairDistances(distance, exact, near, normal, point1, point2, rows)

    def _coal(self, pairs, within, distance, exact, near, normals, points1, points2) -> None:
        found, n_out, p1_out, p2_out = [], [], [], []
        for i in pairs:
            result = pin.computeDistance(self.geometry, self.geometry_data, int(self._coal_index[i]))
            d = result.min_distance
            distance[i] = d
            exact[i] = True
            if d < within[i]:
                found.append(i)
                p1_out.append(result.getNearestPoint1())
                p2_out.append(result.getNearestPoint2())
                n_out.append(result.normal)
        if found:
            near.append(np.array(found, dtype=int))
            normals.append(np.array(n_out))
            points1.append(np.array(p1_out))
            points2.append(np.array(p2_out))

    @staticmethod
    def _unit(w: np.ndarray, length: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
        """w / |w|; where the axes touch (|w| ~ 0) any fixed direction keeps the row finite."""
        degenerate = length < 1e-9
        if not degenerate.any():
            return w / length[:, None]
        safe = np.where(degenerate, 1.0, length)
        normal = w / safe[:, None]
        normal[degenerate] = (0.0, 0.0, 1.0)
        return normal

    def _rows(
        self, near: np.ndarray, normal: np.ndarray, point1: np.ndarray, point2: np.ndarray
    ) -> np.ndarray:
        """Command-space rows n^T (J_p2 - J_p1) of the near pairs (needs `update(jacobian=True)`)."""
        if near.size == 0:
            return np.zeros((0, self._selection.shape[1]))
        jac = self.data.J
        lin, ang = jac[:3], jac[3:]
        base = normal @ lin
        row2 = (base + np.cross(point2, normal) @ ang) * self._mask[self.second[near]]
        row1 = (base + np.cross(point1, normal) @ ang) * self._mask[self.first[near]]
        return (row2 - row1) @ self._selection
