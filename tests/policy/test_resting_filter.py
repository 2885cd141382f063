"""The resting filter: averages a resting object's estimates away from the hands, holds the
mean while a hand is near, passes a held object's estimates through (real Pinocchio TCPs)."""

from __future__ import annotations

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.policies.loading import resting_filter
from switchvla.runtime.resting_filter import RestingFilterSettings

ESTIMATED = ("red_gum", "tissue", "sandwich", "plate")


@pytest.fixture(scope="module")
def config():
    return load_config(["scene=workstation2"])


@pytest.fixture()
def rig(config):
    """A filter for workstation2, the robot at home, both grippers open."""
    f = resting_filter(config, ESTIMATED)
    joints = config.robot.home_command.astype(float)
    joints[config.robot.gripper_indices] = config.robot.command_upper[config.robot.gripper_indices]
    return f, joints


def pose(xyz, yaw: float = 0.0) -> np.ndarray:
    return np.array([*xyz, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def frame(tissue: np.ndarray, plate: np.ndarray | None = None) -> dict[str, np.ndarray]:
    plate = pose([0.43, 0.0, 0.76]) if plate is None else plate
    return {"red_gum": pose([0.46, -0.28, 0.77]), "sandwich": pose([0.46, 0.26, 0.77]),
            "tissue": tissue, "plate": plate}  # fmt: skip


def far_point(f, joints) -> np.ndarray:
    """A point on the table over 30 cm from both TCPs."""
    tcps = f.tcp_positions(joints)
    for xyz in ([0.8, 0.0, 0.77], [0.3, 0.0, 0.77], [0.8, 0.5, 0.77], [0.8, -0.5, 0.77]):
        if np.linalg.norm(tcps - np.array(xyz), axis=1).min() > 0.3:
            return np.array(xyz)
    raise AssertionError(f"no far point from TCPs {tcps}")


def swung_away(config, f, joints, point) -> np.ndarray:
    """`joints` with the right arm's base joint turned until both TCPs are 20 cm from `point`."""
    first = config.robot.arm_slice(config.robot.arm_index("right")).start
    for turn in (0.8, -0.8, 1.2, -1.2):
        swung = joints.copy()
        swung[first] += turn
        if np.linalg.norm(f.tcp_positions(swung) - point, axis=1).min() > 0.2:
            return swung
    raise AssertionError("no base turn takes the TCPs 20 cm away")


def test_picked_objects_are_filtered_and_the_rest_pass_through(config, rig):
    f, joints = rig
    assert f.objects == ("red_gum", "tissue", "sandwich")  # the pick-and-place targets
    plate = pose([0.43, 0.01, 0.76])
    assert f(frame(pose(far_point(f, joints)), plate), joints)["plate"] is plate
    off = load_config(["scene=workstation2", "perception.resting_filter.enabled=false"])
    assert resting_filter(off, ESTIMATED) is None


def test_far_from_the_hands_the_estimates_are_averaged(rig):
    f, joints = rig
    truth = far_point(f, joints)
    rng = np.random.default_rng(0)
    raw_errors, out_errors = [], []
    for _ in range(40):
        raw = pose(truth + rng.normal(0.0, 0.01, 3) * [1, 1, 0], yaw=rng.normal(0.3, 0.05))
        out = f(frame(raw), joints)["tissue"]
        raw_errors.append(np.linalg.norm(raw[:3] - truth))
        out_errors.append(np.linalg.norm(out[:3] - truth))
        assert np.isclose(np.linalg.norm(out[3:]), 1.0)
    assert out_errors[-1] < 0.005 < np.median(raw_errors)  # 1 cm noise, mean of 40 frames
    yaw = 2 * np.arctan2(out[6], out[3])
    assert abs(yaw - 0.3) < 0.03


def test_a_hand_near_holds_the_mean_and_a_lifting_hand_takes_the_raw(config, rig):
    f, joints = rig
    right = config.robot.arm_index("right")
    grip = config.robot.gripper_indices[right]
    tcp = f.tcp_positions(joints)[right]
    rest = tcp + [0.0, 0.0, -0.04]  # the object 4 cm under the right TCP
    for _ in range(5):  # seen with the hand swung away: the filter learns where it rests
        f(frame(pose(rest)), swung_away(config, f, joints, rest))
    # The hand is near: a raw estimate pulled 3 cm towards the hand is not followed.
    pulled = pose(rest + [0.03, 0.0, 0.0])
    out = f(frame(pulled), joints)["tissue"]
    np.testing.assert_allclose(out[:3], rest, atol=1e-9)
    # The gripper closes on it (2.8 cm a finger): held, but until the hand has moved it is
    # where it rested, whatever the estimate over the closing hand says.
    closed = joints.copy()
    closed[grip] = 0.028
    assert f.tracks["tissue"].held_by is None
    np.testing.assert_allclose(f(frame(pulled), closed)["tissue"][:3], rest, atol=1e-9)
    assert f.tracks["tissue"].held_by == right
    np.testing.assert_allclose(f(frame(pulled), closed)["tissue"][:3], rest, atol=1e-9)
    # Lifted (the hand 2 cm or more from where it closed): the raw estimate follows the hand.
    lifted_joints = swung_away(config, f, joints, rest)
    lifted_joints[grip] = 0.028
    lifted = pose(f.tcp_positions(lifted_joints)[right] + [0.0, 0.0, -0.04])
    np.testing.assert_allclose(f(frame(lifted), lifted_joints)["tissue"], lifted)
    # Released: it rests where it was put; the mean starts again.
    released = lifted_joints.copy()
    released[grip] = joints[grip]
    np.testing.assert_allclose(f(frame(lifted), released)["tissue"], lifted)
    assert f.tracks["tissue"].held_by is None and f.tracks["tissue"].weight == 0


def test_a_gripper_closed_on_nothing_leaves_the_object_where_it_rests(config, rig):
    f, joints = rig
    right = config.robot.arm_index("right")
    grip = config.robot.gripper_indices[right]
    rest = f.tcp_positions(joints)[right] + [0.0, 0.0, -0.04]
    f(frame(pose(rest)), swung_away(config, f, joints, rest))
    closing = joints.copy()
    closing[grip] = 0.02
    f(frame(pose(rest + [0.0, 0.0, 0.05])), closing)  # closing near it: held
    empty = joints.copy()
    empty[grip] = 0.0  # closed fully: nothing between the fingers
    out = f(frame(pose(rest + [0.0, 0.0, 0.08])), empty)["tissue"]
    np.testing.assert_allclose(out[:3], rest, atol=1e-9)
    assert f.tracks["tissue"].held_by is None
    # The empty hand rises and the raw estimate with it: not a move, the mean holds.
    raised = swung_away(config, f, joints, rest)
    for _ in range(10):
        tcp = f.tcp_positions(raised)[right]
        out = f(frame(pose(tcp + [0.0, 0.0, -0.04])), raised)["tissue"]
    np.testing.assert_allclose(out[:3], rest, atol=1e-9)


def moves(f, joints, first, tissue_to, plate_from, plate_to, frames: int = 8) -> list:
    """Rest the tissue at `first` for 10 frames, then estimate it at `tissue_to` with the
    plate estimated at `plate_to` instead of `plate_from`: the filter's outputs."""
    for _ in range(10):
        f(frame(pose(first), pose(plate_from)), joints)
    return [f(frame(pose(tissue_to), pose(plate_to)), joints)["tissue"][:3] for _ in range(frames)]


def test_an_object_on_a_pushed_plate_is_averaged_anew(rig):
    f, joints = rig
    assert f.carriers == {"plate": pytest.approx(0.12)}  # push_plate's target, its radius
    first = far_point(f, joints)
    shift = np.array([0.0, 0.10, 0.0])
    under = first + [0.05, 0.0, -0.01]  # the tissue rests on the plate, 5 cm off its centre
    outputs = moves(f, joints, first, first + shift, under, under + shift)
    np.testing.assert_allclose(outputs[0], first, atol=1e-9)  # one frame is not a move
    np.testing.assert_allclose(outputs[-1], first + shift, atol=1e-9)
    assert f.tracks["tissue"].weight < 8


def test_estimates_that_jump_with_nothing_to_move_the_object_leave_the_mean(rig):
    """The plate pushed beside the tissue (not under it), no hand near: the estimator is off."""
    f, joints = rig
    first = far_point(f, joints)
    beside = first + [0.0, -0.30, -0.01]
    outputs = moves(f, joints, first, first + [0.0, 0.10, 0.0], beside, beside + [0.0, 0.1, 0.0])
    np.testing.assert_allclose(outputs[-1], first, atol=1e-9)


def test_an_object_a_hand_came_near_may_have_been_knocked(config, rig):
    f, joints = rig
    tcp = f.tcp_positions(joints)[1]
    first = tcp + [0.0, 0.0, -0.08]  # 8 cm under the right TCP at home: within touch_m
    away = swung_away(config, f, joints, first)
    for _ in range(10):  # rests with the hands 20 cm away (small weights)
        f(frame(pose(first)), away)
    assert not f.tracks["tissue"].touched
    f(frame(pose(first)), joints)  # the hand comes by
    assert f.tracks["tissue"].touched
    tcps = f.tcp_positions(away)
    knocked = next(
        first + d
        for d in ([0.0, 0.1, 0.0], [0.0, -0.1, 0.0], [0.1, 0.0, 0.0], [-0.1, 0.0, 0.0])
        if np.linalg.norm(tcps - (first + d), axis=1).min() > 0.16
    )
    outputs = [f(frame(pose(knocked)), away)["tissue"][:3] for _ in range(8)]
    np.testing.assert_allclose(outputs[-1], knocked, atol=1e-9)


def test_reset_forgets_the_episode(rig):
    f, joints = rig
    f(frame(pose(far_point(f, joints))), joints)
    f.reset()
    assert f.tracks["tissue"].weight == 0


@pytest.mark.parametrize(
    "raw, message",
    [
        ({"radius": 1.0}, r"unknown fields \['radius'\]"),
        ({"objects": "all"}, "'picked' or a list"),
        ({"near_m": 0.0}, "near_m must be > 0"),
        ({"touch_m": -0.1}, "touch_m must be > 0"),
        ({"open_fraction": 1.5}, r"open_fraction must be in \(0, 1\)"),
    ],
)
def test_bad_settings_name_the_field(raw, message):
    with pytest.raises(ValueError, match=message):
        RestingFilterSettings.from_dict(raw)


def test_objects_the_estimator_does_not_estimate_are_refused(config):
    bad = load_config(["scene=workstation2", "perception.resting_filter.objects=[tissue,mug]"])
    with pytest.raises(ValueError, match=r"\['mug'\]: not estimated; valid"):
        resting_filter(bad, ESTIMATED)


def test_the_policy_bench_times_the_filter_of_a_camera_policy(rig):
    from types import SimpleNamespace

    from switchvla.bench.policy import resting_filter_times
    from switchvla.runtime.additions import ComposedPolicy
    from switchvla.runtime.estimated_poses import EstimatedPoses

    f, joints = rig
    poses = frame(pose(far_point(f, joints)))
    estimated = EstimatedPoses.__new__(EstimatedPoses)  # a reader that returns fixed poses
    estimated.reader = lambda obs: poses
    camera_policy = ComposedPolicy(SimpleNamespace(), [estimated, f])
    timed = resting_filter_times(camera_policy, SimpleNamespace(joint_positions=joints), 20)
    assert timed["n"] == 20 and 0 < timed["median_ms"] <= timed["p99_ms"]
    bare = ComposedPolicy(SimpleNamespace(), [])
    assert resting_filter_times(bare, None) is None  # a policy without one
