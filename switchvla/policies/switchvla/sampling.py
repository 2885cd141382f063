"""The SwitchVLA training sampler (Algorithm 1, corrected as in docs/design.md, "The method").

One demonstration frame t of task l becomes one of three training samples:

- with probability P_cur, **forward**: l_cur = l, l_pre ~ U(all tasks), c_pre ~ U{0, 1},
  target a_{t+1..t+K} (padded with the last action), b = 0;
- otherwise l_cur ~ U(tasks \\ {l}), l_pre = l, c_pre = the contact of a frame near t (below),
  and
  - c_t = 1, **rollback**: target a_{t-1}, a_{t-2}, ..., a_{t-K} (padded with a_0), b = 1;
  - c_t = 0, **advance**: target the controller's minimum-jerk path from a_t to the home pose
    of l_cur, sampled at the control rate and padded with the home pose to K, b = 2.

Trained on several scenes at once, "tasks" means the tasks of the frame's scene.

Index convention. The paper writes q_t = a_t: its a_t is the command that brought the robot to
q_t. In our datasets frame t holds the observation at step t and the command issued *after*
seeing it (`action[t]`, executed during t -> t+1). So with `commands` = [state[0], action[0],
action[1], ...] (length T + 1), the paper's a_k is `commands[k]`:

    forward  a_{t+1..t+K}  = action[t .. t+K-1]            (row 0: what to do now)
    rollback a_{t-1..t-K}  = action[t-2], ..., action[0], state[0], state[0], ...
    advance  path from a_t = action[t-1] (state[0] at t = 0) to the home pose

The contact label c_t is the frame's `contact_state`; it is also the contact head's target in
every branch.

c_pre in the rollback and advance branches. Algorithm 1 sets c_pre = c_t there, and a trained
contact head then copies c_pre whenever l_pre != l_cur (measured: accuracy 0.61 on such samples
with c_pre flipped, 1.0 with it right). At run time c_pre is the policy's own previous
prediction, so "in contact" became absorbing: after a rollback had put the object down the
policy went on predicting contact and rollback. The contact a robot had a moment ago is the
contact of a nearby frame in *either* direction: before a switch it moved forward (c_{t-d}), a
rollback retraces the episode backwards (c_{t+d}). So c_pre is the contact at a frame drawn
uniformly within `c_pre_window` frames of t, flipped with probability `c_pre_flip`: at every
contact transition the head must read the images, not its input.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

FORWARD, ROLLBACK, ADVANCE = 0, 1, 2

#: advance(start_command (D,), task_index) -> (n, D) commands after the start, ending at home.
AdvancePath = Callable[[np.ndarray, int], np.ndarray]


@dataclass(frozen=True)
class SwitchSample:
    l_pre: int  # task index of the previous instruction
    l_cur: int  # task index of the current instruction
    c_pre: int  # previous contact state given to the model
    behavior: int  # FORWARD / ROLLBACK / ADVANCE
    contact: int  # c_t, the contact head's target
    actions: np.ndarray  # (K, D) absolute command targets (not normalised)


def frames_before_rest(state: np.ndarray, tolerance: float) -> int:
    """How many leading frames of an episode to sample from: up to the last frame that is
    farther than `tolerance` (any joint) from the episode's first state.

    Demonstrations start and end at the same home pose. The frames after the robot is back
    there teach "stay still at home", the frames at the start "leave home": the same joints,
    opposite actions, and only a few pixels (the object on the plate) tell them apart. A
    policy trained on both stood still at the start; the trailing frames are dropped (the
    task is done and judged before the robot is home, so nothing is lost at run time).
    """
    state = np.asarray(state, dtype=float)
    away = np.flatnonzero(np.abs(state - state[:1]).max(axis=1) > tolerance)
    return len(state) if len(away) == 0 else int(away[-1]) + 1


def command_sequence(state: np.ndarray, action: np.ndarray) -> np.ndarray:
    """[state[0], action[0], ..., action[T-1]]: the paper's a_0 .. a_T of one episode."""
    return np.concatenate([np.asarray(state[:1]), np.asarray(action)], axis=0)


def forward_chunk(commands: np.ndarray, t: int, k: int) -> np.ndarray:
    """a_{t+1..t+K}, the last command repeated past the episode's end."""
    index = np.minimum(np.arange(t + 1, t + 1 + k), len(commands) - 1)
    return commands[index]


def rollback_chunk(commands: np.ndarray, t: int, k: int) -> np.ndarray:
    """a_{t-1}, a_{t-2}, ..., a_{t-K}: retrace the visited commands, a_0 repeated before 0."""
    index = np.maximum(np.arange(t - 1, t - 1 - k, -1), 0)
    return commands[index]


