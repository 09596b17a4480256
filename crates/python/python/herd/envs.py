"""Gymnasium classes around herd's Rust environments, and their registration."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ._herd import RawEnv

# Gymnasium id -> (herd task, registry max_episode_steps). Stack and bit flipping take their
# size as a keyword (n_blocks=, n=) and their episode length grows with it, so the registry
# gives no limit for them: the environment itself truncates (at 50 steps per block, at n).
_TASKS = {
    "herd/Reach-v0": ("reach", 50),
    "herd/Push-v0": ("push", 50),
    "herd/Slide-v0": ("slide", 50),
    "herd/PickAndPlace-v0": ("pick_place", 50),
    "herd/Stack-v0": ("stack", None),
    "herd/Pendulum-v0": ("pendulum", 200),
    "herd/BitFlip-v0": ("bit_flip", None),
    "herd/Driving-v0": ("driving", 1000),
}
ENV_IDS = tuple(_TASKS)

_ARM_TASKS = {"reach", "push", "slide", "pick_place", "stack"}


def check_action(action: Any, space: spaces.Space, name: str) -> np.ndarray:
    """The action as a float32 vector for Rust; ValueError for a wrong shape, dtype or NaN."""
    array = np.asarray(action)
    if isinstance(space, spaces.Discrete):
        if array.shape not in ((), (1,)) or array.dtype.kind not in "iu":
            raise ValueError(
                f"herd env `{name}`: action: expected one integer index, got {array.dtype} of shape {array.shape}"
            )
        return np.array([float(array.reshape(()))], dtype=np.float32)
    if array.dtype.kind not in "fiu":
        raise ValueError(
            f"herd env `{name}`: action: dtype {array.dtype} is not a real number type"
        )
    if array.shape != space.shape:
        raise ValueError(
            f"herd env `{name}`: action: shape {array.shape}, expected {space.shape}"
        )
    array = np.ascontiguousarray(array, dtype=np.float32)
    if not np.isfinite(array).all():
        raise ValueError(f"herd env `{name}`: action: {array} is not finite")
    return array


class _Base(gymnasium.Env):
    metadata = {"render_modes": [], "render_fps": 25}

    def __init__(self, task: str, render_mode: str | None = None, **options: Any):
        self._raw = RawEnv(task, **options)
        self.task = task
        self.max_episode_steps = self._raw.max_episode_steps
        if self._raw.can_render:
            self.metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"herd env `{task}`: render_mode {render_mode!r}; supported: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        if self._raw.discrete_n is not None:
            self.action_space = spaces.Discrete(self._raw.discrete_n)
        else:
            u = self._raw.max_u
            self.action_space = spaces.Box(-u, u, shape=(self._raw.action_dim,), dtype=np.float32)

    def _reset_raw(self, seed: int | None):
        super().reset(seed=seed)
        if seed is not None and seed < 0:
            raise ValueError(f"herd env `{self.task}`: seed {seed} is negative")
        return self._raw.reset(seed)

    def _step_raw(self, action):
        return self._raw.step(check_action(action, self.action_space, self.task))

    def render(self):
        if self.render_mode == "rgb_array":
            return self._raw.render()
        return None


class HerdGoalEnv(_Base):
    """A goal task (the arm tasks and bit flipping) with Gymnasium-Robotics' goal-env contract.

    Observations are dicts of float32 vectors ``observation``, ``achieved_goal`` and
    ``desired_goal``; ``info["is_success"]`` is 1.0 or 0.0; ``compute_reward`` works on any
    leading batch dimensions.
    """

    def __init__(self, task: str, render_mode: str | None = None, **options: Any):
        super().__init__(task, render_mode, **options)
        if task == "bit_flip":
            vector = lambda n: spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float32)  # noqa: E731
        else:
            vector = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {
                "observation": vector(self._raw.observation_dim),
                "achieved_goal": vector(self._raw.goal_dim),
                "desired_goal": vector(self._raw.goal_dim),
            }
        )

    @staticmethod
    def _obs(o, ag, dg):
        return {"observation": o, "achieved_goal": ag, "desired_goal": dg}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        o, ag, dg = self._reset_raw(seed)
        info = {"is_success": float(self._raw.is_success(ag, dg))}
        return self._obs(o, ag, dg), info

    def step(self, action):
        o, ag, dg, reward, terminated, truncated, success = self._step_raw(action)
        return self._obs(o, ag, dg), reward, terminated, truncated, {"is_success": float(success)}

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Rewards of achieved / desired goals of shape ``(..., goal_dim)``, shape ``(...)``."""
        achieved = np.asarray(achieved_goal, dtype=np.float32)
        desired = np.asarray(desired_goal, dtype=np.float32)
        g = self._raw.goal_dim
        if achieved.shape != desired.shape or achieved.shape[-1:] != (g,):
            raise ValueError(
                f"herd env `{self.task}`: compute_reward: shapes {achieved.shape} and {desired.shape}, "
                f"expected equal shapes ending in goal_dim {g}"
            )
        batch = achieved.shape[:-1]
        rewards = self._raw.compute_reward(
            np.ascontiguousarray(achieved.reshape(-1, g)), np.ascontiguousarray(desired.reshape(-1, g))
        )
        return rewards.reshape(batch)

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        """Goal tasks never terminate (as Fetch): the time limit truncates them."""
        return False

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        """The time limit is the registry's (TimeLimit) or the environment's own."""
        return False


class HerdEnv(_Base):
    """A task without goals (Pendulum, the driving track): Box observations."""

    def __init__(self, task: str, render_mode: str | None = None, **options: Any):
        super().__init__(task, render_mode, **options)
        if task == "pendulum":
            high = np.array([1.0, 1.0, 8.0], dtype=np.float32)
            self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        else:
            self.observation_space = spaces.Box(
                -np.inf, np.inf, shape=(self._raw.observation_dim,), dtype=np.float32
            )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        o, _, _ = self._reset_raw(seed)
        return o, {}

    def step(self, action):
        o, _, _, reward, terminated, truncated, _ = self._step_raw(action)
        return o, reward, terminated, truncated, {}


def make_env(task: str, render_mode: str | None = None, **options: Any) -> gymnasium.Env:
    """The Gymnasium environment of a herd task (what the registry's entry points call)."""
    if task in _ARM_TASKS or task == "bit_flip":
        return HerdGoalEnv(task, render_mode=render_mode, **options)
    return HerdEnv(task, render_mode=render_mode, **options)


def _entry(task: str):
    def entry(render_mode: str | None = None, **options: Any) -> gymnasium.Env:
        return make_env(task, render_mode=render_mode, **options)

    entry.__name__ = f"make_{task}"
    return entry


def _register() -> None:
    for env_id, (task, steps) in _TASKS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=_entry(task),
            max_episode_steps=steps,
            vector_entry_point=f"herd.vector:make_vector_{task}",
        )
