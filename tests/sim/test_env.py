"""The workstation environment: scenes compile and step cleanly, cameras see different things,
resets are reproducible, and bad input is refused with a message that names the field."""

import numpy as np
import pytest

from switchvla.config import group_choices, load_config
from tests.conftest import make_env

PAPER_TASKS = {  # the paper's two workstations and their four tasks each
    "workstation1": {"lemon_to_plate", "coke_to_plate", "cookie_to_plate", "open_cabinet"},
    "workstation2": {"red_gum_to_plate", "tissue_to_plate", "sandwich_to_plate", "push_plate"},
}


@pytest.mark.parametrize("scene", sorted(PAPER_TASKS))
def test_each_paper_workstation_compiles_with_its_tasks_and_objects_on_the_table(scene):
    """The scene config names the paper's tasks, every object a task touches is a body of the
    compiled model, and after a reset each object rests on the table within the workspace."""
    assert scene in group_choices("scene")
    config = load_config([f"scene={scene}"])
    assert {task.name for task in config.tasks} == PAPER_TASKS[scene]
    env = make_env(scene)
    try:
        for task in config.tasks:
            assert env.model.body(task.target).id > 0, task.target
        poses = env.reset(0).object_poses
        table = env.model.geom("table")
        centre, half = env.data.geom_xpos[table.id], env.model.geom_size[table.id]
        top = centre[2] + half[2]
        assert set(poses) == {o.name for o in config.scene.objects}
        for name, pose in poses.items():
            assert np.all(np.isfinite(pose)), name
            assert np.all(np.abs(pose[:2] - centre[:2]) < half[:2]), (name, pose[:3])
            assert top < pose[2] < top + 0.15, (name, pose[2], top)  # resting on the table
    finally:
        env.close()


def test_scene_steps_at_15_hz_without_mujoco_warnings(scene_env):
    obs = scene_env.reset(0)
    for _ in range(15):
        obs = scene_env.step(scene_env.robot.home_command)
    assert obs.step == 15
    assert obs.time_s == pytest.approx(1.0, abs=1e-6)
    assert scene_env.warnings() == {}
    assert scene_env.robot_contacts() == []


def test_images_are_not_constant_and_differ_between_cameras(scene_env):
    obs = scene_env.reset(0)
    assert set(obs.images) == {"left_wrist", "right_wrist", "top"}
    for image in obs.images.values():
        assert image.shape == (128, 128, 3) and image.dtype == np.uint8
        assert image.std() > 5.0
    names = list(obs.images)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            difference = np.abs(obs.images[names[i]].astype(int) - obs.images[names[j]].astype(int))
            assert difference.mean() > 5.0, (names[i], names[j])


def test_observation_holds_joints_objects_and_contacts(scene_env):
    obs = scene_env.reset(0)
    assert obs.joint_positions.shape == (16,)
    np.testing.assert_allclose(obs.joint_positions, scene_env.robot.home_command, atol=0.02)
    assert set(obs.object_poses) == {o.name for o in scene_env.scene.objects}
    for name, pose in obs.object_poses.items():
        obj = scene_env.scene.object(name)
        assert pose.shape == (7,)
        assert pose[2] == pytest.approx(scene_env.scene.table.height + obj.half_height, abs=0.01)
    assert obs.gripper_contacts == {"left": frozenset(), "right": frozenset()}


def test_reset_is_deterministic_per_seed(scene_env):
    first = scene_env.reset(7)
    poses_a = first.object_poses
    image_a = first.images["top"]
    second = scene_env.reset(7)
    for name in poses_a:
        np.testing.assert_array_equal(poses_a[name], second.object_poses[name])
    np.testing.assert_array_equal(image_a, second.images["top"])
    other = scene_env.reset(8)
    moved = [not np.allclose(poses_a[n][:2], other.object_poses[n][:2]) for n in poses_a]
    assert any(moved)


def test_object_starts_stay_in_their_regions(scene_env):
    for seed in range(5):
        obs = scene_env.reset(seed)
        for obj in scene_env.scene.objects:
            x, y = obs.object_poses[obj.name][:2]
            centre, half = np.array(obj.region.center), np.array(obj.region.half_extent)
            assert np.all(np.abs(np.array([x, y]) - centre) <= half + 0.01), obj.name


def test_wrong_action_shape_names_the_expected_layout(scene_env):
    scene_env.reset(0)
    with pytest.raises(ValueError, match=r"shape \(15,\).*\(16,\)"):
        scene_env.step(np.zeros(15))


def test_non_finite_action_without_filter_raises_and_never_reaches_physics():
    env = make_env("workstation1", "sim.safety_filter=false", "sim.render=false")
    env.reset(0)
    before = env.data.qpos.copy()
    action = env.robot.home_command.copy()
    action[3] = np.nan
    with pytest.raises(ValueError, match="left/panda_joint4"):
        env.step(action)
    np.testing.assert_array_equal(env.data.qpos, before)


def test_unknown_names_list_the_valid_choices():
    with pytest.raises(ValueError, match=r"unknown scene 'kitchen'; valid: \['workstation1'"):
        load_config(["scene=kitchen"])
    with pytest.raises(ValueError, match="unknown robot 'ur5'"):
        load_config(["robot=ur5"])
    with pytest.raises(ValueError, match=r"unknown camera 'front'.*'top'"):
        make_env("workstation1", "sim.cameras=[top,front]")
    env = make_env("workstation1", "sim.render=false")
    with pytest.raises(ValueError, match="unknown object 'banana'"):
        env.reset(0, object_xy_yaw={"banana": (0.5, 0.0, 0.0)})


def test_object_pose_override_places_the_object():
    env = make_env("workstation2", "sim.render=false")
    obs = env.reset(0, object_xy_yaw={"red_gum": (0.40, -0.30, 0.0)})
    np.testing.assert_allclose(obs.object_poses["red_gum"][:2], [0.40, -0.30], atol=0.005)


def test_a_bad_top_camera_names_the_field():
    with pytest.raises(ValueError, match=r"top camera fovy 200.0 must lie in \(0, 180\)"):
        load_config(["scene=workstation1", "scene.top_camera.fovy=200"])
    with pytest.raises(ValueError, match="top camera xyz and lookat coincide"):
        load_config(["scene=workstation1", "scene.top_camera.lookat=[-0.15,0.0,1.25]"])


def test_top_camera_overrides_reproduce_the_camera():
    from switchvla.sim.scene_config import CameraConfig

    camera = CameraConfig.from_dict({"xyz": [0.4, 0.0, 1.35], "lookat": [0.62, 0, 0], "fovy": 42})
    again = load_config(["scene=workstation1", *camera.overrides()]).scene.top_camera
    assert again == camera != load_config(["scene=workstation1"]).scene.top_camera


@pytest.mark.parametrize(
    "pose", [(np.nan, 0.0, 0.0), (0.45, np.inf, 0.0), (0.45, 0.0, -np.inf), "abc", (0.5, 0.0), None]
)
def test_a_non_finite_or_malformed_object_pose_is_refused_before_it_reaches_mujoco(scene_env, pose):
    """Behind the scenario parser: MuJoCo given a NaN pose piles the objects up at the origin
    (a trial judged a success in 12 steps); the env raises and writes nothing."""
    from switchvla.errors import ScenarioError

    scene_env.reset(0)
    before = scene_env.data.qpos.copy()
    name = scene_env.scene.objects[0].name
    with pytest.raises(ScenarioError, match=rf"object pose of '{name}' must be three finite"):
        scene_env.reset(0, object_xy_yaw={name: pose})
    np.testing.assert_array_equal(scene_env.data.qpos, before)
