"""Property-based fuzz over scenario mappings and files: whatever a user (or an adversary)
writes, reading it ends in a valid scenario or a `ScenarioError`, never another exception,
and a scenario that is accepted holds only finite numbers, on the table, that the
environment places as given. Bounded (few examples, no deadline) so it stays a few seconds."""

from __future__ import annotations

import contextlib
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from switchvla.config import load_config
from switchvla.errors import ScenarioError
from switchvla.eval.scenario import FIELDS, TRIGGERS, Scenario, load_scenario_file, parse_scenario
from switchvla.sim.placement import placement_problems

WS1 = load_config(["scene=workstation1"])
TASK_KEYS = [key for t in WS1.tasks for key in (t.name, t.id, t.instruction)]
OBJECTS = [o.name for o in WS1.scene.objects]
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@st.composite
def mostly(draw, good: st.SearchStrategy, bad: st.SearchStrategy = junk) -> object:
    """`good`, and `bad` about one time in four: enough valid input to reach the deep checks."""
    return draw(bad if rarely(draw, 0.25) else good)


def rarely(draw, p: float) -> bool:
    """True with probability about `p`. Hypothesis leans its integers and branches hard to
    the simplest choice; here that is False, and a wide integer spreads the rest evenly."""
    return draw(st.integers(0, 2**32 - 1)) >= (1 - p) * 2**32


# Coordinates around and beyond the table, with the non-finite values mixed in.
coordinate = mostly(
    st.floats(min_value=-0.2, max_value=1.0),
    st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 5.0, 1e300, 10**400]), junk),
)
pose = mostly(st.lists(coordinate, min_size=3, max_size=3), st.lists(coordinate, max_size=4))


def pose_of(name: str) -> st.SearchStrategy:
    """A pose for object `name`: mostly in its own start region (where it is sound, unless
    another object fixed beside it overlaps), else anything."""
    if name not in OBJECTS:
        return pose
    (cx, cy), (hx, hy) = (
        WS1.scene.object(name).region.center,
        WS1.scene.object(name).region.half_extent,
    )
    inside = st.tuples(st.floats(cx - hx, cx + hx), st.floats(cy - hy, cy + hy), coordinate)
    return mostly(inside.map(list), pose)


seconds = mostly(st.floats(min_value=0.1, max_value=30.0), st.one_of(st.floats(), junk))
switch = mostly(
    st.one_of(
        st.sampled_from(TRIGGERS),
        st.floats(min_value=0.1, max_value=30.0),
        st.fixed_dictionaries(
            {"trigger": st.sampled_from(TRIGGERS)}, optional={"seconds": seconds}
        ),
    ),
    st.one_of(
        st.sampled_from(["soon", "", "MID"]),
        seconds,
        st.fixed_dictionaries({"trigger": junk}, optional={"seconds": seconds, "when": junk}),
        junk,
    ),
)
field_values = {
    "name": mostly(st.text(min_size=1, max_size=10)),
    "tasks": mostly(st.lists(mostly(st.sampled_from(TASK_KEYS)), min_size=1, max_size=4)),
    "switches": mostly(st.lists(switch, max_size=4), st.one_of(st.text(max_size=6), junk)),
    "instructions": mostly(st.lists(mostly(st.one_of(st.text(max_size=6), st.none())), max_size=4)),
    "object_poses": mostly(
        st.builds(
            dict,
            st.lists(
                mostly(st.sampled_from(OBJECTS), st.text(max_size=5)).flatmap(
                    lambda name: st.tuples(st.just(name), pose_of(name))
                ),
                min_size=1,
                max_size=3,
            ),
        ),
        st.one_of(st.lists(pose, max_size=2), junk),
    ),
    "seed": mostly(st.integers(min_value=0, max_value=2**70), st.one_of(st.integers(), junk)),
}


@st.composite
def scenario_mappings(draw) -> object:
    """A mapping shaped like a scenario (switches usually one fewer than tasks), each field
    drawn valid or not; now and then an unknown field, or no mapping at all."""
    if rarely(draw, 0.1):
        return draw(junk)
    raw = draw(st.fixed_dictionaries({}, optional=field_values))
    if "tasks" not in raw and not rarely(draw, 0.1):
        raw["tasks"] = draw(field_values["tasks"])
    tasks = raw.get("tasks")
    if isinstance(tasks, list) and not rarely(draw, 0.25):
        count = max(len(tasks) - 1, 0)
        raw["switches"] = draw(st.lists(switch, min_size=count, max_size=count))
    if isinstance(tasks, list) and "instructions" in raw and rarely(draw, 0.5):
        raw["instructions"] = draw(
            st.lists(
                st.one_of(st.text(max_size=6), st.none()), min_size=len(tasks), max_size=len(tasks)
            )
        )
    if rarely(draw, 0.1):
        raw["speed"] = draw(junk)
    return raw


mappings = scenario_mappings()


