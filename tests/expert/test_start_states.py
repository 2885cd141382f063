"""Demonstrations that start from more of the states a policy meets: where another task left
the scene (`--prelude-fraction`), or from wider placement regions (`--region-scale`)."""

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.expert.recorder import choose_prelude, record_demonstration
from switchvla.expert.solver import PlacoArmSolver
from switchvla.tasks.spec import find_task
from tests.conftest import make_env

WS2 = load_config(["scene=workstation2"])


def test_the_prelude_is_drawn_from_the_seed_at_the_asked_rate_and_never_on_the_same_target():
    task = find_task(WS2.tasks, "red_gum_to_plate")
    assert all(choose_prelude(task, WS2.tasks, s, 0.0) is None for s in range(50))
    chosen = [choose_prelude(task, WS2.tasks, s, 0.3) for s in range(400)]
    assert 0.22 < np.mean([c is not None for c in chosen]) < 0.38
    assert {c.name for c in chosen if c is not None} == {
        "tissue_to_plate",
        "sandwich_to_plate",
        "push_plate",
    }
    assert [choose_prelude(task, WS2.tasks, s, 0.3) for s in range(400)] == chosen  # resumable
    for t in WS2.tasks:
        prelude = choose_prelude(t, WS2.tasks, 3, 1.0)
        assert prelude is not None and prelude.target != t.target
    with pytest.raises(ValueError, match="fraction"):
        choose_prelude(task, WS2.tasks, 0, 1.5)


@pytest.mark.slow
def test_a_demonstration_after_the_plate_was_pushed_starts_there_and_succeeds():
    env = make_env("workstation2")
    config = WS2
    solver = PlacoArmSolver(env.kinematics)
    push = find_task(config.tasks, "push_plate")
    gum = find_task(config.tasks, "red_gum_to_plate")
    with pytest.raises(ValueError, match="target"):
        record_demonstration(env, config, push, 5, solver, prelude=push)
    episode = record_demonstration(env, config, gum, 5, solver, prelude=push)
    env.close()
    plate = episode.object_poses["plate"]
    start_region = config.scene.object("plate").region.center
    assert np.linalg.norm(plate[0, :2] - start_region) > 0.15  # already at the customer
    assert np.linalg.norm(episode.action[0] - config.robot.home_command) < 0.05  # from home
    gum_xy = episode.object_poses["red_gum"][-1, :2]
    assert np.linalg.norm(gum_xy - plate[-1, :2]) < 0.1  # the gum ends on the moved plate
    assert episode.extras["prelude"] == "push_plate"


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--prelude-fraction", "1.5", "--prelude-fraction must be in [0, 1]"),
        ("--region-scale", "0", "--region-scale must be positive"),
    ],
)
def test_collect_refuses_bad_start_state_settings(tmp_path, capsys, flag, value, message):
    from switchvla.collect import main

    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "d"), flag, value])
    assert message in capsys.readouterr().err


def test_region_scale_widens_every_placement_region_and_nothing_else():
    from switchvla.collect import region_overrides

    wide = load_config(["scene=workstation2", *region_overrides(WS2, 1.25)])
    for obj, widened in zip(WS2.scene.objects, wide.scene.objects, strict=True):
        np.testing.assert_allclose(
            widened.region.half_extent, 1.25 * np.asarray(obj.region.half_extent), atol=1e-5
        )
        assert widened.region.center == obj.region.center and widened.size == obj.size
