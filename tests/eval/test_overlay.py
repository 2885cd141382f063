"""The video banner: size, the behavior's colour, the contact bar, and bad input."""

import numpy as np
import pytest

from switchvla.eval.overlay import BANNER_HEIGHT, BEHAVIOR_COLORS, annotate


def frame() -> np.ndarray:
    return np.full((32, 256, 3), 90, dtype=np.uint8)


@pytest.mark.parametrize(("behavior", "name"), [(0, "forward"), (1, "rollback"), (2, "advance")])
def test_banner_shows_the_behavior_colour(behavior, name):
    out = annotate(frame(), time_s=1.0, instruction="x", behavior=behavior, contact_probability=0)
    assert out.shape == (32 + BANNER_HEIGHT, 256, 3)
    np.testing.assert_array_equal(out[:32], frame())  # the cameras are untouched
    assert tuple(out[32 + 4, 6]) == BEHAVIOR_COLORS[name]


def test_contact_bar_fills_red_above_the_threshold():
    held = annotate(frame(), time_s=0, instruction="x", behavior=0, contact_probability=0.9)
    free = annotate(frame(), time_s=0, instruction="x", behavior=0, contact_probability=0.1)
    pixel = (32 + 8, 84 + 20)  # a quarter along the bar (the threshold mark is at half)
    assert tuple(held[pixel]) == (200, 50, 50)
    assert tuple(free[pixel]) != (200, 50, 50)


def test_scale_enlarges_the_cameras():
    out = annotate(frame(), time_s=0, instruction="x", behavior=0, contact_probability=0, scale=2)
    assert out.shape == (64 + BANNER_HEIGHT, 512, 3)


def test_bad_behavior_and_scale_are_named():
    with pytest.raises(ValueError, match="behavior 5"):
        annotate(frame(), time_s=0, instruction="x", behavior=5, contact_probability=0)
    with pytest.raises(ValueError, match="scale"):
        annotate(frame(), time_s=0, instruction="x", behavior=0, contact_probability=0, scale=0)