def assert_sound(scenario: Scenario) -> None:
    """What a scenario the parser accepted may be trusted to hold."""
    assert isinstance(scenario.name, str) and scenario.name
    assert scenario.tasks and len(scenario.resolve(WS1.tasks)) == len(scenario.tasks)
    assert len(scenario.switches) == len(scenario.tasks) - 1
    for s in scenario.switches:
        assert s.trigger in TRIGGERS
        assert (s.seconds is None) == (s.trigger != "time")
        assert s.seconds is None or (math.isfinite(s.seconds) and s.seconds > 0)
    assert not scenario.instructions or len(scenario.instructions) == len(scenario.tasks)
    for name, xy_yaw in scenario.object_poses.items():
        assert name in OBJECTS and len(xy_yaw) == 3
        assert all(type(v) is float and math.isfinite(v) for v in xy_yaw), (name, xy_yaw)
    assert placement_problems(WS1.scene, scenario.object_poses) == []
    assert scenario.seed is None or (type(scenario.seed) is int and scenario.seed >= 0)


@FUZZ
@given(raw=mappings)
def test_any_mapping_parses_into_a_sound_scenario_or_raises_a_scenario_error(raw):
    try:
        scenario = parse_scenario(raw, WS1.tasks, scene=WS1.scene)
    except ScenarioError as error:
        assert str(error).startswith("scenario: ")  # names where, then the field
        return
    assert_sound(scenario)


@FUZZ
@given(raw=mappings)
def test_any_mapping_written_as_a_file_reads_into_a_sound_scenario_or_a_scenario_error(raw):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.yaml"
        path.write_text(yaml.safe_dump(raw))
        try:
            scenario = load_scenario_file(path, WS1.tasks, WS1.scene)
        except ScenarioError as error:
            assert str(error).startswith(f"scenario file {path}: ")
            return
    assert_sound(scenario)


@settings(max_examples=60, deadline=None)
@given(text=st.text(max_size=60))
def test_any_text_in_a_scenario_file_ends_in_a_scenario_or_a_scenario_error(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "text.yaml"
        path.write_text(text)
        with contextlib.suppress(ScenarioError):
            assert_sound(load_scenario_file(path, WS1.tasks, WS1.scene))


# Sound poses: inside the lemon's and the coke bottle's own regions (never on one another).
def _region_pose(name: str):
    obj = WS1.scene.object(name)
    (cx, cy), (hx, hy) = obj.region.center, obj.region.half_extent
    return st.tuples(
        st.floats(cx - hx, cx + hx), st.floats(cy - hy, cy + hy), st.floats(-math.pi, math.pi)
    ).map(list)


@pytest.fixture(scope="module")
def env():
    from tests.conftest import make_env

    env = make_env("workstation1", "sim.render=false")
    yield env
    env.close()


@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    poses=st.fixed_dictionaries(
        {}, optional={"lemon": _region_pose("lemon"), "coke_bottle": _region_pose("coke_bottle")}
    ),
    seed=st.integers(0, 2**31),
)
def test_an_accepted_scenario_places_its_objects_finitely_where_it_says(env, poses, seed):
    """Poses drawn in each object's own region; those the placement check refuses (a region
    overlaps where another object may start, e.g. the coke bottle's and the plate's) are not
    accepted scenarios and are skipped."""
    try:
        scenario = parse_scenario(
            {"tasks": ["R1.1"], "object_poses": poses, "seed": seed}, WS1.tasks, scene=WS1.scene
        )
    except ScenarioError:
        assume(False)
    obs = env.reset(scenario.seed, object_xy_yaw=scenario.object_poses or None)
    for name, placed in obs.object_poses.items():
        assert np.all(np.isfinite(placed)), name
    for name, (x, y, _) in scenario.object_poses.items():
        np.testing.assert_allclose(obs.object_poses[name][:2], [x, y], atol=0.01)


def test_the_fuzzed_fields_are_the_parser_s():
    """The fuzz above draws every field a scenario has (and one it has not)."""
    assert set(field_values) == set(FIELDS)


def test_the_layouts_distinct_seeds_draw_pass_the_placement_check(env):
    """The seeds a pairwise suite's trials get (distinct layouts, seed base 1000) lay the
    objects out as the parser would accept them fixed: on the table, none on another."""
    from robots.transforms import quaternion_yaw
    from switchvla.eval.evaluate import trial_seed
    from switchvla.eval.scenario import builtin_suite

    suite = builtin_suite("pairwise", "workstation1", WS1.tasks)
    for index in range(0, len(suite), 3):
        seed = trial_seed(suite[index], index, len(suite), 0, 1000, "distinct")
        obs = env.reset(seed)
        height = WS1.scene.table.height
        drawn = {}
        for name, pose in obs.object_poses.items():
            assert abs(pose[2] - height - WS1.scene.object(name).half_height) < 0.01, name
            drawn[name] = (float(pose[0]), float(pose[1]), float(quaternion_yaw(pose[3:7])))
        assert placement_problems(WS1.scene, drawn) == [], seed
