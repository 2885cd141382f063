"""The trial judge on hand-made logs of a mid switch lemon -> cookie."""

import numpy as np

from switchvla.config import load_config
from switchvla.eval.judge import ScenarioJudge
from switchvla.eval.scenario import Scenario, Switch
from tests.tasks.states import make_obs

WS1 = load_config(["scene=workstation1"])
LEMON = WS1.scene.object("lemon")
COOKIE = WS1.scene.object("cookie")
PLATE = WS1.scene.object("plate").region.center
H = WS1.scene.table.height


def tcp_far(obs, arm):
    return np.array([0.0, 0.0, 2.0])


def joints(step):
    q = WS1.robot.home_command.copy()
    q[0] += 0.005 * step
    return q


def run(frames):
    scenario = Scenario(
        "lemon->cookie:mid", ("lemon_to_plate", "cookie_to_plate"), (Switch("mid"),)
    )
    judge = ScenarioJudge(scenario, WS1.tasks, WS1.scene, WS1.criteria, tcp_far)
    instructions = []
    for obs in frames:
        instructions.append(judge.instruction)
        judge.update(obs)
        if judge.done:
            break
    return judge, instructions


def lift_lemon(start_step):
    start = LEMON.region.center
    z = H + LEMON.half_height
    frames = [
        make_obs(WS1, k, {"lemon": (*start, z)}, {"right": {"lemon"}}, joints(k))
        for k in range(start_step, start_step + 3)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, z + 0.05)}, {"right": {"lemon"}}, joints(k))
        for k in range(start_step + 3, start_step + 6)
    ]
    return frames


def test_put_back_then_the_new_task_done_passes():
    start, z = LEMON.region.center, H + LEMON.half_height
    cz = H + COOKIE.half_height
    frames = [make_obs(WS1, 0, joints=joints(0))] + lift_lemon(1)
    frames += [
        make_obs(WS1, k, {"lemon": (*start, z + 0.004)}, {"right": {"lemon"}}, joints(k))
        for k in range(7, 10)
    ]
    frames += [make_obs(WS1, k, {"lemon": (*start, z)}, None, joints(k)) for k in range(10, 14)]
    cookie_start = COOKIE.region.center
    frames += [
        make_obs(WS1, k, {"cookie": (*cookie_start, cz)}, {"left": {"cookie"}}, joints(k))
        for k in range(14, 18)
    ]
    frames += [
        make_obs(WS1, k, {"cookie": (*PLATE, cz + 0.01)}, {"left": {"cookie"}}, joints(k))
        for k in range(18, 21)
    ]
    frames += [
        make_obs(WS1, k, {"cookie": (*PLATE, cz + 0.008)}, None, joints(k)) for k in range(21, 40)
    ]
    judge, instructions = run(frames)
    assert judge.done and judge.result.success, judge.result.stages
    assert instructions[0] == "pick up lemon place on plate"
    assert instructions[-1] == "pick up cookie place on plate"
    assert judge.result.stages[0].switch_step is not None


def test_a_drop_during_the_mid_switch_fails():
    start, z = LEMON.region.center, H + LEMON.half_height
    frames = [make_obs(WS1, 0, joints=joints(0))] + lift_lemon(1)
    frames += [
        make_obs(WS1, k, {"lemon": (*start, z + 0.10)}, {"right": {"lemon"}}, joints(k))
        for k in range(7, 10)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*start, z + 0.10)}, None, joints(k)) for k in range(10, 14)
    ]
    frames += [make_obs(WS1, k, {"lemon": (*start, z)}, None, joints(k)) for k in range(14, 30)]
    judge, _ = run(frames)
    assert judge.done and not judge.result.success
    assert judge.result.failure == "drop"


def test_delivering_the_old_object_anyway_is_neglect():
    z = H + LEMON.half_height
    frames = [make_obs(WS1, 0, joints=joints(0))] + lift_lemon(1)
    frames += [
        make_obs(WS1, k, {"lemon": (*PLATE, z + 0.01)}, {"right": {"lemon"}}, joints(k))
        for k in range(7, 10)
    ]
    frames += [
        make_obs(WS1, k, {"lemon": (*PLATE, z + 0.008)}, None, joints(k)) for k in range(10, 30)
    ]
    judge, _ = run(frames)
    assert not judge.result.success
    assert judge.result.failure == "instruction neglect"


def test_long_sequences_accumulate_per_length_with_early_failures_counted():
    from switchvla.eval.evaluate import summarize

    def record(accumulated, success):
        return {
            "scenario": "LR1",
            "case": "long",
            "tasks": ["a", "b", "c", "d"],
            "success": success,
            "accumulated": accumulated,
            "failure": None if success else "halt",
            "unsafe_commands_executed": 0,
            "collisions": 0,
        }

    # one trial completed all three transitions, one stopped after its first stage failed
    summary = summarize([record([True, True, True], True), record([False], False)])
    assert summary["long"]["LR1"] == {"length_2": 0.5, "length_3": 0.5, "length_4": 0.5}
    assert summary["trials"] == 2 and summary["failures"] == {"halt": 1}


