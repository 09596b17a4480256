"""Demo files as numpy: the reference .npz fixture, herd's MCAP files, refusals."""

import pathlib
import subprocess

import numpy as np
import pytest

import herd

ROOT = pathlib.Path(__file__).resolve().parents[3]
DATA = ROOT / "crates" / "record" / "tests" / "data"


def fixture_values():
    # The fixture's own values, read with numpy's unpickler (trusted: the repository made it).
    d = np.load(DATA / "reference_pick_place.npz", allow_pickle=True)
    obs = np.array([[step["observation"] for step in ep] for ep in d["obs"]], dtype=np.float32)
    ag = np.array([[step["achieved_goal"] for step in ep] for ep in d["obs"]], dtype=np.float32)
    g = np.array([[step["desired_goal"] for step in ep[:-1]] for ep in d["obs"]], dtype=np.float32)
    success = np.array([[info["is_success"] for info in ep] for ep in d["info"]]) != 0
    return obs, ag, g, np.asarray(d["acs"], dtype=np.float32), success


def test_reference_npz_imports_with_the_fixture_values():
    demos = herd.demos.from_reference_npz(DATA / "reference_pick_place.npz", task="pick_place")
    obs, ag, g, acs, success = fixture_values()
    np.testing.assert_array_equal(demos["obs"], obs)
    np.testing.assert_array_equal(demos["achieved_goal"], ag)
    np.testing.assert_array_equal(demos["desired_goal"], g)
    np.testing.assert_array_equal(demos["acs"], acs)
    np.testing.assert_array_equal(demos["is_success"], success)
    np.testing.assert_array_equal(demos["rewards"], success.astype(np.float32) - 1)
    assert demos["meta"]["task"] == "pick_place" and demos["meta"]["observation_dim"] == 25
    old = herd.demos.from_reference_npz(DATA / "reference_pick_place_protocol2.npz", task="pick_place")
    np.testing.assert_array_equal(old["obs"], obs)


def test_save_and_load_round_trip(tmp_path):
    demos = herd.demos.from_reference_npz(DATA / "reference_pick_place.npz", task="pick_place")
    out = tmp_path / "demos.mcap"
    written = herd.demos.save(out, demos)
    assert written["episodes"] == 3 and written["steps"] == 150
    back = herd.demos.load(out)
    for key in ("obs", "achieved_goal", "desired_goal", "acs", "rewards", "is_success", "terminated", "truncated"):
        np.testing.assert_array_equal(back[key], demos[key])
    with pytest.raises(herd.HerdError, match="overwrite"):
        herd.demos.save(out, demos)
    herd.demos.save(out, demos, overwrite=True)


