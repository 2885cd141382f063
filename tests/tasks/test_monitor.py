"""Phase tracking, success checks and failure detectors on hand-made states."""

import numpy as np
import pytest

from switchvla.config import load_config
from switchvla.tasks.monitor import Criteria, FailureCause, Phase, PhaseTracker, TaskMonitor
from switchvla.tasks.spec import find_task, load_tasks
from tests.tasks.states import make_obs

WS1 = load_config(["scene=workstation1"])
WS2 = load_config(["scene=workstation2"])


def monitor_for(config, task_name, **kwargs):
    return TaskMonitor(find_task(config.tasks, task_name), config.scene, config.criteria, **kwargs)


def moving_joints(step):
    joints = WS1.robot.home_command.copy()
    joints[7] += 0.01 * step  # the right arm keeps moving: no halt
    return joints


def lemon_path():
    """Lemon at its start, grasped, lifted 12 cm, carried over the plate."""
    start = WS1.scene.object("lemon").region.center
    plate = WS1.scene.object("plate").region.center
    h = WS1.scene.table.height + WS1.scene.object("lemon").half_height
    return start, plate, h


def test_the_eight_paper_tasks_with_their_instructions():
    instructions = {t.instruction for t in WS1.tasks} | {t.instruction for t in WS2.tasks}
    assert instructions == {
        "pick up lemon place on plate",
        "pick up coke bottle place on plate",
        "pick up cookie place on plate",
        "slide open upper cabinet",
        "pick up red gum place on plate",
        "pick up tissue place on plate",
        "pick up sandwich place on plate",
        "push plate to customer",
    }
    assert find_task(WS1.tasks, "R1.4").kind == "slide_open"
    assert find_task(WS2.tasks, "push plate to customer").destination == "customer_zone"


def test_bad_task_entries_name_the_field_and_choices():
    entry = dict(
        name="x",
        id="X",
        instruction="x",
        kind="pick_place",
        arm="middle",
        target="lemon",
        destination="plate",
    )
    with pytest.raises(ValueError, match=r"arm 'middle' invalid; valid: \['left', 'right'\]"):
        load_tasks([entry], WS1.scene, ("left", "right"))
    with pytest.raises(ValueError, match="target 'banana' invalid"):
        load_tasks([dict(entry, arm="left", target="banana")], WS1.scene, ("left", "right"))
    with pytest.raises(ValueError, match="kind 'juggle' invalid"):
        load_tasks([dict(entry, arm="left", kind="juggle")], WS1.scene, ("left", "right"))
    with pytest.raises(ValueError, match=r"unknown task 'R9\.9'"):
        find_task(WS1.tasks, "R9.9")


def test_phase_tracker_debounces_contact():
    tracker = PhaseTracker(
        "right", "lemon", Criteria(contact_enter_frames=2, contact_exit_frames=3)
    )
    sequence = [
        set(),
        {"lemon"},
        set(),
        {"lemon"},
        {"lemon"},
        set(),
        set(),
        {"lemon"},
        set(),
        set(),
        set(),
    ]
    phases = [tracker.update({"right": frozenset(s)}) for s in sequence]
    assert phases[:4] == [Phase.PRE_CONTACT] * 4  # one frame of contact is not enough
    assert phases[4:10] == [Phase.IN_CONTACT] * 6  # short gaps do not end the contact
    assert phases[10] == Phase.POST_CONTACT


def run(monitor, frames):
    for obs in frames:
        monitor.update(obs)
    monitor.finish()
    return monitor


def test_placed_on_the_plate_is_a_success():
    start, plate, h = lemon_path()
    frames = [make_obs(WS1, 0, joints=moving_joints(0))]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, h)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(1, 4)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, h + 0.12)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(4, 8)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*plate, h + 0.01)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(8, 12)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*plate, h + 0.008)}, None, moving_joints(k))
        for k in range(12, 20)
    ]
    monitor = run(monitor_for(WS1, "lemon_to_plate"), frames)
    assert monitor.success and not monitor.failed
    assert monitor.phase == Phase.POST_CONTACT


