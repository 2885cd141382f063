"""Build a workstation scene (table, fixtures, doors, objects, cameras) around the robot."""

from __future__ import annotations

import mujoco
import numpy as np

from robots.description import RobotConfig
from robots.mujoco_model import attach_robot
from robots.transforms import matrix_to_quat_wxyz
from switchvla.config import SimConfig
from switchvla.sim.mujoco_log import route_warnings
from switchvla.sim.rendering import configure_fast_visuals
from switchvla.sim.scene_config import ObjectConfig, SceneConfig

route_warnings()  # no MUJOCO_LOG.TXT in the working directory

#: MuJoCo collision/visual group of scene geoms (robot geoms use robots.mujoco_model's group).
SCENE_GEOM_GROUP = 0
TOP_CAMERA = "top"

_SHAPE_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
# Contact settings that let a parallel-jaw grasp hold every object: stiff, barely penetrating
# contacts with torsional friction so a pinched object does not spin out, and rolling friction
# (condim 6) so round objects do not rock forever on a flat support (measured: a lemon did).
_OBJECT_CONTACT = dict(
    condim=6, friction=[1.2, 0.02, 0.002], solref=[0.005, 1.0], solimp=[0.95, 0.99, 0.001, 0.5, 2]
)


def _look_at_quat(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera quaternion looking from `position` at `target` with the world z axis up.
    MuJoCo cameras look along their -z axis with +y up."""
    forward = target - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return matrix_to_quat_wxyz(np.column_stack([right, up, -forward]))


#: Number of box segments that approximate a plate's rim.
PLATE_RIM_SEGMENTS = 16


def _add_plate(body: mujoco.MjsBody, obj: ObjectConfig) -> None:
    """A disc with a ring of box segments as its rim (the first geom carries the name)."""
    radius, base_half, rim_height, rim_thickness = obj.size
    rim_mass = 0.5 * obj.mass / PLATE_RIM_SEGMENTS
    body.add_geom(
        name=obj.name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, base_half, 0.0],
        mass=0.5 * obj.mass,
        rgba=list(obj.rgba),
        group=SCENE_GEOM_GROUP,
        **_OBJECT_CONTACT,
    )
    ring = radius - 0.5 * rim_thickness
    half_length = ring * np.tan(np.pi / PLATE_RIM_SEGMENTS) + 0.5 * rim_thickness
    for k in range(PLATE_RIM_SEGMENTS):
        angle = 2 * np.pi * k / PLATE_RIM_SEGMENTS
        body.add_geom(
            name=f"{obj.name}_rim{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * rim_thickness, half_length, 0.5 * rim_height],
            pos=[ring * np.cos(angle), ring * np.sin(angle), base_half + 0.5 * rim_height],
            quat=[np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)],
            mass=rim_mass,
            rgba=list(obj.rgba),
            group=SCENE_GEOM_GROUP,
            **_OBJECT_CONTACT,
        )


def _add_object(world: mujoco.MjSpec, obj: ObjectConfig, height: float) -> None:
    body = world.worldbody.add_body(name=obj.name, pos=[0.0, 0.0, height + obj.half_height])
    body.add_freejoint(name=obj.name)
    if obj.shape == "plate":
        _add_plate(body, obj)
        return
    size = list(obj.size) + [0.0] * (3 - len(obj.size))
    body.add_geom(
        name=obj.name,
        type=_SHAPE_TYPES[obj.shape],
        size=size,
        mass=obj.mass,
        rgba=list(obj.rgba),
        group=SCENE_GEOM_GROUP,
        **_OBJECT_CONTACT,
    )


def build_scene_spec(scene: SceneConfig, robot: RobotConfig, sim: SimConfig) -> mujoco.MjSpec:
    world = mujoco.MjSpec()
    world.modelname = f"{scene.name}_{robot.name}"
    world.option.timestep = sim.physics_dt
    world.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{sim.integrator.upper()}")
    world.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    world.option.noslip_iterations = sim.noslip_iterations
    if sim.sleep:  # bodies at rest (objects on the table) skip dynamics until touched
        world.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    # Speed over looks: no shadows, no reflections (no reflective materials), coarse primitives.
    configure_fast_visuals(world, sim.image_width * len(sim.cameras), sim.image_height)
    world.visual.headlight.ambient = [0.45, 0.45, 0.45]
    world.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world.worldbody.add_light(pos=[0.4, 0.0, 3.0], dir=[0.0, 0.0, -1.0], castshadow=False)
    world.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 1.5], rgba=[0.3, 0.3, 0.32, 1]
    )
    t, h = scene.table, scene.table.height
    world.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * s for s in t.size],
        pos=[t.center_xy[0], t.center_xy[1], h - 0.5 * t.size[2]],
        rgba=list(t.rgba),
        friction=[1.0, 0.01, 0.001],
        group=SCENE_GEOM_GROUP,
    )
    for fixture in scene.fixtures:
        world.worldbody.add_geom(
            name=fixture.name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * s for s in fixture.size],
            pos=[fixture.xyz[0], fixture.xyz[1], fixture.xyz[2] + h],
            rgba=list(fixture.rgba),
            group=SCENE_GEOM_GROUP,
        )
    for door in scene.sliding_doors:
        x, y, z = door.closed_xyz
        body = world.worldbody.add_body(name=door.name, pos=[x, y, z + h])
        body.add_joint(
            name=door.name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=list(door.axis),
            range=list(door.travel),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=[door.damping, 0.0, 0.0],
        )
        body.add_geom(
            name=door.name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * s for s in door.panel_size],
            mass=1.0,
            rgba=list(door.rgba),
            group=SCENE_GEOM_GROUP,
        )
        body.add_geom(
            name=f"{door.name}_handle",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * s for s in door.handle_size],
            pos=list(door.handle_offset),
            mass=0.1,
            rgba=list(door.handle_rgba),
            group=SCENE_GEOM_GROUP,
            **_OBJECT_CONTACT,
        )
    for zone in scene.zones:
        world.worldbody.add_geom(
            name=zone.name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * zone.size[0], 0.5 * zone.size[1], 0.0005],
            pos=[zone.xy[0], zone.xy[1], h + 0.0005],
            rgba=list(zone.rgba),
            contype=0,
            conaffinity=0,
            group=SCENE_GEOM_GROUP,
        )
    for obj in scene.objects:
        _add_object(world, obj, h)
    camera = scene.top_camera
    position = np.asarray(camera.xyz, dtype=float) + [0.0, 0.0, h]
    target = np.asarray(camera.lookat, dtype=float) + [0.0, 0.0, h]
    world.worldbody.add_camera(
        name=TOP_CAMERA,
        pos=list(position),
        quat=list(_look_at_quat(position, target)),
        fovy=camera.fovy,
    )
    attach_robot(world, robot, scene.world_from_table)
    return world
