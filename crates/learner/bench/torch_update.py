"""The PyTorch counterpart of herd's DDPG update benchmark (`cargo xtask bench --compare-torch`).

The same networks as `herd_learner::bench::ddpg_updates`: actor 28 -> 256 -> 256 -> 256 -> 4
(tanh output), critic (28 + 4) -> 256 -> 256 -> 256 -> 1, ReLU, float32 on the CPU, in eager
mode. One update is the DDPG update of the HER reference:

  with no_grad: a' = tanh(actor_targ(s')); y = clamp(r + gamma * critic_targ(s', a'), -1/(1-gamma), 0)
  critic: mse(critic(s, a), y), backward, Adam step
  actor:  -mean critic(s, tanh(actor(s))), backward, Adam step
  targets: polyak averaging of both target networks (torch._foreach_lerp_)

on fixed random tensors (no replay sampling). herd's update does a little more (input
normalisation, the action L2 term of the actor loss) and moves its targets once per cycle
instead of every update; both differences are well under 1 % of the update's arithmetic.

Protocol (so that the Rust side can interleave its own runs with these): one command per line
on stdin, one JSON object per line on stdout.
  update <batch> <threads> <seconds>  -> {"batch", "threads", "updates_per_s", "n"}
  sgemm <size> <threads> <seconds>    -> {"size", "threads", "gflops"}
  quit
The first line written is {"torch": "<version>"}.
"""
import json
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

OBS, ACT, H = 28, 4, 256
GAMMA, TAU = 0.98, 0.05


def mlp(i, o):
    return nn.Sequential(nn.Linear(i, H), nn.ReLU(), nn.Linear(H, H), nn.ReLU(),
                         nn.Linear(H, H), nn.ReLU(), nn.Linear(H, o))


class Learner:
    def __init__(self, batch):
        torch.manual_seed(0)
        self.actor, self.critic = mlp(OBS, ACT), mlp(OBS + ACT, 1)
        self.actor_t, self.critic_t = mlp(OBS, ACT), mlp(OBS + ACT, 1)
        self.actor_t.load_state_dict(self.actor.state_dict())
        self.critic_t.load_state_dict(self.critic.state_dict())
        for p in list(self.actor_t.parameters()) + list(self.critic_t.parameters()):
            p.requires_grad_(False)
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=1e-3)
        self.opt_c = torch.optim.Adam(self.critic.parameters(), lr=1e-3)
        self.s, self.s2 = torch.randn(batch, OBS), torch.randn(batch, OBS)
        self.a = torch.rand(batch, ACT) * 2 - 1
        self.r = -torch.randint(0, 2, (batch, 1)).float()
        self.online = list(self.actor.parameters()) + list(self.critic.parameters())
        self.target = list(self.actor_t.parameters()) + list(self.critic_t.parameters())
        self.clip = 1.0 / (1.0 - GAMMA)

    def update(self):
        with torch.no_grad():
            a2 = torch.tanh(self.actor_t(self.s2))
            y = (self.r + GAMMA * self.critic_t(torch.cat([self.s2, a2], 1))).clamp_(-self.clip, 0.0)
        q = self.critic(torch.cat([self.s, self.a], 1))
        loss_q = F.mse_loss(q, y)
        self.opt_c.zero_grad(set_to_none=True)
        loss_q.backward()
        self.opt_c.step()
        pi = torch.tanh(self.actor(self.s))
        loss_pi = -self.critic(torch.cat([self.s, pi], 1)).mean()
        self.opt_a.zero_grad(set_to_none=True)
        loss_pi.backward()
        self.opt_a.step()
        with torch.no_grad():
            torch._foreach_lerp_(self.target, self.online, TAU)


def measure_update(batch, threads, seconds):
    torch.set_num_threads(threads)
    learner = Learner(batch)
    for _ in range(3):
        learner.update()
    start, n = time.perf_counter(), 0
    while time.perf_counter() - start < seconds or n < 5:
        learner.update()
        n += 1
    return {"batch": batch, "threads": threads, "n": n,
            "updates_per_s": n / (time.perf_counter() - start)}


def measure_sgemm(size, threads, seconds):
    torch.set_num_threads(threads)
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    start, n = time.perf_counter(), 0
    while time.perf_counter() - start < seconds or n < 3:
        a @ b
        n += 1
    return {"size": size, "threads": threads,
            "gflops": 2 * size ** 3 * n / (time.perf_counter() - start) / 1e9}


def main():
    print(json.dumps({"torch": torch.__version__}), flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        if words[0] == "quit":
            break
        if words[0] == "update" and len(words) == 4:
            out = measure_update(int(words[1]), int(words[2]), float(words[3]))
        elif words[0] == "sgemm" and len(words) == 4:
            out = measure_sgemm(int(words[1]), int(words[2]), float(words[3]))
        else:
            out = {"error": f"unknown command {line.strip()!r}"}
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
