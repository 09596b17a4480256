"""The Gymnasium contract of every herd environment, from Python."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import herd

KWARGS = {"herd/Stack-v0": {"n_blocks": 2}, "herd/BitFlip-v0": {"n": 8}}


@pytest.mark.parametrize("env_id", herd.ENV_IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gymnasium.make(env_id, **KWARGS.get(env_id, {}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Observation bounds are +-inf, as Fetch's are (the checker warns about those).
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is .*infinity")
        if env_id == "herd/Pendulum-v0":
            # Pendulum-v1's torque is in [-2, 2], which the checker calls unnormalised.
            warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(env.unwrapped)
    env.close()


def test_registry_limits_and_make_by_module():
    assert gymnasium.spec("herd/PickAndPlace-v0").max_episode_steps == 50
    assert gymnasium.spec("herd/Pendulum-v0").max_episode_steps == 200
    env = gymnasium.make("herd:herd/Reach-v0")
    assert env.unwrapped.task == "reach"
    stack = gymnasium.make("herd/Stack-v0", n_blocks=3)
    obs, _ = stack.reset(seed=0)
    assert obs["desired_goal"].shape == (9,) and stack.unwrapped.max_episode_steps == 150
    flip = gymnasium.make("herd/BitFlip-v0", n=5)
    assert flip.action_space == gymnasium.spaces.Discrete(5)


def test_sb3_her_call_pattern_batches_rewards_of_the_steps():
    # SB3's HerReplayBuffer calls env.compute_reward(achieved (batch, G), desired (batch, G), infos).
    env = gymnasium.make("herd/PickAndPlace-v0")
    obs, _ = env.reset(seed=4)
    achieved, desired, rewards, infos = [], [], [], []
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(reward)
        infos.append(info)
    # Relabel half the rows with achieved goals, so both reward values occur.
    desired = np.array(desired)
    relabel = rng.uniform(size=50) < 0.5
    desired[relabel] = np.array(achieved)[relabel]
    batch = env.unwrapped.compute_reward(np.array(achieved), desired, infos)
    assert batch.shape == (50,)
    expected = np.array(rewards, dtype=np.float32)
    expected[relabel] = 0.0
    np.testing.assert_array_equal(batch, expected)
    assert set(np.unique(batch)) == {-1.0, 0.0}
    # Any leading dimensions.
    assert env.unwrapped.compute_reward(np.array(achieved).reshape(5, 10, 3), desired.reshape(5, 10, 3), None).shape == (5, 10)
    assert env.unwrapped.compute_reward(achieved[0], desired[0], infos[0]).shape == ()
    assert env.unwrapped.compute_terminated(achieved[0], desired[0], {}) is False


def test_bad_actions_raise_value_error_and_the_env_survives():
    env = gymnasium.make("herd/PickAndPlace-v0")
    env.reset(seed=0)
    for bad in (np.zeros(3, np.float32), np.array([0, np.nan, 0, 0], np.float32), np.array(["a", "b", "c", "d"]),
                np.zeros((4, 1), np.float32), np.array([0, 0, np.inf, 0])):
        with pytest.raises(ValueError, match="action"):
            env.unwrapped.step(bad)
    # float64 actions (SB3 adds float64 noise) and out-of-range values (clipped, as Fetch) are fine.
    env.step(np.array([2.0, -2.0, 0.0, 0.5]))
    with pytest.raises(ValueError, match="`n`"):
        gymnasium.make("herd/BitFlip-v0", n=0)
    with pytest.raises(ValueError, match="n_blocks"):
        gymnasium.make("herd/Reach-v0", n_blocks=2)
    with pytest.raises(herd.HerdError, match="nope.urdf"):
        gymnasium.make("herd/Reach-v0", urdf="nope.urdf")
    flip = gymnasium.make("herd/BitFlip-v0", n=4)
    flip.reset(seed=0)
    for bad in (4, -1, 1.5, np.array([1, 2])):
        with pytest.raises(ValueError):
            flip.unwrapped.step(bad)


def test_seeded_episodes_repeat_exactly():
    def episode(seed):
        env = gymnasium.make("herd/Push-v0")
        obs, _ = env.reset(seed=seed)
        out = [obs["observation"]]
        for t in range(20):
            obs, *_ = env.step(np.array([np.sin(t), np.cos(t), -0.5, 0.0], np.float32))
            out.append(obs["observation"])
        return np.array(out)

    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


def test_rgb_array_frames():
    env = gymnasium.make("herd/PickAndPlace-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0
    with pytest.raises(ValueError, match="render_mode"):
        gymnasium.make("herd/Pendulum-v0", render_mode="rgb_array")


def test_time_limit_truncates_at_the_registry_limit():
    env = gymnasium.make("herd/Reach-v0")
    env.reset(seed=0)
    for t in range(50):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated
        assert truncated == (t == 49)
