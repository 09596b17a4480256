"""The vector environment: Gymnasium 1.x next-step autoreset, seeds, threads."""

import gymnasium
import numpy as np
import pytest

import herd
from herd.vector import HerdVectorEnv


def rollout(threads, steps=60, task="reach", **options):
    envs = HerdVectorEnv(task, num_envs=3, threads=threads, **options)
    obs, info = envs.reset(seed=11)
    rng = np.random.default_rng(1)
    out = [obs]
    flags = []
    for _ in range(steps):
        actions = envs.action_space.sample() if task == "bit_flip" else rng.uniform(-1, 1, (3, 4)).astype(np.float32)
        obs, reward, terminated, truncated, info = envs.step(actions)
        out.append(obs)
        flags.append((reward, terminated, truncated, info))
    return out, flags


def test_threads_do_not_change_results_and_match_single_envs():
    one, _ = rollout(1)
    two, _ = rollout(2)
    for a, b in zip(one, two):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    # Environment 1 is the single env seeded 12.
    env = gymnasium.make("herd/Reach-v0")
    obs, _ = env.reset(seed=12)
    np.testing.assert_array_equal(obs["observation"], one[0]["observation"][1])


def test_next_step_autoreset():
    envs = HerdVectorEnv("bit_flip", num_envs=2, threads=2, n=3)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    envs.reset(seed=0)
    ended = np.zeros(2, dtype=bool)
    saw_reset = False
    for _ in range(10):
        obs, reward, terminated, truncated, info = envs.step(np.array([0, 1]))
        # Environments whose episode ended on the previous step are reset now.
        assert np.all(reward[ended] == 0.0) and not np.any(terminated[ended] | truncated[ended])
        saw_reset |= bool(ended.any())
        ended = terminated | truncated
        assert info["is_success"].shape == (2,)
    assert saw_reset


def test_make_vec_and_bad_actions():
    envs = gymnasium.make_vec("herd/PickAndPlace-v0", num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = envs.reset(seed=0)
    assert obs["observation"].shape == (2, 25) and obs["observation"].dtype == np.float32
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 4), np.float32))
    with pytest.raises(ValueError, match="environment 1"):
        envs.step(np.array([[0, 0, 0, 0], [0, np.nan, 0, 0]], np.float32))
    envs.step(np.zeros((2, 4)))
    envs.close()
