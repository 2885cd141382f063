"""The SwitchVLA policy at run time: switching state, chunk prediction, temporal ensembling.

State kept between steps: (l_pre, l_cur, c_pre), the ensembler's queued chunks, and the last
prediction. Each `step(observation, instruction)`:

1. A changed instruction makes it l_cur. l_pre becomes the instruction being executed until
   now (the previous l_cur once that one had settled, else the l_pre it was still settling
   from: a robot halfway through rolling back A is still in A's state when C arrives after B).
   **Queued predictions are dropped** (`on_new_instruction: drop`, the default): they were
   made for the old instruction, and ACT weights favour the *oldest* prediction, so keeping
   them would carry on the old task for up to a horizon (2 s). The new instruction's first
   chunk acts at once; the safety filter bounds the step in the command this may cause.
   `keep` blends them instead (for comparison).
2. A new chunk is predicted when the instruction changed, nothing is queued, or
   `replan_every` steps passed since the last prediction (10 Euler steps of the flow).
3. The predicted contact becomes the next c_pre (threshold `contact_threshold`).
4. l_pre <- l_cur on **advance** (predicted behavior 2; `settle_on_advance: false` waits for
   the advance chunk to be executed instead), and once a chunk has been executed
   under the new instruction (`settle_steps`, default the ensemble horizon of 30) unless the
   policy is still rolling back (behavior 1; without a behavior head: predicted contact 1),
   because the robot is still in the old task's state until the rollback ends.
5. The returned action is the ensemble (weights exp(-m i), i = 0 oldest) of the first
   `ensemble_horizon` actions of the overlapping chunks: absolute joint targets, denormalised.
   With `ensemble_gripper: false` the gripper commands are the newest chunk's instead.

Without a behavior head the reported behavior is the one the conditions imply (forward when
l_pre = l_cur, else rollback in contact and advance out of it).

The model may be of any family (`switchvla.policies.families`): the MT-ACT and Diffusion
Policy baselines see only the current instruction and have no contact or behavior head, so they
run as vla_base does, with the same ensembling, replanning and processor.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import torch

from switchvla.policies.common.ensembling import TemporalEnsembler
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.interface import PolicyOutput
from switchvla.policies.switchvla.modeling_switchvla import ModelInputs
from switchvla.policies.switchvla.processor_switchvla import SwitchVLAProcessor
from switchvla.policies.switchvla.sampling import ADVANCE, FORWARD, ROLLBACK
from switchvla.policies.task_table import TaskTable
from switchvla.sim.observation import Observation

ON_NEW_INSTRUCTION = ("drop", "keep")


@dataclass
class InferenceSettings:
    ensemble_horizon: int = 30
    ensemble_m: float = 0.01
    replan_every: int = 1
    num_steps: int = 10  # Euler steps of the flow; DDIM steps of a diffusion policy
    settle_steps: int = 30
    contact_threshold: float = 0.5
    on_new_instruction: str = "drop"
    settle_on_advance: bool = True  # the paper: l_pre <- l_cur as soon as advance is predicted
    ensemble_gripper: bool = True  # False: the grippers follow the newest chunk (ensembling.py)
    torch_threads: int = 0  # >0: torch.set_num_threads at construction (0: leave as is)
    seed: int = 0  # of the flow noise; reset() restarts it

    @staticmethod
    def from_dict(raw: dict[str, Any] | None) -> InferenceSettings:
        raw = dict(raw or {})
        known = {f.name for f in fields(InferenceSettings)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"unknown inference settings {unknown}; valid: {sorted(known)}")
        settings = InferenceSettings(**raw)
        settings.validate()
        return settings

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def validate(self) -> None:
        if self.on_new_instruction not in ON_NEW_INSTRUCTION:
            raise ValueError(
                f"inference.on_new_instruction {self.on_new_instruction!r}; "
                f"valid: {list(ON_NEW_INSTRUCTION)}"
            )
        if not 1 <= self.replan_every <= self.ensemble_horizon:
            raise ValueError(
                "inference.replan_every must be in [1, ensemble_horizon] so chunks overlap; got "
                f"{self.replan_every} with horizon {self.ensemble_horizon}"
            )
        for name in ("ensemble_horizon", "num_steps", "settle_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"inference.{name} must be at least 1")
        if not 0.0 < self.contact_threshold < 1.0:
            raise ValueError("inference.contact_threshold must be in (0, 1)")


@dataclass
class ChunkPrediction:
    actions: np.ndarray  # (K, D) absolute targets
    contact_probability: float | None
    behavior: int
    behavior_probabilities: np.ndarray | None


class SwitchVLAPolicy:
    """`switchvla.policies.interface.Policy` for a trained model of any family."""

    def __init__(
        self,
        model: torch.nn.Module,
        stats: dict[str, NormStats],
        tasks: TaskTable,
        settings: InferenceSettings | None = None,
        *,
        home_poses: dict[str, list[float]] | None = None,
        gripper_dims: Sequence[int] = (),
        device: torch.device | str = "cpu",
    ) -> None:
        """`gripper_dims`: the action's gripper entries, which `ensemble_gripper: false`
        takes from the newest chunk (required then)."""
        self.settings = settings or InferenceSettings()
        self.settings.validate()
        if not self.settings.ensemble_gripper and not gripper_dims:
            raise ValueError("inference.ensemble_gripper false needs the policy's gripper_dims")
        if self.settings.torch_threads > 0:
            torch.set_num_threads(self.settings.torch_threads)
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()
        self.config = model.config
        outside = [d for d in gripper_dims if not 0 <= d < self.config.action_dim]
        if outside:
            raise ValueError(
                f"gripper_dims {outside} outside the action's {self.config.action_dim} entries"
            )
        self.stats, self.tasks = stats, tasks
        self.processor = SwitchVLAProcessor(self.config, stats)
        self.home_poses = home_poses or {}
        self.ensembler = TemporalEnsembler(
            self.settings.ensemble_horizon,
            self.settings.ensemble_m,
            latest=() if self.settings.ensemble_gripper else gripper_dims,
        )
        self.reset()

    # --- state ----------------------------------------------------------------------------------
    def reset(self) -> None:
        self.l_pre: str | None = None
        self.l_cur: str | None = None
        self.c_pre = 0.0
        self.settled = True
        self.steps = 0
        self.steps_since_switch = 0
        self.last_plan_step: int | None = None
        self.last: ChunkPrediction | None = None
        self.ensembler.reset()
        self.generator = torch.Generator(device=self.device).manual_seed(self.settings.seed)

    def _new_instruction(self, instruction: str) -> bool:
        if instruction == self.l_cur:
            return False
        if self.l_cur is None:
            self.l_pre = instruction  # the first instruction: nothing to switch from
            self.settled = True
        else:
            if self.settled:
                self.l_pre = self.l_cur
            self.settled = False
            if self.settings.on_new_instruction == "drop":
                self.ensembler.reset()
        self.l_cur = instruction
        self.steps_since_switch = 0
        return True

    def interrupt(self, *, drop_queued: bool, contact: float | None) -> None:
        """`interface.Replanning`: drop the queued chunks and/or set the next c_pre."""
        if drop_queued:
            self.ensembler.reset()
        if contact is not None:
            self.c_pre = float(contact)

    def _settle(self) -> None:
        self.l_pre = self.l_cur
        self.settled = True

    def _rolling_back(self) -> bool:
        if self.last is None:
            return False
        if self.config.use_behavior:
            return self.last.behavior == ROLLBACK
        return self.c_pre >= 0.5

    # --- one control step ------------------------------------------------------------------------
    def step(self, observation: Observation, instruction: str) -> PolicyOutput:
        started = time.perf_counter()
        changed = self._new_instruction(instruction)
        due = (
            self.last_plan_step is None
            or self.steps - self.last_plan_step >= self.settings.replan_every
        )
        model_ms = preprocess_ms = 0.0
        replanned = changed or due or len(self.ensembler) == 0
        if replanned:
            t0 = time.perf_counter()
            inputs = self.observation_inputs(observation)
            t1 = time.perf_counter()
            self.last = self.predict(inputs)
            model_ms = (time.perf_counter() - t1) * 1e3
            preprocess_ms = (t1 - t0) * 1e3
            self.ensembler.add(self.steps, self.last.actions)
            self.last_plan_step = self.steps
            if self.last.contact_probability is not None:
                self.c_pre = float(self.last.contact_probability >= self.settings.contact_threshold)
            if (
                self.last.behavior == ADVANCE
                and self.config.use_behavior
                and self.settings.settle_on_advance
            ):
                self._settle()
        action = self.ensembler.action(self.steps)
        self.steps += 1
        self.steps_since_switch += 1
        if (
            not self.settled
            and self.steps_since_switch >= self.settings.settle_steps
            and not self._rolling_back()
        ):
            self._settle()
        last = self.last
        assert last is not None
        return PolicyOutput(
            action=action,
            behavior=int(last.behavior),
            contact_probability=float(last.contact_probability or 0.0),
            timing_ms={
                "step": (time.perf_counter() - started) * 1e3,
                "model": model_ms,
                "preprocess": preprocess_ms,
            },
            info={
                "replanned": replanned,
                "instruction_changed": changed,
                "l_pre": self.l_pre,
                "l_cur": self.l_cur,
                "c_pre": self.c_pre,
                "behavior_probabilities": None
                if last.behavior_probabilities is None
                else last.behavior_probabilities.tolist(),
            },
        )

    # --- model inputs and outputs ---------------------------------------------------------------
    def observation_inputs(self, observation: Observation) -> ModelInputs:
        config, processor = self.config, self.processor
        state = processor.state(observation.joint_positions)[None]
        images = poses = None
        if config.observation == "rgb":
            images = torch.from_numpy(processor.images(observation.images)[None])
        else:
            vector = processor.pose_vector(observation.object_poses)
            poses = torch.from_numpy(processor.object_poses(vector)[None])
        l_cur = processor.instructions([self.l_cur])
        l_pre = processor.instructions([self.l_pre]) if config.use_previous_instruction else None
        return ModelInputs(
            state=torch.from_numpy(state),
            l_cur=l_cur,
            l_pre=l_pre,
            c_pre=torch.tensor([self.c_pre], dtype=torch.float32) if config.use_contact else None,
            images=images,
            object_poses=poses,
        ).to(self.device)

    def predict(self, inputs: ModelInputs) -> ChunkPrediction:
        prediction = self.model.sample(
            inputs, num_steps=self.settings.num_steps, generator=self.generator
        )
        joints = None
        if self.processor.relative is not None:  # offsets from the joints it was planned at
            joints = self.stats["state"].denormalize(inputs.state[0].cpu().numpy())
        actions = self.processor.actions_from_model(prediction.actions[0].cpu().numpy(), joints)
        contact = (
            None
            if prediction.contact_probability is None
            else float(prediction.contact_probability[0])
        )
        probabilities = None
        if prediction.behavior_probabilities is not None:
            probabilities = prediction.behavior_probabilities[0].cpu().numpy()
            behavior = int(probabilities.argmax())
        elif self.l_pre == self.l_cur or not self.config.use_previous_instruction:
            behavior = FORWARD
        else:
            in_contact = contact is not None and contact >= self.settings.contact_threshold
            behavior = ROLLBACK if in_contact else ADVANCE
        return ChunkPrediction(actions, contact, behavior, probabilities)
