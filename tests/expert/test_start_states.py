"""Demonstrations that start from more of the states a policy meets: where another task left
the scene (`--prelude-fraction`), after a missed grasp (`--miss-fraction`), or from wider
placement regions (`--region-scale`)."""

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.data.lerobot_reader import first_actions
from switchvla.expert.recorder import choose_miss, choose_prelude, record_demonstration
from switchvla.expert.scripts import GraspMiss, TaskScripts, Variation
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


def test_a_miss_is_drawn_from_the_seed_at_the_asked_rate_and_only_for_picks():
    gum = find_task(WS2.tasks, "red_gum_to_plate")
    push = find_task(WS2.tasks, "push_plate")
    assert all(choose_miss(gum, s, 0.0) is None for s in range(50))
    assert all(choose_miss(push, s, 1.0) is None for s in range(50))  # no top grasp to miss
    chosen = [choose_miss(gum, s, 0.25) for s in range(400)]
    assert 0.18 < np.mean([c is not None for c in chosen]) < 0.32
    assert [choose_miss(gum, s, 0.25) for s in range(400)] == chosen  # resumable
    misses = [c for c in chosen if c is not None]
    assert {m.side for m in misses} == {-1, 1}
    assert all(0.012 <= m.clearance <= 0.03 and 0.0 <= m.lift <= 0.12 for m in misses)
    assert all(10 <= m.reopen_steps <= 16 for m in misses)  # the retry opens slowly
    with pytest.raises(ValueError, match="miss fraction"):
        choose_miss(gum, 0, -0.1)


def test_a_missed_pick_needs_a_pick_task():
    scripts = TaskScripts(WS2.robot, WS2.scene, solver=None)
    with pytest.raises(ValueError, match="pick_place"):
        scripts.missed_pick(
            find_task(WS2.tasks, "push_plate"),
            obs=None,
            start=WS2.robot.home_command,
            v=Variation.sample(np.random.default_rng(0)),
            miss=GraspMiss(0.02, 1, 0.0),
        )


def test_home_poses_leave_out_demonstrations_that_start_after_a_miss():
    """A home pose is the mean first action; a demonstration after a miss starts beside the
    object, so it only counts for a task that has no other."""

    class Info:
        def __init__(self, task, start, extras):
            self.task, self.from_index, self.extras = task, start, extras

    actions = np.arange(4, dtype=float)[:, None] * np.ones((1, 3))
    episodes = [
        Info("a", 0, {}),
        Info("a", 1, {"miss": {"clearance": 0.02}}),
        Info("a", 2, {}),
        Info("b", 3, {"miss": {"clearance": 0.02}}),
    ]
    firsts = first_actions(episodes, actions)
    np.testing.assert_allclose(np.mean(firsts["a"], axis=0), [1.0, 1.0, 1.0])  # rows 0 and 2
    np.testing.assert_allclose(firsts["b"], [[3.0, 3.0, 3.0]])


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
        ("--miss-fraction", "2", "--miss-fraction must be in [0, 1]"),
        ("--region-scale", "0", "argument --region-scale: 0 is out of range; valid: finite"),
    ],
)
def test_collect_refuses_bad_start_state_settings(tmp_path, capsys, flag, value, message):
    from switchvla.collect import main

    assert main(["--out", str(tmp_path / "d"), flag, value]) == 2
    assert message in capsys.readouterr().err


def test_region_scale_widens_every_placement_region_and_nothing_else():
    from switchvla.collect import region_overrides

    wide = load_config(["scene=workstation2", *region_overrides(WS2, 1.25)])
    for obj, widened in zip(WS2.scene.objects, wide.scene.objects, strict=True):
        np.testing.assert_allclose(
            widened.region.half_extent, 1.25 * np.asarray(obj.region.half_extent), atol=1e-5
        )
        assert widened.region.center == obj.region.center and widened.size == obj.size
