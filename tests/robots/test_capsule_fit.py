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
