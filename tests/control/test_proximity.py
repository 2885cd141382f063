"""Distances, their Jacobian rows and the certified broad phase against coal and finite
differences."""

from __future__ import annotations

import numpy as np
import pytest

from control.proximity import Proximity
from tests.control.conftest import random_commands


@pytest.fixture()
def proximity(kinematics):
    return Proximity(kinematics)


def test_exact_distances_match_coal_and_the_rest_are_lower_bounds(robot, kinematics, proximity):
    rng = np.random.default_rng(0)
    command = robot.home_command.copy()
    for step in range(60):
        # Mostly small moves (the broad phase keeps its reference), sometimes a jump.
        if step % 10 == 0:
            command = random_commands(robot, rng, 1)[0]
        else:
            command = np.clip(
                command + rng.normal(scale=0.05, size=16), robot.command_lower, robot.command_upper
            )
        reference = kinematics.distances(command)
        result = proximity.evaluate(command, 0.1)
        np.testing.assert_allclose(
            result.distance[result.exact], reference[result.exact], atol=1e-9
        )
        assert np.all(result.distance[~result.exact] <= reference[~result.exact] + 1e-9)
        assert np.all(result.distance[~result.exact] >= 0.1)  # certified beyond the query
        near = np.flatnonzero(reference < 0.1)
        assert set(near) <= set(result.near)


def test_distance_rows_match_finite_differences(robot, kinematics, proximity, near_command):
    rng = np.random.default_rng(1)
    commands = [near_command, *random_commands(robot, rng, 8)]
    eps = 1e-5
    checked = 0
    for command in commands:
        result = proximity.evaluate(command, 0.2, jacobian=True)
        for column in range(robot.command_dim):
            delta = np.zeros(robot.command_dim)
            delta[column] = eps
            fd = (kinematics.distances(command + delta) - kinematics.distances(command - delta)) / (
                2 * eps
            )
            # Skip pairs in contact, where the distance has a kink.
            smooth = result.distance[result.near] > 1e-3
            np.testing.assert_allclose(
                result.rows[smooth, column], fd[result.near][smooth], atol=2e-4
            )
            checked += int(smooth.sum())
    assert checked > 100


def test_witness_points_and_normal_agree(proximity, near_command):
    result = proximity.evaluate(near_command, 0.2)
    np.testing.assert_allclose(np.linalg.norm(result.normal, axis=1), 1.0, atol=1e-9)
    gap = np.einsum("ij,ij->i", result.point2 - result.point1, result.normal)
    np.testing.assert_allclose(gap, result.distance[result.near], atol=1e-9)


def test_approach_bound_bounds_every_move(robot, kinematics, proximity):
    rng = np.random.default_rng(2)
    worst = 0.0
    for command in random_commands(robot, rng, 150):
        step = rng.normal(scale=rng.choice([0.01, 0.1, 0.5]), size=16)
        closer = kinematics.distances(command) - kinematics.distances(command + step)
        bound = proximity.approach_bound(step)
        assert np.all(closer <= bound + 1e-9)
        worst = max(worst, float(np.max(closer / np.maximum(bound, 1e-12))))
    assert worst > 0.2  # not vacuous: some pairs come close to the bound


def test_far_pairs_cost_nothing_after_a_full_evaluation(robot, proximity):
    proximity.evaluate(robot.home_command, 0.1)  # full: becomes the reference
    result = proximity.evaluate(robot.home_command + 0.001, 0.1)
    assert result.exact.sum() < proximity.n_pairs / 4


def _capsules_cover_their_links(kinematics) -> float:
    """Largest distance (m) by which a collision-mesh vertex sticks out of its link's capsule
    in the Pinocchio geometry (0 when every vertex is covered)."""
    from robots.urdf import collision_points

    worst = 0.0
    robot = kinematics.config
    objects = {o.name: o for o in kinematics.geometry.geometryObjects}
    for arm in robot.arms:
        for link, points in collision_points(robot.arm_urdf_text(arm)).items():
            obj = objects[link]
            frame = kinematics.model.frames[kinematics.frame_id(link)]
            # The vertices in the geometry frame: the capsule's axis is z, centred at 0.
            in_geometry = (obj.placement.inverse() * frame.placement).act
            local = np.array([in_geometry(p) for p in points])
            half, radius = obj.geometry.halfLength, obj.geometry.radius
            axial = np.clip(local[:, 2], -half, half)
            gap = np.linalg.norm(local - np.c_[np.zeros((len(local), 2)), axial], axis=1)
            worst = max(worst, float(np.max(gap - radius)))
    return worst


def test_the_capsules_cover_the_collision_meshes(kinematics):
    assert _capsules_cover_their_links(kinematics) <= 1e-9