def pad_path(path: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
    """The first K commands of a control-rate path, the goal repeated after it ends."""
    path = np.asarray(path, dtype=float).reshape(-1, len(goal))[:k]
    if len(path) < k:
        path = np.concatenate([path, np.tile(goal, (k - len(path), 1))], axis=0)
    return path


class SwitchSampler:
    """Draws (conditions, behavior, target chunk) for one frame, as in the docstring."""

    def __init__(
        self,
        n_tasks: int,
        chunk_size: int,
        p_cur: float,
        advance_path: AdvancePath,
        home_tolerance: float = 0.02,
        c_pre_window: int = 4,
        c_pre_flip: float = 0.1,
        task_groups: list[int] | None = None,
    ) -> None:
        """`task_groups[i]`: the group (scene) of task i; instructions are drawn from the
        frame's own group only, since a robot is never told another workstation's task.
        None: one group."""
        if n_tasks < 1:
            raise ValueError("the sampler needs at least one task")
        groups = [0] * n_tasks if task_groups is None else [int(g) for g in task_groups]
        if len(groups) != n_tasks:
            raise ValueError(f"task_groups has {len(groups)} entries for {n_tasks} tasks")
        # Per task: the tasks of its group (itself included), and the others, in index order.
        self.group_of = [[j for j in range(n_tasks) if groups[j] == g] for g in groups]
        self.others_of = [[j for j in group if j != i] for i, group in enumerate(self.group_of)]
        if not 0.0 <= p_cur <= 1.0:
            raise ValueError(f"p_cur must be in [0, 1], got {p_cur}")
        if c_pre_window < 0:
            raise ValueError(f"c_pre_window must be >= 0 frames, got {c_pre_window}")
        if not 0.0 <= c_pre_flip <= 1.0:
            raise ValueError(f"c_pre_flip must be in [0, 1], got {c_pre_flip}")
        self.n_tasks, self.chunk_size, self.p_cur = n_tasks, chunk_size, float(p_cur)
        self.c_pre_window, self.c_pre_flip = int(c_pre_window), float(c_pre_flip)
        self.advance_path = advance_path
        self.home_tolerance = float(home_tolerance)

    def sample(
        self,
        rng: np.random.Generator,
        commands: np.ndarray,
        contact: np.ndarray,
        t: int,
        task: int,
    ) -> SwitchSample:
        """A sample for frame `t` of an episode of task index `task`.

        `commands` is the episode's `command_sequence` (T + 1 rows), `contact` its (T,) labels.
        With a single task (in its group) there is nothing to switch to: every sample is
        forward.
        """
        k = self.chunk_size
        c_t = int(contact[t])
        others = self.others_of[task]
        if not others or rng.random() < self.p_cur:
            return self._forward(rng, commands, t, task, c_t)
        l_cur = others[int(rng.integers(len(others)))]  # uniform over the group except `task`
        if c_t == 1:
            behavior, actions = ROLLBACK, rollback_chunk(commands, t, k)
        else:
            behavior = ADVANCE
            path = self.advance_path(commands[t], l_cur)
            goal = path[-1] if len(path) else commands[t]
            if np.max(np.abs(goal - commands[t])) <= self.home_tolerance:
                return self._forward(rng, commands, t, task, c_t)
            actions = pad_path(path, goal, k)
        return SwitchSample(
            l_pre=task,
            l_cur=l_cur,
            c_pre=self._switch_c_pre(rng, contact, t),
            behavior=behavior,
            contact=c_t,
            actions=actions,
        )

    def _switch_c_pre(self, rng: np.random.Generator, contact: np.ndarray, t: int) -> int:
        """The contact of a frame within `c_pre_window` of t, flipped with `c_pre_flip`."""
        w = self.c_pre_window
        near = int(np.clip(t + int(rng.integers(-w, w + 1)), 0, len(contact) - 1))
        c_pre = int(contact[near])
        return 1 - c_pre if rng.random() < self.c_pre_flip else c_pre

    def _forward(
        self, rng: np.random.Generator, commands: np.ndarray, t: int, task: int, c_t: int
    ) -> SwitchSample:
        group = self.group_of[task]
        return SwitchSample(
            l_pre=group[int(rng.integers(len(group)))],
            l_cur=task,
            c_pre=int(rng.integers(2)),
            behavior=FORWARD,
            contact=c_t,
            actions=forward_chunk(commands, t, self.chunk_size),
        )


def home_path_function(home_poses, task_names: list[str]) -> AdvancePath:
    """An `AdvancePath` from `control.home_poses.HomePoses` (with PathLimits) by task index."""

    def advance(start: np.ndarray, task_index: int) -> np.ndarray:
        name = task_names[task_index]
        path = home_poses.advance_path(start, name)
        targets = path.targets
        return targets if len(targets) else np.asarray(home_poses[name])[None]

    return advance
