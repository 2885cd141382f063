"""A servo lagging its target through the filter: the robot, not only its target, stays clear.

`data/workstation2_table_slide.npz` is the state `python -m switchvla.bench safety --scene
workstation2` (seed 0) reached at the start of its chunk 206 (`past_limits`), recorded with the
filter that credited every lag with catching up: the MuJoCo integration state
(`mj_getState`, mjSTATE_INTEGRATION), the env's target and step count, the filter's last two
targets, and the chunk's first proposals. From there the left hand slides along the table at
full speed; the shoulder lagging 0.03 rad left the measured hand 1 cm deeper in the capsule
model than targets kept at d_min, and its finger touched the table at the third step.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from tests.conftest import make_env

STATE = Path(__file__).parent / "data" / "workstation2_table_slide.npz"


def test_a_robot_trailing_a_target_along_the_table_never_touches_it():
    env = make_env("workstation2", "sim.safety_filter=true", "sim.render=false")
    try:
        saved = np.load(STATE)
        env.reset(0)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = saved["state"]
        size = mujoco.mj_stateSize(env.model, spec)
        assert state.shape == (size,), "the scene changed: record the state again (docstring)"
        mujoco.mj_setState(env.model, env.data, state, spec)
        mujoco.mj_forward(env.model, env.data)
        env.target = saved["target"].copy()
        env.step_count = int(saved["step_count"])
        # The filter's own state: its last target and the one before (the last step's speed).
        env.safety_filter._last_base = saved["last_base"].copy()
        env.safety_filter._last_target = saved["last_target"].copy()
        table = np.array([pair.second == "table" for pair in env.kinematics.pairs])
        for proposal in saved["proposals"]:
            env.step(proposal)
            report = env.last_filter_report
            assert not report.fault and report.relaxed == ()
            assert env.robot_contacts() == []
            # The capsules cover the MuJoCo geoms with room to spare; before, the measured
            # finger reached -0.009 m in the capsule model.
            measured = env.kinematics.distances(env.joint_positions())
            assert measured[table].min() > -0.005
    finally:
        env.close()
