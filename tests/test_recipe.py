"""Named recipes: every shipped checkpoint's recipe loads and names real commands, bad
overrides fail naming the field, and a shortened workstation1 recipe runs end to end (real
collection, training, estimator, ship, attach) and resumes without redoing a finished stage."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from switchvla.training.recipe import (
    CARD_FILE,
    STATE_FILE,
    RecipeError,
    available,
    load_recipe,
    main,
    run_recipe,
)

SHORT = [
    "recipe.params.episodes_per_task=1",
    "recipe.params.prelude_episodes_per_task=1",
    "recipe.params.state_steps=2",
    "recipe.params.cosine_steps=2",
    "recipe.params.estimator_steps=2",
    "recipe.params.finetune_steps=2",
    "recipe.params.eval_every=2",
    "recipe.params.estimator_eval_every=2",
]


@pytest.mark.parametrize("name", ["workstation1", "workstation2"])
def test_each_shipped_checkpoint_has_a_recipe_of_real_commands(name, capsys):
    assert name in available()
    recipe = load_recipe(name, ["recipe.dry_run=true"])
    assert recipe.dest.name == "checkpoint" and recipe.stages[-1].name == "attach"
    for stage in recipe.stages:
        assert importlib.util.find_spec(stage.module) is not None, stage.module
    run_recipe(recipe)
    printed = capsys.readouterr().out
    assert printed.count("python -m ") == len(recipe.stages)
    assert f"--scene {name}" in printed and f"scene={name}" in printed


@pytest.mark.parametrize("scene", ["workstation1", "workstation2"])
@pytest.mark.parametrize("family", ["mt_act", "diffusion"])
def test_each_baseline_recipe_reuses_the_shipped_data_budget_and_estimator(scene, family, capsys):
    """The paper's baselines get what the shipped policy got: its collect commands (the same
    datasets), its training commands but for the policy (the same budget), its estimator."""
    shipped = {s.name: s for s in load_recipe(scene).stages}
    recipe = load_recipe(f"{scene}-{family}", ["recipe.dry_run=true"])
    stages = {s.name: s for s in recipe.stages}
    assert list(stages) == ["collect", "collect-prelude", "state-policy", "continuation", "ship",
                            "attach"]  # fmt: skip
    for name in ("collect", "collect-prelude"):
        assert stages[name].args == shipped[name].args
    for name in ("state-policy", "continuation"):
        ours = [a for a in stages[name].args if "run_dir" not in a and "init_from" not in a]
        theirs = [a for a in shipped[name].args if "run_dir" not in a and "init_from" not in a]
        theirs = [f"policy={family}" if a == "policy=switchvla" else a for a in theirs]
        assert ours == [a for a in theirs if not a.startswith("policy.p_cur")], name
    assert stages["attach"].args[1] == f"checkpoints/{scene}/pose_estimator.safetensors"
    run_recipe(recipe)
    printed = capsys.readouterr().out
    assert printed.count("python -m ") == 6 and f"policy={family} " in printed


def test_the_xarm7_recipe_records_and_trains_everything_on_that_robot():
    """Every collect and train stage names robot=dual_xarm7 (the estimator and attach read the
    robot from the data it records), the demonstrations are the shipped recipe's counts and
    seeds, and the estimator is its own, not the Pandas' (refused on another robot)."""
    shipped = {s.name: s for s in load_recipe("workstation1").stages}
    stages = {s.name: s for s in load_recipe("workstation1-xarm7").stages}
    for name in ("collect", "collect-prelude", "state-policy"):
        assert "robot=dual_xarm7" in stages[name].args, name
    for name in ("collect", "collect-prelude"):
        ours = [a for a in stages[name].args if a != "robot=dual_xarm7" and "data/" not in a]
        assert ours == [a for a in shipped[name].args if "data/" not in a], name
    assert stages["attach"].args[1].startswith("outputs/recipes/workstation1-xarm7/estimator/")


def test_bad_recipes_and_overrides_name_what_is_wrong(tmp_path, capsys):
    with pytest.raises(RecipeError, match=r"unknown fields \['colour'\]"):
        load_recipe("workstation1", ["recipe.colour=red"])
    with pytest.raises(RecipeError, match=r"recipe overrides look like recipe\.FIELD=VALUE"):
        load_recipe("workstation1", ["train.steps=3"])
    with pytest.raises(RecipeError, match="no such recipe; valid: workstation1, workstation1-"):
        load_recipe("workstation9")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nwork_dir: w\ndest: d\nstages: [{name: a}]\n")
    with pytest.raises(RecipeError, match=r"stages\[0\] needs a name and a module"):
        load_recipe(str(bad))
    assert main(["recipe=workstation9"]) == 2
    assert "no such recipe" in capsys.readouterr().err


def test_a_changed_stage_runs_again_and_only_it(tmp_path):
    base = [f"recipe.work_dir={tmp_path}"]
    one, other = load_recipe("workstation1", base), load_recipe(
        "workstation1", [*base, "recipe.params.state_steps=7"]
    )
    changed = [a.name for a, b in zip(one.stages, other.stages, strict=True)
               if a.fingerprint != b.fingerprint]  # fmt: skip
    assert changed == ["state-policy"]


@pytest.mark.slow
def test_a_shortened_workstation1_recipe_runs_end_to_end_and_resumes(tmp_path, capsys):
    from switchvla.config import load_config
    from switchvla.policies.loading import camera_overrides, load_policy

    overrides = [f"recipe.work_dir={tmp_path}", f"recipe.params.data_dir={tmp_path}/data", *SHORT]
    recipe = load_recipe("workstation1", overrides)
    dest = run_recipe(recipe)
    card = (dest / CARD_FILE).read_text()
    assert "Made by the recipe `python -m switchvla.train recipe=workstation1`" in card
    assert "## Pose estimator (`pose_estimator.safetensors`)" in card
    assert not [f.name for f in dest.iterdir() if f.suffix == ".pt"]  # nothing pickled
    finished = json.loads((tmp_path / STATE_FILE).read_text())["finished"]
    assert list(finished) == [stage.name for stage in recipe.stages]

    # The checkpoint is what `run` and `eval` load: a camera policy on the tilted wrist view.
    config = load_config(["scene=workstation1", *camera_overrides(dest, scene="workstation1")])
    policy = load_policy(dest, config, device="cpu")
    assert policy.policy.config.observation == "state" and len(policy.additions) == 3
    assert np.isclose(config.robot.wrist_camera.rpy[0], -2.7053)

    # Killed after the estimator: the next run skips what finished and redoes the rest.
    for name in ("ship", "attach"):
        del finished[name]
    (tmp_path / STATE_FILE).write_text(json.dumps({"recipe": "workstation1", "finished": finished}))
    capsys.readouterr()
    run_recipe(recipe)
    printed = capsys.readouterr().out
    assert printed.count(": done") == len(recipe.stages) - 2
    assert "[7/8] ship: the continuation" in printed and "[8/8] attach: the estimator" in printed
