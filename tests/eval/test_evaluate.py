"""Which layout each trial sees, and a resumed evaluation that would mix two seed rules."""

from __future__ import annotations

import pytest

from switchvla.eval.evaluate import ResumeMismatch, run_trials, trial_path, trial_seed
from switchvla.eval.scenario import Scenario
from switchvla.eval.stored_trial import TrialFileError
from switchvla.io_utils import write_json

SUITE = [Scenario(f"s{i}", ("lemon_to_plate",), ()) for i in range(3)]


def stored(scenario: str, trial: int, seed: int, **fields) -> dict:
    """A trial record as `run_trials` writes it (less the step log)."""
    verdict = {"case": "none", "tasks": ["lemon_to_plate"], "success": True, "accumulated": []}
    counts = {"failure": None, "unsafe_commands_executed": 0, "collisions": 0}
    return {"scenario": scenario, "trial": trial, "seed": seed, **verdict, **counts, **fields}


def seeds(trials: int, layouts: str) -> list[list[int]]:
    return [
        [trial_seed(s, i, len(SUITE), k, 1000, layouts) for k in range(trials)]
        for i, s in enumerate(SUITE)
    ]


def test_distinct_layouts_give_every_trial_of_a_suite_its_own_seed():
    assert seeds(1, "distinct") == [[1000], [1001], [1002]]
    two = seeds(2, "distinct")
    assert sorted(x for row in two for x in row) == list(range(1000, 1006))
    assert [row[0] for row in two] == [1000, 1001, 1002]  # more trials keep those run already


def test_shared_layouts_and_a_scenario_s_own_seed():
    assert seeds(2, "shared") == [[1000, 1001]] * 3
    own = Scenario("own", ("lemon_to_plate",), (), seed=7)
    assert [trial_seed(own, 2, 3, k, 1000, "distinct") for k in range(2)] == [7, 8]


def test_a_stored_trial_of_another_seed_rule_is_refused(tmp_path):
    write_json(trial_path(tmp_path, SUITE[1], 0), stored("s1", 0, 1000))
    with pytest.raises(ResumeMismatch, match=r"s1/000.json was run with seed 1000.*seed 1001"):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="distinct")
    with pytest.raises(ValueError, match="layouts 'mixed' invalid"):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="mixed")


def test_a_subset_of_cases_runs_each_trial_on_its_seed_in_the_whole_suite(tmp_path):
    from switchvla.eval.scenario import Switch

    suite = [
        Scenario("a:early", ("lemon_to_plate", "coke_to_plate"), (Switch("early"),)),
        Scenario("a:late", ("lemon_to_plate", "coke_to_plate"), (Switch("late"),)),
    ]
    for k in range(2):  # stored as the whole suite's run left them: seeds 1001 and 1003
        seed = trial_seed(suite[1], 1, 2, k, 1000, "distinct")
        write_json(trial_path(tmp_path, suite[1], k), stored("a:late", k, seed))
    speed: dict = {}
    records = run_trials([], "scripted", suite, 2, tmp_path, cases={"late"}, throughput=speed)
    assert sorted(r["seed"] for r in records) == [1001, 1003]  # nothing run, nothing refused
    assert speed["trials_run"] == 0 and speed["trials_per_minute"] is None
    with pytest.raises(ValueError, match=r"cases \['mid'\] invalid here; this suite holds"):
        run_trials([], "scripted", suite, 2, tmp_path, cases={"mid"})


def test_a_stored_trial_of_another_policy_is_refused(tmp_path):
    """Same seeds, another checkpoint (or the same folder name over new weights): refused."""
    write_json(
        trial_path(tmp_path, SUITE[0], 0),
        stored("s0", 0, 1000, policy="sha256:0123456789abcdef"),
    )
    with pytest.raises(
        ResumeMismatch, match=r"s0/000.json was run by policy sha256:0123.*scripted"
    ):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="distinct")


def test_the_policy_identity_is_the_checkpoints_files_not_its_folder_name(tmp_path):
    from switchvla.eval.evaluate import policy_identity

    first, second = tmp_path / "a", tmp_path / "b"
    for folder, content in ((first, b"weights"), (second, b"other weights")):
        folder.mkdir()
        (folder / "config.json").write_text("{}")
        (folder / "model.safetensors").write_bytes(content)
    assert policy_identity("scripted") == "scripted"
    assert policy_identity(str(first)) != policy_identity(str(second))
    before = policy_identity(str(first))
    (first / "config.json").write_text('{"step": 1}')  # the config is part of the policy
    assert policy_identity(str(first)) != before
    before = policy_identity(str(first))
    (first / "pose_estimator.safetensors").write_bytes(b"an estimator")  # attached: another
    (first / "pose_estimator.json").write_text("{}")
    assert policy_identity(str(first)) != before
    assert policy_identity(str(first / "model.safetensors")) == policy_identity(str(first))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("null\n", r"s0/000.json holds NoneType 'null', not a trial record: delete it"),
        ("[1, 2]\n", r"s0/000.json holds list '\[1, 2\]', not a trial record"),
        ('{"scenario": "s0", "trial": 0}\n', r"s0/000.json lacks fields \['seed', 'case'"),
    ],
)
def test_a_stored_trial_that_is_not_a_record_is_refused_naming_the_file(
    tmp_path, content, message
):
    """JSON that is no trial record would crash the summary later: refused up front."""
    path = trial_path(tmp_path, SUITE[0], 0)
    path.parent.mkdir(parents=True)
    path.write_text(content)
    with pytest.raises(TrialFileError, match=message):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="distinct")
    assert path.read_text() == content  # left for the user to look at


def test_a_stored_trial_with_wrong_types_or_of_another_trial_is_refused(tmp_path):
    path = trial_path(tmp_path, SUITE[0], 0)
    write_json(path, stored("s0", 0, 1000, collisions="none"))
    with pytest.raises(TrialFileError, match=r"fields of the wrong type \{'collisions': 'none'\}"):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="distinct")
    write_json(path, stored("s2", 0, 1000))
    with pytest.raises(TrialFileError, match=r"holds trial 0 of scenario 's2', not trial 0 of"):
        run_trials([], "scripted", SUITE, 1, tmp_path, layouts="distinct")


def test_a_torn_stored_trial_is_removed_to_run_again(tmp_path):
    from switchvla.eval.stored_trial import read_trial

    path = trial_path(tmp_path, SUITE[0], 0)
    path.parent.mkdir(parents=True)
    path.write_text('{"scenario": "s0", "tri')
    assert read_trial(path, "s0", 0) is None and not path.exists()
