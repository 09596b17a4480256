"""Steps per second from Python: herd's PickAndPlace (one env, and the vector env on 2
threads) beside Gymnasium-Robotics' MuJoCo FetchPickAndPlace-v4, interleaved in one run.

Method (as the MuJoCo measurement of the project's env_throughput script): uniform random
actions in [-1, 1]^4 pre-generated with numpy, `reset()` every 50 steps (the time limit),
resets inside the timed region, the env as `gymnasium.make` returns it. The vector env
autoresets itself; its rate counts the steps of all its environments. Rounds alternate
herd / MuJoCo / herd vector so that load on a shared machine hits all three alike; the
summary gives medians and the ratios of medians.

Usage: python throughput.py [--steps 5000] [--rounds 5] [--json out.json]
Needs gymnasium-robotics and mujoco for the MuJoCo rows (skipped without them).
"""
import argparse
import json
import statistics
import time

import gymnasium as gym
import numpy as np

import herd

EP_LEN = 50


def single(env_id, steps, seed):
    env = gym.make(env_id)
    acts = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(steps, 4)).astype(np.float32)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for i in range(steps):
        env.step(acts[i])
        if (i + 1) % EP_LEN == 0:
            env.reset()
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def vector(num_envs, threads, steps, seed):
    envs = herd.HerdVectorEnv("pick_place", num_envs=num_envs, threads=threads)
    calls = steps // num_envs
    acts = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(calls, num_envs, 4)).astype(np.float32)
    envs.reset(seed=seed)
    t0 = time.perf_counter()
    for i in range(calls):
        envs.step(acts[i])
    return calls * num_envs / (time.perf_counter() - t0)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--json")
    args = parser.parse_args()
    try:
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
        mujoco_id = "FetchPickAndPlace-v4"
    except ImportError:
        mujoco_id = None
    rates = {"herd PickAndPlace, 1 env": [], "herd PickAndPlace, vector 2 envs / 2 threads": []}
    if mujoco_id:
        rates["MuJoCo FetchPickAndPlace-v4, 1 env"] = []
    for r in range(args.rounds):
        rates["herd PickAndPlace, 1 env"].append(single("herd/PickAndPlace-v0", args.steps, r))
        if mujoco_id:
            rates["MuJoCo FetchPickAndPlace-v4, 1 env"].append(single(mujoco_id, args.steps, r))
        rates["herd PickAndPlace, vector 2 envs / 2 threads"].append(vector(2, 2, args.steps, r))
        print(f"round {r}: " + ", ".join(f"{k}: {v[-1]:.0f}" for k, v in rates.items()), flush=True)
    medians = {k: statistics.median(v) for k, v in rates.items()}
    for k, v in medians.items():
        print(f"{k}: median {v:.0f} steps/s over {args.rounds} rounds of {args.steps} steps")
    if mujoco_id:
        base = medians["MuJoCo FetchPickAndPlace-v4, 1 env"]
        for k, v in medians.items():
            print(f"ratio {k} / MuJoCo 1 env: {v / base:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rates": rates, "medians": medians, "steps": args.steps, "rounds": args.rounds}, f, indent=1)


if __name__ == "__main__":
    main()
