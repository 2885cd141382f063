"""Scenario files and built-in suites: parsing, and errors that name the field."""

from pathlib import Path

import pytest

from switchvla.config import load_config
from switchvla.eval.scenario import builtin_suite, load_scenario_file, parse_scenario

WS1 = load_config(["scene=workstation1"])


def test_builtin_suites_follow_the_paper():
    assert len(builtin_suite("single", "workstation1", WS1.tasks)) == 4
    pairwise = builtin_suite("pairwise", "workstation1", WS1.tasks)
    assert len(pairwise) == 36  # 12 ordered pairs x early/mid/late
    assert {s.case for s in pairwise} == {"early", "mid", "late"}
    (long,) = builtin_suite("long", "workstation1", WS1.tasks)
    assert long.name == "LR1" and long.case == "long"
    assert long.tasks == (
        "lemon_to_plate",
        "cookie_to_plate",
        "coke_to_plate",
        "lemon_to_plate",
        "coke_to_plate",
        "open_cabinet",
    )
    assert all(s.trigger == "mid" for s in long.switches)


def test_a_scenario_file_with_paraphrases_poses_and_times(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "tasks: [R1.1, open_cabinet, R1.3]\n"
        "switches: [mid, {trigger: time, seconds: 4.5}]\n"
        "instructions: [put the lemon on the plate, null, null]\n"
        "object_poses: {lemon: [0.45, -0.25, 0.0]}\n"
        "seed: 3\n"
    )
    scenario = load_scenario_file(path, WS1.tasks)
    assert scenario.name == "mine" and scenario.case == "long"
    assert scenario.switches[1].seconds == 4.5
    tasks = scenario.resolve(WS1.tasks)
    assert scenario.instruction(0, tasks[0]) == "put the lemon on the plate"
    assert scenario.instruction(1, tasks[1]) == "slide open upper cabinet"
    assert scenario.object_poses["lemon"] == (0.45, -0.25, 0.0)


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (
            {"tasks": ["R1.1", "R1.2"], "switches": ["soon"]},
            r"trigger 'soon' invalid; valid: \['early'",
        ),
        ({"tasks": ["R1.1", "R1.2"], "switches": []}, "2 tasks need 1 switches, got 0"),
        ({"tasks": ["R1.1", "R7.7"], "switches": ["mid"]}, "unknown task 'R7.7'; valid"),
        (
            {"tasks": ["R1.1", "R1.2"], "switches": [{"trigger": "time"}]},
            "needs positive 'seconds'",
        ),
        ({"tasks": []}, "'tasks' must be a non-empty list"),
        ({"tasks": ["R1.1"], "speed": 2}, r"unknown fields \['speed'\]"),
    ],
)
def test_bad_scenarios_are_refused_with_the_reason(raw, message):
    with pytest.raises(ValueError, match=message):
        parse_scenario(raw, WS1.tasks)


def test_missing_or_broken_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_scenario_file(tmp_path / "none.yaml", WS1.tasks)
    broken = tmp_path / "broken.yaml"
    broken.write_text("tasks: [R1.1\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_scenario_file(broken, WS1.tasks)
    with pytest.raises(ValueError, match="unknown suite 'random'"):
        builtin_suite("random", "workstation1", WS1.tasks)


@pytest.mark.parametrize(
    ("file", "scene"),
    [
        ("workstation1-demo.yaml", "workstation1"),
        ("workstation2-demo.yaml", "workstation2"),
        ("workstation2-sandwich.yaml", "workstation2"),
        ("example-paraphrase.yaml", "workstation1"),
    ],
)
def test_the_shipped_scenario_files_parse_on_their_scene(file, scene):
    """The README's commands run these files: each names tasks of its own scene."""
    tasks = load_config([f"scene={scene}"]).tasks
    scenario = load_scenario_file(Path(__file__).parents[2] / "configs" / "scenarios" / file, tasks)
    resolved = scenario.resolve(tasks)  # ids and names both resolve to the scene's tasks
    assert resolved and all(task in tasks for task in resolved)
    assert len(scenario.switches) == len(scenario.tasks) - 1


def test_the_paraphrase_suite_says_single_and_pairwise_in_held_out_words():
    from switchvla.config import load_config
    from switchvla.eval.scenario import builtin_suite
    from switchvla.tasks.phrasing import Phrasebook

    config = load_config(["scene=workstation1"])
    book = Phrasebook.from_dict(config.raw["phrasing"])
    suite = builtin_suite("paraphrase", "workstation1", config.tasks, book)
    plain = builtin_suite("single", "workstation1", config.tasks) + builtin_suite(
        "pairwise", "workstation1", config.tasks
    )
    assert [s.name for s in suite] == [s.name + ":paraphrase" for s in plain]
    assert [s.case for s in suite] == [s.case for s in plain]
    for scenario in suite:
        for index, task in enumerate(scenario.resolve(config.tasks)):
            said = scenario.instruction(index, task)
            assert said in book.phrasings(task, "held_out")
    # seeded by the scenario's name: the same words every run, different across scenarios
    again = builtin_suite("paraphrase", "workstation1", config.tasks, book)
    assert [s.instructions for s in again] == [s.instructions for s in suite]
    assert len({s.instructions[0] for s in suite}) > 10
    with pytest.raises(ValueError, match="needs a phrasebook"):
        builtin_suite("paraphrase", "workstation1", config.tasks)