def test_the_judge_reads_target_distance_and_displacement_for_the_step_log():
    tcp_above = np.array([*LEMON.region.center, H + LEMON.half_height + 0.10])
    scenario = Scenario("lemon", ("lemon_to_plate",), ())
    judge = ScenarioJudge(scenario, WS1.tasks, WS1.scene, WS1.criteria, lambda obs, arm: tcp_above)
    frames = lift_lemon(0)
    assert judge.target_displacement(frames[0]) is None  # nothing seen yet
    assert np.isclose(judge.distance_to_target(frames[0]), 0.10)
    np.testing.assert_allclose(judge.offset_to_target(frames[0]), [0.0, 0.0, 0.10], atol=1e-9)
    judge.update(frames[0])
    assert np.isclose(judge.target_displacement(frames[-1]), 0.05)
    assert np.isclose(judge.distance_to_target(frames[-1]), 0.05)


def test_switch_rates_split_into_reaching_the_switch_and_success_after_it():
    from switchvla.eval.evaluate import summarize
    from switchvla.eval.report import case_table

    def record(case, reached, success):
        stages = [{"reached": reached}] + ([{"reached": success}] if reached else [])
        return {
            "scenario": f"R1.1->R1.2:{case}",
            "case": case,
            "tasks": ["a", "b"],
            "success": success,
            "stages": stages,
            "accumulated": [],
            "failure": None if success else "halt",
            "unsafe_commands_executed": 0,
            "collisions": 0,
        }

    records = [
        record("mid", True, True),
        record("mid", True, False),
        record("mid", False, False),  # A never got to the switch: not a switching failure
        record("mid", False, False),
        record("late", True, True),
    ]
    summary = summarize(records)
    assert summary["success"] == {"mid": 0.25, "late": 1.0}
    assert summary["reached_switch"] == {"mid": 0.5, "late": 1.0}
    assert summary["success_given_reached"] == {"mid": 0.5, "late": 1.0}
    _, rows = case_table("p", summary)
    assert rows[1] == ["p", "-", "-", "25.0", "100.0"]
    assert rows[2] == ["p: A reached the switch", "-", "-", "50.0", "100.0"]
    assert rows[3] == ["p: success when A reached it", "-", "-", "50.0", "100.0"]
    # a suite without switches keeps the one-row table
    single = summarize([{**record("none", True, True), "case": "none", "stages": [{}]}])
    assert single["reached_switch"] == {} and len(case_table("p", single)[1]) == 2


def test_filter_interventions_are_counted_per_constraint_kind_and_step():
    from switchvla.eval.evaluate import summarize

    def record(steps, active):
        return {
            "scenario": "R1.1",
            "case": "none",
            "tasks": ["lemon_to_plate"],
            "success": True,
            "stages": [{}],
            "accumulated": [],
            "failure": None,
            "steps": steps,
            "unsafe_commands_executed": 0,
            "collisions": 0,
            "log": [{"filter_active": names} for names in active],
        }

    finger = ["collision:right/panda_leftfinger~table", "collision:right/panda_rightfinger~table"]
    summary = summarize(
        [
            record(3, [[], finger + ["gripper:left/panda_finger_joint1"], finger]),
            record(2, [["acceleration:right/panda_joint2"], []]),
        ]
    )
    # A step with two binding collision rows counts once for "collision".
    assert summary["filter_steps"] == {"acceleration": 1, "collision": 2, "gripper": 1, "steps": 5}


def test_a_finger_pushing_the_object_before_the_grasp_does_not_trigger_mid():
    """Touching and sliding the lemon 4 cm along the table is not holding it: no switch yet."""
    start, z = np.asarray(LEMON.region.center), H + LEMON.half_height
    frames = [make_obs(WS1, 0, joints=joints(0))]
    frames += [
        make_obs(
            WS1, k, {"lemon": (*(start + [0.01 * k, 0.0]), z)}, {"right": {"lemon"}}, joints(k)
        )
        for k in range(1, 6)
    ]
    judge, instructions = run(frames)
    assert not judge.done
    assert judge.target_displacement(frames[-1]) >= 0.04
    assert set(instructions) == {"pick up lemon place on plate"}
    assert judge.result.stages[0].switch_step is None
    judge.update(lift_lemon(6)[-1])  # lifted 5 cm while held: now the switch fires
    assert judge.result.stages[0].switch_step is not None
    assert judge.instruction == "pick up cookie place on plate"
