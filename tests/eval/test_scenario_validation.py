"""Scenario files are checked at the boundary: a value that would run and be scored as if it
meant something (a NaN pose, an object off the table or on the plate, `switches: banana`) is a
`ScenarioError` naming the file and the field, and every scenario shipped or generated passes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from switchvla.config import load_config
from switchvla.errors import ScenarioError, UserError
from switchvla.eval.scenario import (
    Scenario,
    builtin_suite,
    load_scenario_file,
    parse_scenario,
)
from switchvla.sim.placement import keep_out_boxes, placeable_area, placement_problems

WS1 = load_config(["scene=workstation1"])
WS2 = load_config(["scene=workstation2"])
PAIR = {"tasks": ["R1.1", "R1.2"], "switches": ["mid"]}
SCENARIOS = Path(__file__).parents[2] / "configs" / "scenarios"


def parse(**fields) -> Scenario:
    return parse_scenario({**PAIR, **fields}, WS1.tasks, scene=WS1.scene)


def test_a_scenario_error_is_a_user_error_and_a_value_error():
    with pytest.raises(ScenarioError) as caught:
        parse(switches="banana")
    assert isinstance(caught.value, UserError) and isinstance(caught.value, ValueError)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_object_pose_is_refused(bad):
    with pytest.raises(ScenarioError, match=r"object_poses.lemon\[0\] must be finite, got"):
        parse(object_poses={"lemon": [bad, -0.28, 0.0]})
    with pytest.raises(ScenarioError, match=r"object_poses.lemon\[2\] must be finite"):
        parse(object_poses={"lemon": [0.48, -0.28, bad]})


def test_a_nan_pose_in_a_file_is_refused_naming_the_file_and_the_field(tmp_path):
    path = tmp_path / "nan.yaml"
    path.write_text("tasks: [R1.1]\nobject_poses: {lemon: [.nan, -0.28, 0.0]}\n")
    with pytest.raises(
        ScenarioError, match=rf"scenario file {path}: object_poses.lemon\[0\] must be finite"
    ):
        load_scenario_file(path, WS1.tasks, WS1.scene)


def test_an_object_off_the_table_is_refused_with_the_placeable_area():
    with pytest.raises(
        ScenarioError,
        match=r"object_poses.lemon \[5, -0.28, 0\] is off the table: .* x -0.066..0.866",
    ):
        parse(object_poses={"lemon": [5.0, -0.28, 0.0]})


def test_an_object_hanging_over_the_table_edge_is_refused():
    """The origin is on the table but half the lemon is not: it would tip off."""
    edge = WS1.scene.table.center_xy[1] - 0.5 * WS1.scene.table.size[1]
    with pytest.raises(ScenarioError, match=r"object_poses.lemon .* is off the table"):
        parse(object_poses={"lemon": [0.48, edge + 0.01, 0.0]})


def test_an_object_placed_on_the_plate_is_refused_as_overlapping():
    with pytest.raises(
        ScenarioError, match=r"object_poses.lemon .* overlaps where plate may start"
    ):
        parse(object_poses={"lemon": [0.50, 0.0, 0.0]})
    with pytest.raises(
        ScenarioError,
        match=r"object_poses.plate \[0.5, 0, 0\] overlaps lemon at \[0.52, 0, 0\]: centres 0.020",
    ):
        parse(object_poses={"plate": [0.50, 0.0, 0.0], "lemon": [0.52, 0.0, 0.0]})


def test_an_object_placed_on_another_task_target_is_refused_as_overlapping():
    with pytest.raises(ScenarioError, match=r"object_poses.lemon .* overlaps where coke_bottle"):
        parse(object_poses={"lemon": [0.65, -0.17, 0.0]})


def test_an_object_inside_a_fixture_is_refused():
    with pytest.raises(ScenarioError, match=r"object_poses.lemon .* overlaps cabinet_pillar \(x"):
        parse(object_poses={"lemon": [0.80, 0.40, 0.0]})


def test_fixtures_and_doors_above_the_objects_do_not_keep_them_out():
    """The cabinet's floor and door hang above every object: only its pillar stands on the
    table (workstation1); workstation2 has nothing on its table."""
    for obj in WS1.scene.objects:
        assert [box.name for box in keep_out_boxes(WS1.scene, obj)] == ["cabinet_pillar"]
    assert all(keep_out_boxes(WS2.scene, obj) == () for obj in WS2.scene.objects)


def test_an_unknown_object_is_refused_when_the_file_is_read_with_the_valid_names():
    with pytest.raises(
        ScenarioError, match=r"object_poses: unknown object 'banana'; valid: \['lemon', 'coke"
    ):
        parse(object_poses={"banana": [0.48, -0.28, 0.0]})
    with pytest.raises(ScenarioError, match="unknown object 'red_gum'"):
        parse(object_poses={"red_gum": [0.48, -0.28, 0.0]})  # an object of the other scene


def test_object_poses_given_as_a_list_are_refused():
    with pytest.raises(ScenarioError, match="'object_poses' must be a mapping of object name"):
        parse(object_poses=[[0.48, -0.28, 0.0]])


@pytest.mark.parametrize(
    "pose", [[0.48, -0.28], [0.48, -0.28, 0.0, 1.0], "0.48 -0.28 0", {"x": 0.48}, 0.48]
)
def test_an_object_pose_that_is_not_x_y_yaw_is_refused(pose):
    with pytest.raises(ScenarioError, match=r"object_poses.lemon must be \[x, y, yaw\]"):
        parse(object_poses={"lemon": pose})


@pytest.mark.parametrize("value", ["0.48", True, None, [0.48]])
def test_a_pose_coordinate_that_is_not_a_number_is_refused(value):
    with pytest.raises(ScenarioError, match=r"object_poses.lemon\[0\] must be a number, got"):
        parse(object_poses={"lemon": [value, -0.28, 0.0]})


def test_switches_given_as_text_are_refused_not_read_letter_by_letter():
    with pytest.raises(ScenarioError, match="'switches' must be a list, got str 'banana'"):
        parse_scenario({"tasks": ["R1.1"] * 7, "switches": "banana"}, WS1.tasks, scene=WS1.scene)
    with pytest.raises(ScenarioError, match="'switches' must be a list, got str 'mid'"):
        parse(switches="mid")


@pytest.mark.parametrize("seconds", [-1, 0, -0.5, math.nan, math.inf, "4", True, 10**400])
def test_a_time_switch_needs_positive_finite_seconds(seconds):
    with pytest.raises(ScenarioError, match=r"switches\[0\]"):
        parse(switches=[{"trigger": "time", "seconds": seconds}])


@pytest.mark.parametrize("seconds", [-1, 4.0])
def test_seconds_on_a_phase_trigger_are_refused(seconds):
    """`{trigger: mid, seconds: -1}` was accepted and the seconds silently ignored."""
    with pytest.raises(
        ScenarioError, match=r"switches\[0\].seconds is only read by trigger 'time', not 'mid'"
    ):
        parse(switches=[{"trigger": "mid", "seconds": seconds}])


@pytest.mark.parametrize(
    ("switch", "message"),
    [
        (-2.0, r"switches\[0\]: trigger 'time' needs positive 'seconds', got -2.0"),
        (math.nan, r"switches\[0\].seconds must be finite"),
        (True, r"switches\[0\] must be a trigger name \['early'"),
        ({"trigger": "mid", "when": 1}, r"switches\[0\] has unknown fields \['when'\]"),
        ({"trigger": ["mid"]}, r"switches\[0\].trigger \['mid'\] invalid; valid: \['early'"),
        (None, r"switches\[0\] must be a trigger name"),
    ],
)
def test_a_malformed_switch_is_refused_naming_it(switch, message):
    with pytest.raises(ScenarioError, match=message):
        parse(switches=[switch])


@pytest.mark.parametrize("seed", ["abc", -1, 1.5, True, [3]])
def test_a_seed_that_is_not_a_whole_number_is_refused(seed):
    with pytest.raises(ScenarioError, match="'seed' must be a whole number >= 0, got"):
        parse(seed=seed)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"tasks": "R1.1"}, "'tasks' must be a non-empty list of task names, got str"),
        ({"tasks": ["R1.1", 2]}, r"tasks\[1\] must be a task name, id or instruction, got int"),
        ({"tasks": ["R1.1", "R7.7"]}, r"tasks\[1\]: unknown task 'R7.7'; valid: \['lemon"),
        ({"instructions": "put it there"}, "'instructions' must be a list, got str"),
        ({"instructions": ["a", 3]}, r"instructions\[1\] must be text or null, got int"),
        ({"instructions": ["a"]}, r"one entry \(or null\) per task: 2, got 1"),
        ({"name": ""}, "'name' must be non-empty text"),
        ({"name": ["x"]}, "'name' must be non-empty text, got list"),
        ({1: 2}, r"unknown fields \['1'\]; valid: \['name', 'tasks'"),
    ],
)
def test_other_malformed_fields_are_refused_naming_the_field(fields, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario({**PAIR, **fields}, WS1.tasks, scene=WS1.scene)


@pytest.mark.parametrize("content", ["", "[R1.1, R1.2]\n", "banana\n"])
def test_a_file_that_is_not_a_mapping_is_refused_naming_it(tmp_path, content):
    path = tmp_path / "odd.yaml"
    path.write_text(content)
    with pytest.raises(ScenarioError, match=rf"scenario file {path}: a scenario is a mapping"):
        load_scenario_file(path, WS1.tasks, WS1.scene)


def test_a_valid_scenario_parses_to_the_same_values_as_before():
    scenario = parse(
        name="mine",
        switches=[4],
        instructions=["put the lemon on the plate", None],
        object_poses={"lemon": [0.45, -0.25, 0.0], "coke_bottle": [0.6, -0.18, 1]},
        seed=3,
    )
    assert scenario.switches[0].trigger == "time" and scenario.switches[0].seconds == 4.0
    assert scenario.object_poses == {"lemon": (0.45, -0.25, 0.0), "coke_bottle": (0.6, -0.18, 1.0)}
    assert all(type(v) is float for pose in scenario.object_poses.values() for v in pose)
    assert scenario.seed == 3 and scenario.instructions == ("put the lemon on the plate", None)


@pytest.mark.parametrize(
    "file",
    ["workstation1-demo", "workstation2-demo", "workstation2-sandwich", "example-paraphrase"],
)
def test_the_shipped_scenario_files_pass_every_check_on_their_scene(file):
    config = WS1 if file.startswith(("workstation1", "example")) else WS2
    scenario = load_scenario_file(SCENARIOS / f"{file}.yaml", config.tasks, config.scene)
    assert placement_problems(config.scene, scenario.object_poses) == []


def _as_mapping(scenario: Scenario) -> dict:
    switches = [
        s.trigger if s.seconds is None else {"trigger": s.trigger, "seconds": s.seconds}
        for s in scenario.switches
    ]
    return {"name": scenario.name, "tasks": list(scenario.tasks), "switches": switches}


@pytest.mark.parametrize("config", [WS1, WS2], ids=["workstation1", "workstation2"])
@pytest.mark.parametrize("suite", ["single", "pairwise", "long"])
def test_every_built_in_suite_scenario_passes_the_parser_unchanged(config, suite):
    for scenario in builtin_suite(suite, config.scene.name, config.tasks):
        again = parse_scenario(_as_mapping(scenario), config.tasks, scene=config.scene)
        assert again == scenario


@pytest.mark.parametrize("config", [WS1, WS2], ids=["workstation1", "workstation2"])
def test_every_start_region_lies_in_the_placeable_area_clear_of_fixtures(config):
    """Distinct layouts draw each object anywhere in its region: every corner of every region
    is a sound pose for its object, so no seed can draw one the parser would refuse."""
    for obj in config.scene.objects:
        (cx, cy), (hx, hy) = obj.region.center, obj.region.half_extent
        area = placeable_area(config.scene, obj)
        for x in (cx - hx, cx + hx):
            for y in (cy - hy, cy + hy):
                assert area.distance(x, y) == 0.0, (obj.name, x, y)
                for box in keep_out_boxes(config.scene, obj):
                    assert box.distance(x, y) >= obj.footprint_radius, (obj.name, box.name)
