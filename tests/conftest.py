"""Shared fixtures: environments are costly to build, so each scene's is built once per worker."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from switchvla.config import group_choices, load_config

SCENES = group_choices("scene")


@pytest.fixture(scope="session")
def robot_config():
    return load_config().robot


@pytest.fixture(scope="session", params=SCENES)
def scene_env(request):
    """A rendering environment of each scene, with the safety filter as configured."""
    from switchvla.sim.env import WorkstationEnv

    env = WorkstationEnv.from_config(load_config([f"scene={request.param}"]))
    yield env
    env.close()


def make_env(scene: str = "workstation1", *overrides: str):
    from switchvla.sim.env import WorkstationEnv

    return WorkstationEnv.from_config(load_config([f"scene={scene}", *overrides]))
