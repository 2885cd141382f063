"""Training batches from LeRobot-layout datasets: split, stats, sampler, images, tokens.

The split is by episode (a held-out episode shares no frame with training), stratified by task
so every task is evaluated. Normalisation stats come from the training episodes only. Batches
are numpy until `to_model` turns them into tensors, with each instruction's tokens looked up
from a table computed once: the tasks' canonical instructions (row = task index) and then their
training paraphrases (`InstructionTable`), of which each training sample draws one per
instruction with `paraphrase_probability`; the held-out batches keep the canonical ones, so
their figures compare across runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from control.home_poses import HomePoses
from control.trajectory import PathLimits
from switchvla.data.lerobot_reader import first_actions
from switchvla.data.union import DatasetUnion
from switchvla.policies.common.action_frame import mask_of, to_relative
from switchvla.policies.common.language import InstructionTokens
from switchvla.policies.common.normalization import NormStats
from switchvla.policies.switchvla.configuration_switchvla import SwitchVLAConfig
from switchvla.policies.switchvla.modeling_switchvla import POSE_DIM, ModelInputs, Targets
from switchvla.policies.switchvla.processor_switchvla import SwitchVLAProcessor
from switchvla.policies.switchvla.sampling import (
    SwitchSampler,
    command_sequence,
    forward_chunk,
    frames_before_rest,
    home_path_function,
)
from switchvla.policies.task_table import TaskTable
from switchvla.training.frame_cache import open_frame_caches
from switchvla.training.splits import split_episodes

#: Training frames whose forward chunks fit the relative action stats (50 x 16 values each).
STATS_FRAMES = 4096


@dataclass(frozen=True)
class InstructionTable:
    """The instruction strings of the token table: row t < n_tasks is task t's canonical
    instruction, then each task's paraphrases (`rows[t]` their row numbers)."""

    texts: tuple[str, ...]
    rows: tuple[np.ndarray, ...]
    probability: float = 0.0

    @staticmethod
    def build(
        tasks: TaskTable, phrasings: Mapping[str, Sequence[str]], probability: float
    ) -> InstructionTable:
        if not 0.0 <= float(probability) <= 1.0:
            raise ValueError(f"paraphrase_probability {probability}: must be in [0, 1]")
        unknown = sorted(set(phrasings) - set(tasks.names))
        if unknown:
            raise ValueError(f"phrasings for {unknown}, not tasks of the data: {tasks.names}")
        if probability > 0 and not any(phrasings.values()):
            raise ValueError(f"paraphrase_probability {probability} but no phrasings given")
        texts = list(tasks.instructions)
        rows = []
        for name in tasks.names:
            extra = [t for t in dict.fromkeys(phrasings.get(name, ())) if t not in texts]
            rows.append(np.arange(len(texts), len(texts) + len(extra), dtype=np.int64))
            texts.extend(extra)
        return InstructionTable(tuple(texts), tuple(rows), float(probability))

    def draw(self, rng: np.random.Generator, tasks: np.ndarray) -> np.ndarray:
        """Each task index kept (its canonical row) or, with `probability`, one of its
        paraphrase rows; draws nothing at probability 0, so such runs are unchanged."""
        if self.probability <= 0:
            return tasks
        out = tasks.copy()
        for i, task in enumerate(tasks):
            choices = self.rows[int(task)]
            if len(choices) and rng.random() < self.probability:
                out[i] = choices[int(rng.integers(len(choices)))]
        return out


@dataclass
class Batch:
    """One batch in numpy: conditions as instruction-table rows, targets not yet tensors."""

    state: np.ndarray  # (B, D) normalised
    l_pre: np.ndarray  # (B,) row of the instruction table (= task index when canonical)
    l_cur: np.ndarray  # (B,)
    c_pre: np.ndarray  # (B,)
    behavior: np.ndarray  # (B,)
    contact: np.ndarray  # (B,)
    actions: np.ndarray  # (B, K, D) normalised
    images: np.ndarray | None = None  # (B, cameras, S, S, 3) uint8
    object_poses: np.ndarray | None = None  # (B, 7 * objects) normalised
    object_xy: np.ndarray | None = None  # (B, 2 * objects) normalised: auxiliary targets

    def __len__(self) -> int:
        return len(self.state)


