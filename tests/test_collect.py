"""`switchvla.collect` records demonstrations, resumes without duplicates (and only with the
dataset's recording spec), and the phases of a recorded episode go pre-contact -> in-contact ->
post-contact."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from switchvla.collect import main as collect_main
from switchvla.config import load_config
from switchvla.data.lerobot_reader import DatasetReader


def collect(out, *extra):
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "switchvla.collect",
            "--scene",
            "workstation1",
            "--tasks",
            "R1.1",
            "R1.4",
            "--out",
            str(out),
            *extra,
            "sim.image_height=64",
            "sim.image_width=64",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


#: A one-episode collection the resume tests reuse; `resume` runs collect in-process on it.
LEMON = ["--scene", "workstation1", "--tasks", "R1.1", "--episodes-per-task"]
SMALL = ["sim.image_height=64", "sim.image_width=64"]


@pytest.fixture(scope="module")
def one_lemon(tmp_path_factory):
    out = tmp_path_factory.mktemp("collected") / "lemon"
    run = collect(out, "--tasks", "R1.1", "--episodes-per-task", "1")
    assert run.returncode == 0, run.stderr
    return out


def resume(out, *extra, episodes="2", overrides=()):
    """Collect into `out` in this process: a refusal comes before any simulator starts."""
    return collect_main([*LEMON, episodes, "--out", str(out), *extra, *SMALL, *overrides])


def refused(capsys, code: int, pattern: str) -> None:
    """The resume exited 2 with one `error:` line (a SpecMismatchError) matching `pattern`."""
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1, err
    assert re.search(pattern, err), err
    assert "the dataset was recorded with another spec" in err


def test_collect_two_episodes_then_resume_without_duplicates(tmp_path):
    out = tmp_path / "demos"
    first = collect(out, "--episodes-per-task", "1")
    assert first.returncode == 0, first.stderr
    reader = DatasetReader(out)
    assert reader.num_episodes == 2
    assert sorted(e.task for e in reader.episodes) == ["lemon_to_plate", "open_cabinet"]
    again = collect(out, "--episodes-per-task", "1")
    assert again.returncode == 0, again.stderr
    assert "nothing to collect" in again.stdout
    assert DatasetReader(out).num_episodes == 2

    default = load_config(["scene=workstation1"]).robot.wrist_camera
    assert reader.spec.wrist_camera == default.to_dict()  # what the images were rendered from
    top = load_config(["scene=workstation1"]).scene.top_camera
    assert reader.spec.top_camera == top.to_dict()
    episode = reader.load_episode(reader.find_episode("lemon_to_plate", 0))
    assert episode.images["top"].shape[1:] == (64, 64, 3)
    phases = episode.phase.astype(int)
    assert phases[0] == 0 and phases[-1] == 2
    assert np.all(np.diff(phases) >= 0)  # pre -> in -> post, never back
    assert episode.contact_state.max() == 1
    in_contact = episode.contact_state.astype(bool)
    assert np.mean(phases[in_contact] >= 1) > 0.9  # the tracker debounces the first frames
    home = reader.home_poses["lemon_to_plate"]
    np.testing.assert_allclose(home, reader.arrays.action[reader.episodes[0].from_index], atol=1e-6)


def test_noisy_collection_records_the_plan_while_executing_off_it(tmp_path):
    """DART: the recorded action is the plan, the recorded state follows plan + noise."""
    out = tmp_path / "noisy"
    run = collect(out, "--episodes-per-task", "1", "--tasks", "R1.1", "--noise-sigma", "0.03")
    assert run.returncode == 0, run.stderr
    clean = tmp_path / "clean"
    assert collect(clean, "--tasks", "R1.1", "--episodes-per-task", "1").returncode == 0
    lag = []
    for root in (clean, out):
        reader = DatasetReader(root)
        e = reader.episodes[0]
        state = reader.arrays.state[e.from_index + 1 : e.from_index + e.length]
        plan = reader.arrays.action[e.from_index : e.from_index + e.length - 1]
        lag.append(np.percentile(np.abs(state - plan)[:, :14].max(axis=1), 90))
    assert lag[1] > 2 * lag[0], lag  # the noisy arm is well off the recorded plan
    bad = collect(tmp_path / "bad", "--episodes-per-task", "1", "--noise-sigma", "-1")
    assert bad.returncode != 0 and "sigma" in bad.stderr


def test_start_state_settings_are_recorded_and_reach_the_model_card(tmp_path):
    """`--prelude-fraction` / `--region-scale` travel with the episodes into `ship`'s card."""
    from switchvla.training.ship import collect_command, collection_settings, dataset_summary

    out = tmp_path / "varied"
    run = collect(
        out, "--tasks", "R1.3", "--episodes-per-task", "1", "--prelude-fraction", "1.0",
        "--region-scale", "1.2",
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    (info,) = DatasetReader(out).episodes
    assert info.extras["prelude"] in {"lemon_to_plate", "coke_to_plate", "open_cabinet"}
    settings = collection_settings(str(out))
    assert (settings.prelude_fraction, settings.region_scale, settings.preludes) == (1.0, 1.2, 1)
    assert "1 start after another task" in dataset_summary(str(out), settings)
    assert collect_command("workstation1", str(out), settings).endswith(
        "--episodes-per-task 1 --out "
        f"{out} --workers 2 --prelude-fraction 1.0 --region-scale 1.2 --tasks cookie_to_plate"
    )


def test_a_demonstration_after_a_missed_grasp_starts_closed_on_nothing_beside_the_object(
    tmp_path,
):
    """`--miss-fraction 1`: the lemon demonstration starts with the gripper closed beside the
    lemon (contact 0), the expert opens, grasps and places it; the card says how."""
    from switchvla.config import load_config
    from switchvla.training.ship import collect_command, collection_settings, dataset_summary

    out = tmp_path / "missed"
    run = collect(
        out, "--tasks", "R1.1", "--episodes-per-task", "1", "--miss-fraction", "1.0",
        "--seed-base", "3",
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    reader = DatasetReader(out)
    (info,) = reader.episodes
    miss = info.extras["miss"]
    assert 0.012 <= miss["clearance"] <= 0.03 and miss["side"] in (-1, 1)
    episode = reader.load_episode(0)
    robot = load_config(["scene=workstation1"]).robot
    gripper = robot.gripper_index(robot.arm_index(info.arm))
    open_width = robot.command_upper[gripper]
    assert episode.state[0, gripper] < 0.3 * open_width  # closed ...
    assert episode.contact_state[0] == 0  # ... on nothing
    # The retry opens first, slowly: the closed empty hand is in several frames, not one.
    reopen = miss["reopen_steps"]
    assert 10 <= reopen <= 16
    assert episode.action[: reopen // 2, gripper].max() < 0.9 * open_width
    assert episode.action[reopen - 1, gripper] > 0.99 * open_width
    closed_empty = (episode.state[:, gripper] < 0.3 * open_width) & (episode.contact_state == 0)
    assert closed_empty[:4].all()
    assert episode.contact_state.max() == 1 and episode.phase[-1] == 2  # then grasps, places
    lemon = episode.object_poses["lemon"][:, :2]
    assert np.linalg.norm(lemon[-1] - lemon[0]) > 0.05  # carried away from where it stood
    settings = collection_settings(str(out))
    assert (settings.miss_fraction, settings.misses, settings.seed_base) == (1.0, 1, 3)
    assert "1 start after a missed grasp" in dataset_summary(str(out), settings)
    assert collect_command("workstation1", str(out), settings).endswith(
        "--miss-fraction 1.0 --tasks lemon_to_plate --seed-base 3"
    )


@pytest.mark.parametrize(
    ("extra", "overrides", "named"),
    [
        ((), ["robot.wrist_camera.rpy=[3.0,0.0,-1.5]"],
         r"robot\.wrist_camera\.rpy: \[3\.14159265, 0\.0, -1\.5707963\] in the dataset, "
         r"\[3\.0, 0\.0, -1\.5\] now"),
        (("--noise-sigma", "0.03"), [],
         r"--noise-sigma: 0\.0 in the dataset, 0\.03 now; --noise-tau: None in the dataset, 0\.7"),
        (("--prelude-fraction", "0.5"), [], r"--prelude-fraction: 0\.0 in the dataset, 0\.5 now"),
        ((), ["sim.image_height=96"], r"image_size: \(64, 64\) in the dataset, \(96, 64\) now"),
        ((), ["sim.control_hz=30"], r"sim\.control_hz: 15 in the dataset, 30 now"),
        ((), ["robot.arms.left.base_xyz=[0.0,0.35,0.0]"],
         r"robot\.mounts\.left\.base_xyz: \[0\.0, 0\.3, 0\.0\] in the dataset, "
         r"\[0\.0, 0\.35, 0\.0\] now"),
        ((), ["robot=dual_xarm7"],
         r"joint_names: \('left/panda_joint1', .*robot_type: 'dual_panda' in the dataset, "
         r"'dual_xarm7' now"),
    ],
    ids=["wrist-camera-mount", "noise", "prelude", "render-size", "control-rate", "arm-mount",
         "robot"],
)  # fmt: skip
def test_resuming_with_another_recording_spec_is_refused_naming_each_field(
    one_lemon, extra, overrides, named, capsys
):
    """Another mount, noise, start state, render size or rate would append episodes that
    `meta/` does not describe: refused, both values named, nothing appended, lock released."""
    refused(capsys, resume(one_lemon, *extra, overrides=overrides), named)
    reader = DatasetReader(one_lemon)
    assert reader.num_episodes == 1
    assert reader.spec.recording["robot.wrist_camera.rpy"] == [3.14159265, 0.0, -1.5707963]
    assert reader.spec.recording["--noise-sigma"] == 0.0
    assert reader.spec.robot["name"] == "dual_panda"  # the robot's identity, recorded
    assert resume(one_lemon, episodes="1") == 0  # the dataset's own settings still resume


def test_a_dataset_from_before_the_recording_was_stored_resumes_on_what_it_records(
    one_lemon, tmp_path, capsys
):
    """Its layout (wrist camera, render size, rate) and the options its episodes noted are
    compared; what it never recorded (here the physics step) cannot be, and is accepted."""
    old = tmp_path / "old"
    shutil.copytree(one_lemon, old)
    sidecar = old / "meta/switchvla.json"
    stored = json.loads(sidecar.read_text())
    del stored["spec"]["recording"]
    sidecar.write_text(json.dumps(stored))

    code = resume(old, "--noise-sigma", "0.03")
    refused(capsys, code, r"--noise-sigma: 0\.0 in the dataset, 0\.03 now")
    code = resume(old, overrides=["robot.wrist_camera.rpy=[3.0,0.0,-1.5]"])
    refused(capsys, code, r"wrist_camera: \{.*'rpy': \[3\.14159265")
    assert DatasetReader(old).num_episodes == 1
    assert resume(old, episodes="1", overrides=["sim.physics_dt=0.001"]) == 0
    assert DatasetReader(old).spec.recording is None  # not claimed after the fact


def test_resuming_a_dataset_whose_seeds_lerobot_dropped_needs_an_explicit_seed_base(tmp_path):
    """LeRobot's edits drop the seeds; resuming without --seed-base could record them again."""
    import argparse

    from switchvla.collect import _check_identified
    from switchvla.errors import ConfigError

    fixture = Path(__file__).parent / "data/fixtures/lerobot-0.6.1/project-deleted"
    episodes = DatasetReader(fixture).episodes
    with pytest.raises(ConfigError, match=r"--seed-base: 3 episodes .* have no recorded seed"):
        _check_identified(argparse.Namespace(seed_base=None, out=fixture), episodes)
    _check_identified(argparse.Namespace(seed_base=100, out=fixture), episodes)
