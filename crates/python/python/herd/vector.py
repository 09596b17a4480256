"""A Gymnasium vector environment stepping N herd environments on Rust threads."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._herd import RawVecEnv
from .envs import make_env


class HerdVectorEnv(VectorEnv):
    """``num_envs`` environments of one herd task, stepped in parallel with the GIL released.

    Autoreset is Gymnasium 1.x's default, next-step: the step after an episode ended resets
    that environment (its action is ignored; reward 0, not terminated, not truncated).
    ``reset(seed=s)`` seeds environment ``i`` with ``s + i``. Results do not depend on
    ``threads``. Goal tasks return dict observations of ``(num_envs, dim)`` float32 arrays
    and ``infos["is_success"]``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, task: str, num_envs: int, threads: int = 2, **options: Any):
        max_episode_steps = options.pop("max_episode_steps", None)
        single = make_env(task, **options)
        if max_episode_steps is not None and max_episode_steps != single.max_episode_steps:
            raise ValueError(
                f"herd env `{task}`: max_episode_steps={max_episode_steps}; this task's episodes "
                f"last {single.max_episode_steps} steps"
            )
        self.task = task
        self.num_envs = num_envs
        self.threads = min(threads, num_envs)
        self._raw = RawVecEnv(task, num_envs, self.threads, **options)
        self._goal = isinstance(single.observation_space, spaces.Dict)
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._single = single

    def _out(self, o, ag, dg):
        if self._goal:
            return {"observation": o, "achieved_goal": ag, "desired_goal": dg}
        return o

    def _infos(self, success):
        if not self._goal:
            return {}
        return {"is_success": success.astype(np.float64), "_is_success": np.ones(self.num_envs, dtype=bool)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        o, ag, dg, _, _, _, _, _ = self._raw.reset(seed)
        success = np.array(
            [self._single._raw.is_success(ag[i], dg[i]) for i in range(self.num_envs)] if self._goal else [],
            dtype=bool,
        )
        return self._out(o, ag, dg), self._infos(success)

    def step(self, actions):
        array = np.asarray(actions)
        if isinstance(self.single_action_space, spaces.Discrete):
            if array.shape != (self.num_envs,) or array.dtype.kind not in "iu":
                raise ValueError(
                    f"herd env `{self.task}`: actions: expected {self.num_envs} integer indices, "
                    f"got {array.dtype} of shape {array.shape}"
                )
            array = array.reshape(self.num_envs, 1)
        elif array.dtype.kind not in "fiu":
            raise ValueError(f"herd env `{self.task}`: actions: dtype {array.dtype} is not a real number type")
        elif array.shape != self.action_space.shape:
            raise ValueError(
                f"herd env `{self.task}`: actions: shape {array.shape}, expected {self.action_space.shape}"
            )
        array = np.ascontiguousarray(array, dtype=np.float32)
        o, ag, dg, reward, terminated, truncated, success, _ = self._raw.step(array)
        return self._out(o, ag, dg), reward.astype(np.float64), terminated, truncated, self._infos(success)

    def close_extras(self, **kwargs: Any) -> None:
        self._raw = None


def _maker(task: str):
    def make(num_envs: int = 1, threads: int = 2, **options: Any) -> HerdVectorEnv:
        return HerdVectorEnv(task, num_envs, threads=threads, **options)

    make.__name__ = f"make_vector_{task}"
    return make


make_vector_reach = _maker("reach")
make_vector_push = _maker("push")
make_vector_slide = _maker("slide")
make_vector_pick_place = _maker("pick_place")
make_vector_stack = _maker("stack")
make_vector_pendulum = _maker("pendulum")
make_vector_bit_flip = _maker("bit_flip")
make_vector_driving = _maker("driving")
