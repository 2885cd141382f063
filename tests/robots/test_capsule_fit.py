import numpy as np

from robots.capsule_fit import fit_capsule, point_segment_distance


def test_capsule_covers_every_point_of_a_random_cloud():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(500, 3)) * [0.2, 0.05, 0.03] + [0.1, -0.2, 0.3]
    capsule = fit_capsule(points)
    assert np.all(point_segment_distance(points, capsule) <= capsule.radius + 1e-9)


def test_capsule_of_a_cylinder_is_tight():
    theta = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = np.stack([0.04 * np.cos(theta), 0.04 * np.sin(theta)], axis=1)
    points = np.concatenate([np.c_[ring, np.full(64, z)] for z in np.linspace(-0.1, 0.1, 11)])
    capsule = fit_capsule(points)
    assert abs(capsule.radius - 0.04) < 1e-6
    assert abs(capsule.b - capsule.a)[2] < 0.2  # the caps take over at both ends
    assert np.all(point_segment_distance(points, capsule) <= capsule.radius + 1e-9)


def test_padding_grows_the_radius_only():
    points = np.random.default_rng(1).uniform(-0.1, 0.1, size=(100, 3))
    plain, padded = fit_capsule(points), fit_capsule(points, padding=0.01)
    assert abs(padded.radius - plain.radius - 0.01) < 1e-12
    np.testing.assert_allclose(padded.a, plain.a)


def test_several_capsules_cover_the_cloud_and_hug_an_l_shape_tighter():
    """An L-shaped cloud (an upper arm and its elbow housing): one capsule swallows the corner's
    empty space, two cover the same points with less volume."""
    from robots.capsule_fit import _volume, fit_capsules

    rng = np.random.default_rng(2)
    arm = rng.uniform([-0.02, -0.02, 0.0], [0.02, 0.02, 0.3], size=(400, 3))
    housing = rng.uniform([0.0, -0.03, 0.24], [0.15, 0.03, 0.3], size=(300, 3))
    points = np.concatenate([arm, housing])
    one = fit_capsules(points, 1)
    two = fit_capsules(points, 2, padding=0.004)
    assert len(one) == 1 and len(two) == 2
    covered = np.min([point_segment_distance(points, c) - c.radius for c in two], axis=0)
    assert np.all(covered <= 1e-9)
    assert all(c.radius >= 0.004 for c in two)
    assert sum(_volume(c) for c in fit_capsules(points, 2)) < 0.8 * _volume(one[0])


def test_a_capsule_count_below_one_is_refused():
    import pytest

    from robots.capsule_fit import fit_capsules

    with pytest.raises(ValueError, match="at least 1"):
        fit_capsules(np.zeros((4, 3)), 0)