class TrainingData:
    """Everything the trainer samples from, built once per process."""

    def __init__(
        self,
        root: str | Path | Sequence[str | Path],
        config: SwitchVLAConfig,
        limits: PathLimits,
        *,
        p_cur: float,
        cache_dir: str | Path,
        holdout_fraction: float = 0.2,
        split_seed: int = 0,
        build_cache: bool = True,
        progress: bool = True,
        rest_tolerance: float | None = 0.05,
        c_pre_window: int = 4,
        c_pre_flip: float = 0.1,
        pose_estimator: str | Path | None = None,
        phrasings: Mapping[str, Sequence[str]] | None = None,
        paraphrase_probability: float = 0.0,
    ) -> None:
        """`rest_tolerance`: drop each episode's trailing frames back at its start pose
        (`sampling.frames_before_rest`); None keeps every frame. `c_pre_window`, `c_pre_flip`:
        the previous contact of switch samples (`sampling` module docstring). `root` may list
        several datasets (`switchvla.data.union`): one policy for several scenes, whose switch
        samples pair tasks of one scene only. `pose_estimator` (state observation only): train
        on the poses that estimator reads off the images instead of the recorded ones
        (`pose_estimation.estimated_poses`), the input the policy gets once it is attached.
        `phrasings` (task name -> paraphrases, `switchvla.tasks.phrasing`): each training
        sample's instructions are one of them with `paraphrase_probability`."""
        self.reader = DatasetUnion.open(root)
        self.config = config
        if self.reader.num_episodes == 0:
            raise ValueError(f"dataset {root} has no episodes")
        rollouts = sum(e.extras.get("source") == "rollout" for e in self.reader.episodes)
        if rollouts:
            raise ValueError(
                f"dataset {root} holds {rollouts} closed-loop rollouts (experiments.rollouts): "
                "their actions are a policy's, not a demonstration's; they serve the pose "
                "estimator (pose_estimation train --dataset)"
            )
        spec = self.reader.spec
        if len(spec.joint_names) != config.action_dim:
            raise ValueError(
                f"dataset {root} has {len(spec.joint_names)} joints, model action_dim is "
                f"{config.action_dim}"
            )
        self.reader.require_columns(
            ("contact_state",), "training (the contact head and the rollback/advance sampler)"
        )
        self.arrays = self.reader.arrays
        self.tasks = TaskTable(list(self.reader.task_names), list(self.reader.tasks))
        self.instructions = InstructionTable.build(
            self.tasks, phrasings or {}, paraphrase_probability
        )
        self.scenes = self.reader.scenes
        self.object_names = list(spec.object_names)
        self.home_poses = self._home_poses(limits)
        self.bounds = self.reader.episode_bounds
        self.sample_bounds = [
            (a, b)
            if rest_tolerance is None
            else (a, a + frames_before_rest(self.arrays.state[a:b], rest_tolerance))
            for a, b in self.bounds
        ]
        self.episode_task = [e.task_index for e in self.reader.episodes]
        self.train_episodes, self.eval_episodes = split_episodes(
            self.episode_task, holdout_fraction, split_seed
        )
        self.commands = [
            command_sequence(self.arrays.state[a:b], self.arrays.action[a:b])
            for a, b in self.bounds
        ]
        train_frames = self.train_frames = self.frames_of(self.train_episodes)
        self.relative = mask_of(config)
        self.stats = {
            "state": NormStats.fit(self.arrays.state[train_frames]),
            "action": NormStats.fit(
                self.arrays.action[train_frames]
                if self.relative is None
                else self._relative_forward_chunks(train_frames, split_seed)
            ),
        }
        self.processor = SwitchVLAProcessor(config, self.stats)
        needs = [
            what
            for what, used in (
                ("the state observation", config.observation == "state"),
                ("the object-position loss", config.object_position_loss_weight > 0),
            )
            if used
        ]
        if needs:
            if self.arrays.object_poses is None:
                raise ValueError(
                    f"dataset {root} has no object poses (or lists datasets with different "
                    f"objects): {' and '.join(needs)} needs them"
                )
            if list(config.object_names) != self.object_names:
                raise ValueError(
                    f"model object_names {config.object_names} != dataset's {self.object_names}"
                )
        if config.observation == "state":
            if pose_estimator is not None:
                from switchvla.training.estimator import estimated_poses

                poses = estimated_poses(pose_estimator, self.reader, Path(cache_dir), progress)
                self.arrays = replace(self.arrays, object_poses=poses)
            self.stats["object_poses"] = NormStats.fit(self.arrays.object_poses[train_frames])
        elif pose_estimator is not None:
            raise ValueError("policy.pose_estimator needs policy.observation=state")
        if config.object_position_loss_weight > 0:
            self.stats["object_xy"] = NormStats.fit(self.object_xy(train_frames))
        self.sampler = SwitchSampler(
            len(self.tasks.names),
            config.chunk_size,
            p_cur,
            home_path_function(self.home_poses, self.tasks.names),
            c_pre_window=c_pre_window,
            c_pre_flip=c_pre_flip,
            task_groups=[self.scenes.index(s) for s in self.reader.task_scenes],
        )
        self.frames = None
        if config.observation == "rgb":
            missing = [c for c in config.cameras if c not in spec.cameras]
            if missing:
                raise ValueError(f"dataset {root} lacks cameras {missing}; has {spec.cameras}")
            self.frames = open_frame_caches(
                self.reader.readers,
                list(config.cameras),
                config.image_size,
                cache_dir,
                build=build_cache,
                progress=progress,
            )
        self.instruction_tokens: InstructionTokens | None = None

    def _home_poses(self, limits: PathLimits) -> HomePoses:
        """The dataset's stored home poses, or the mean first action per task (sec. 3.4)."""
        stored = self.reader.home_poses
        if all(name in stored for name in self.tasks.names):
            return HomePoses({n: stored[n] for n in self.tasks.names}, limits)
        firsts = first_actions(self.reader.episodes, self.arrays.action)
        return HomePoses.from_episodes(firsts, limits)

    def _relative_forward_chunks(self, frames: np.ndarray, seed: int) -> np.ndarray:
        """(N * K, D) offsets of the forward chunks at up to `STATS_FRAMES` training frames:
        what the relative action stats are fitted on."""
        rng = np.random.default_rng(seed)
        if len(frames) > STATS_FRAMES:
            frames = np.sort(rng.choice(frames, size=STATS_FRAMES, replace=False))
        episodes = self.arrays.episode_index[frames]
        chunks = np.stack(
            [
                forward_chunk(self.commands[e], int(g - self.bounds[e][0]), self.config.chunk_size)
                for g, e in zip(frames, episodes, strict=True)
            ]
        )
        offsets = to_relative(chunks, self.arrays.state[frames], self.relative)
        return offsets.reshape(-1, offsets.shape[-1])

    def object_xy(self, frames: np.ndarray) -> np.ndarray:
        """(N, 2 * objects): each object's x, y (the first two of its pose values)."""
        poses = self.arrays.object_poses[frames]
        return poses.reshape(len(frames), -1, POSE_DIM)[:, :, :2].reshape(len(frames), -1)

    def frames_of(self, episodes: list[int]) -> np.ndarray:
        if not episodes:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.arange(*self.sample_bounds[e]) for e in episodes])

    def tokens(self) -> InstructionTokens:
        """The (rows, L, ...) instruction table (`InstructionTable`), computed once."""
        if self.instruction_tokens is None:
            self.instruction_tokens = self.processor.instructions(list(self.instructions.texts))
        return self.instruction_tokens

    # --- batches ------------------------------------------------------------------------------
    def sample_batch(
        self, rng: np.random.Generator, batch_size: int, episodes: list[int] | None = None
    ) -> Batch:
        """`batch_size` frames drawn uniformly from `episodes` (default: training), each
        turned into a forward/rollback/advance sample."""
        frames = self.train_frames if episodes is None else self.frames_of(episodes)
        if len(frames) == 0:
            raise ValueError("no frames to sample from (empty split)")
        return self.batch_at(rng, rng.choice(frames, size=batch_size), paraphrase=True)

    def batch_at(
        self, rng: np.random.Generator, frames: np.ndarray, paraphrase: bool = False
    ) -> Batch:
        """The samples at `frames`; `paraphrase`: instructions drawn from the paraphrases."""
        arrays = self.arrays
        episode_of = arrays.episode_index[frames]
        samples = []
        for g, e in zip(frames, episode_of, strict=True):
            start, stop = self.bounds[e]
            samples.append(
                self.sampler.sample(
                    rng,
                    self.commands[e],
                    arrays.contact_state[start:stop],
                    int(g - start),
                    int(self.episode_task[e]),
                )
            )
        actions = np.stack([s.actions for s in samples])
        processor = self.processor
        l_pre = np.array([s.l_pre for s in samples], dtype=np.int64)
        l_cur = np.array([s.l_cur for s in samples], dtype=np.int64)
        if paraphrase:
            l_pre, l_cur = self.instructions.draw(rng, l_pre), self.instructions.draw(rng, l_cur)
        batch = Batch(
            state=processor.state(arrays.state[frames]),
            l_pre=l_pre,
            l_cur=l_cur,
            c_pre=np.array([s.c_pre for s in samples], dtype=np.float32),
            behavior=np.array([s.behavior for s in samples], dtype=np.int64),
            contact=np.array([s.contact for s in samples], dtype=np.float32),
            actions=processor.actions_to_model(actions, arrays.state[frames]),
        )
        if self.frames is not None:
            order = np.argsort(frames)  # memmap reads in file order, then back to batch order
            images = np.empty((len(frames), *self.frames.shape[1:]), dtype=np.uint8)
            images[order] = self.frames[np.asarray(frames)[order]]
            batch.images = images
        if self.config.observation == "state":
            batch.object_poses = processor.object_poses(arrays.object_poses[frames])
        if "object_xy" in self.stats:
            batch.object_xy = self.stats["object_xy"].normalize(self.object_xy(frames))
        return batch

    def eval_batches(self, n_samples: int, batch_size: int, seed: int) -> list[Batch]:
        """A fixed held-out set: the same frames and conditions at every evaluation."""
        if not self.eval_episodes:
            return []
        rng = np.random.default_rng(seed)
        frames = self.frames_of(self.eval_episodes)
        picks = rng.choice(frames, size=min(n_samples, len(frames)), replace=False)
        return [
            self.batch_at(rng, picks[i : i + batch_size]) for i in range(0, len(picks), batch_size)
        ]


def to_model(
    batch: Batch, tokens: InstructionTokens, device: torch.device | str = "cpu"
) -> tuple[ModelInputs, Targets]:
    """Tensors for `SwitchVLAModel` (instructions looked up in the task table)."""
    inputs = ModelInputs(
        state=torch.from_numpy(batch.state),
        l_cur=tokens.select(torch.from_numpy(batch.l_cur)),
        l_pre=tokens.select(torch.from_numpy(batch.l_pre)),
        c_pre=torch.from_numpy(batch.c_pre),
        images=None if batch.images is None else torch.from_numpy(batch.images),
        object_poses=None if batch.object_poses is None else torch.from_numpy(batch.object_poses),
    )
    targets = Targets(
        actions=torch.from_numpy(np.ascontiguousarray(batch.actions, dtype=np.float32)),
        contact=torch.from_numpy(batch.contact),
        behavior=torch.from_numpy(batch.behavior),
        object_xy=None if batch.object_xy is None else torch.from_numpy(batch.object_xy),
    )
    return inputs.to(device), targets.to(device)