def test_lifted_then_dropped_is_a_drop_not_a_success():
    start, _, h = lemon_path()
    frames = [
        make_obs(WS1, k, {"lemon": (*start, h)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(0, 3)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, h + 0.12)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(3, 8)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, h + 0.12)}, None, moving_joints(k))
        for k in range(8, 12)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, h)}, None, moving_joints(k)) for k in range(12, 20)
    ]
    monitor = run(monitor_for(WS1, "lemon_to_plate"), frames)
    assert not monitor.success
    assert [cause for _, cause in monitor.failures] == [FailureCause.DROPPED]


def test_dropped_onto_the_plate_from_above_is_not_a_drop():
    start, plate, h = lemon_path()
    frames = [
        make_obs(WS1, k, {"lemon": (*start, h + 0.01 * k)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(0, 8)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*plate, h + 0.06)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(8, 12)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*plate, h + 0.008)}, None, moving_joints(k))
        for k in range(12, 20)
    ]
    monitor = run(monitor_for(WS1, "lemon_to_plate"), frames)
    assert monitor.success and not monitor.failed


def test_released_beside_the_plate_is_misplaced():
    start, plate, h = lemon_path()
    beside = (plate[0], plate[1] - 0.2)
    frames = [
        make_obs(WS1, k, {"lemon": (*start, h)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(0, 4)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*beside, h + 0.005)}, {"right": {"lemon"}}, moving_joints(k))
        for k in range(4, 8)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*beside, h)}, None, moving_joints(k)) for k in range(8, 16)
    ]
    monitor = run(monitor_for(WS1, "lemon_to_plate"), frames)
    assert not monitor.success
    assert [cause for _, cause in monitor.failures] == [FailureCause.MISPLACED]


def test_touching_another_object_is_advancing_to_a_wrong_place():
    frames = [
        make_obs(WS1, k, None, {"right": {"coke_bottle"}}, moving_joints(k)) for k in range(3)
    ]
    monitor = run(monitor_for(WS1, "lemon_to_plate"), frames)
    assert FailureCause.WRONG_PLACE in [cause for _, cause in monitor.failures]
    tolerant = run(monitor_for(WS1, "lemon_to_plate", tolerated=frozenset({"coke_bottle"})), frames)
    assert FailureCause.WRONG_PLACE not in [cause for _, cause in tolerant.failures]


def test_no_motion_is_a_halt_and_no_contact_is_a_neglect():
    criteria = Criteria(halt_s=1.0, neglect_s=2.0)
    task = find_task(WS1.tasks, "lemon_to_plate")
    still = TaskMonitor(task, WS1.scene, criteria)
    run(still, [make_obs(WS1, k) for k in range(16)])
    assert [c for _, c in still.failures] == [FailureCause.HALTED]
    wandering = TaskMonitor(task, WS1.scene, criteria)
    run(wandering, [make_obs(WS1, k, joints=moving_joints(k)) for k in range(31)])
    assert [c for _, c in wandering.failures] == [FailureCause.NEGLECTED]


def test_door_and_push_goals():
    door = monitor_for(WS1, "open_cabinet")
    run(door, [make_obs(WS1, k, door=0.02 * k, joints=moving_joints(k)) for k in range(10)])
    assert door.success  # 0.18 of 0.20 m, released
    plate = WS2.scene.object("plate")
    zone = WS2.scene.zone("customer_zone")
    h = WS2.scene.table.height + plate.half_height
    push = monitor_for(WS2, "push_plate")
    frames = [make_obs(WS2, 0, {"plate": (*plate.region.center, h)}, joints=moving_joints(0))]
    frames += [
        make_obs(WS2, k, {"plate": (*zone.xy, h)}, joints=moving_joints(k)) for k in range(1, 5)
    ]
    assert run(push, frames).success
    assert not np.isclose(plate.region.center[0], zone.xy[0])