def test_command_line_import_gives_the_same_episodes(tmp_path):
    out = tmp_path / "cli.mcap"
    run = subprocess.run(
        ["cargo", "run", "--quiet", "-p", "xtask", "--", "import-npz", str(DATA / "reference_pick_place.npz"),
         "--task", "pick_place", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    cli = herd.demos.load(out)
    obs, ag, g, acs, success = fixture_values()
    np.testing.assert_array_equal(cli["obs"], obs)
    np.testing.assert_array_equal(cli["acs"], acs)
    np.testing.assert_array_equal(cli["is_success"], success)


def test_a_pickle_naming_another_class_is_refused(tmp_path):
    with pytest.raises(herd.HerdError, match=r"reference_evil\.npz.*posix\.system"):
        herd.demos.from_reference_npz(DATA / "reference_evil.npz", task="pick_place")
    assert not (tmp_path / "pwned.txt").exists() and not pathlib.Path("pwned.txt").exists()
    with pytest.raises(herd.HerdError, match="observation_dim"):
        herd.demos.from_reference_npz(DATA / "reference_pick_place.npz", task="reach")
    with pytest.raises(herd.HerdError, match="missing.npz"):
        herd.demos.load(tmp_path / "missing.npz")


def test_episodes_recorded_in_python_save_and_load(tmp_path):
    import gymnasium

    env = gymnasium.make("herd/BitFlip-v0", n=4)
    keys = ("obs", "achieved_goal", "desired_goal", "acs", "rewards", "is_success", "terminated")
    demos = {k: [] for k in keys}
    demos["truncated"], demos["seeds"] = [], []
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        ep = {k: [] for k in keys}
        ep["obs"].append(obs["observation"])
        ep["achieved_goal"].append(obs["achieved_goal"])
        done = False
        while not done:
            flip = int(np.argmax(obs["observation"] != obs["desired_goal"]))
            ep["desired_goal"].append(obs["desired_goal"])
            obs, reward, terminated, truncated, info = env.step(flip)
            done = terminated or truncated
            for k, v in (("obs", obs["observation"]), ("achieved_goal", obs["achieved_goal"]), ("acs", [flip]),
                         ("rewards", reward), ("is_success", info["is_success"] > 0), ("terminated", terminated)):
                ep[k].append(v)
        for k in keys:
            demos[k].append(np.array(ep[k]))
        demos["truncated"].append(truncated)
        demos["seeds"].append(seed)
    out = tmp_path / "flip.mcap"
    herd.demos.save(out, demos, task="bit_flip")
    back = herd.demos.load(out)
    assert back["meta"]["task"] == "bit_flip" and back["seeds"] == [0, 1, 2]
    for k in keys:
        for a, b in zip(back[k], demos[k]):
            np.testing.assert_array_equal(a, np.asarray(b, dtype=a.dtype))


def test_arm_demos_saved_from_python_record_their_environment_settings(tmp_path):
    import gymnasium

    env = gymnasium.make("herd/Stack-v0", n_blocks=3)
    keys = ("obs", "achieved_goal", "desired_goal", "acs", "rewards", "is_success", "terminated")
    demos = {k: [] for k in keys}
    demos["truncated"] = []
    obs, _ = env.reset(seed=5)
    ep = {k: [] for k in keys}
    ep["obs"].append(obs["observation"])
    ep["achieved_goal"].append(obs["achieved_goal"])
    for _ in range(4):
        ep["desired_goal"].append(obs["desired_goal"])
        action = np.array([0.3, 0.0, -0.2, 1.0], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        for k, v in (("obs", obs["observation"]), ("achieved_goal", obs["achieved_goal"]), ("acs", action),
                     ("rewards", reward), ("is_success", info["is_success"] > 0), ("terminated", terminated)):
            ep[k].append(v)
    for k in keys:
        demos[k].append(np.array(ep[k]))
    demos["truncated"].append(False)
    out = tmp_path / "stack3.mcap"
    herd.demos.save(out, demos, task="stack", n_blocks=3)
    back = herd.demos.load(out)
    settings = back["meta"]["env_config"]
    # The settings `cargo xtask train` compares with the run's: the task and its three blocks.
    assert '"task":"stack"' in settings and '"n_blocks":3' in settings
    assert back["meta"]["action_mode"] == "cartesian"
    # Saved again from what was loaded, the file keeps them; demos imported from the
    # reference's .npz (another simulator) record none, also when saved again.
    again = tmp_path / "again.mcap"
    herd.demos.save(again, back)
    assert herd.demos.load(again)["meta"]["env_config"] == settings
    imported = herd.demos.from_reference_npz(DATA / "reference_pick_place.npz", task="pick_place")
    assert imported["meta"]["env_config"] == ""
    herd.demos.save(tmp_path / "imported.mcap", imported)
    assert herd.demos.load(tmp_path / "imported.mcap")["meta"]["env_config"] == ""
    # Settings of another task are refused, naming the field.
    back["meta"]["env_config"] = settings.replace('"task":"stack"', '"task":"push"')
    with pytest.raises(herd.HerdError, match="env_config"):
        herd.demos.save(tmp_path / "bad.mcap", back)
    assert not (tmp_path / "bad.mcap").exists()
