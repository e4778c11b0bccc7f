#!/usr/bin/env python3
"""One OVI run (alg:approximateOVI, CartPole-v1, N = 10): a PyTorch re-run of the authors'
training loop vs `ovi run`, side by side in the same run, one thread each.

The PyTorch side is our own re-implementation of the loop the paper's code runs (its
structure as issue 5 describes it), including what that code does that ovi
avoids: π_k's probabilities are recomputed under no_grad at every one of the 10 Q steps,
every inner iteration builds a fresh policy network from a deep copy of the state dict,
and the expert is an SB3 `PPO.predict` call at every learner step. Settings: τ_E =
⌊N × mean expert length⌋, N rounds of ⌊τ_E/N⌋ (half greedy learner steps, every 25th state
labelled by a sampled expert action; half uniform draws from the offline dataset),
L = 50 inner iterations of 10 Adam steps on Q (lr 1e-3, one persistent Adam) and 10 on
the policy (fresh Adam) towards softmax(0.1·Q), then 10 greedy evaluation episodes.
The expert is the paper's SB3 CartPole PPO (weights read from its zip into an SB3 2.x
policy of the same shape, since SB3 2.x cannot load the 1.x zip itself).

Timed on both sides: one run (rollouts, training, evaluation); not timed: measuring the
expert and collecting the offline dataset (a sweep does that once per env; `ovi run`
reports it as `setup_s`).

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install torch gymnasium stable-baselines3
    cargo build --release -p ovi-cli
    /tmp/venv/bin/python bench/ovi_vs_torch.py [--widths 64 2] [--seeds 1]
"""
import argparse
import copy
import io
import json
import os
import subprocess
import time
import zipfile

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def mlp(sizes):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i + 2 < len(sizes):
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


def load_expert(zip_path, env):
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", env, device="cpu", verbose=0,
                policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh))
    with zipfile.ZipFile(zip_path) as z:
        sd = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu")
    # SB3 1.x `net_arch=[64, 64]` is a shared trunk; SB3 2.x builds separate nets of the same
    # shape, and the policy net with the trunk's weights computes the same action logits.
    for k in [k for k in sd if k.startswith("mlp_extractor.shared_net.")]:
        v = sd.pop(k)
        for head in ("policy_net", "value_net"):
            sd[k.replace("shared_net", head)] = v
    missing, _ = model.policy.load_state_dict(sd, strict=False)
    needed = [k for k in missing if k.startswith(("mlp_extractor.policy_net", "action_net"))]
    if needed:
        raise SystemExit(f"{zip_path}: policy weights missing: {needed}")
    return model


def expert_action(model, obs, deterministic):
    a, _ = model.predict(obs, deterministic=deterministic)
    return int(a)


def greedy(policy, obs):
    with torch.no_grad():
        return int(policy(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)).argmax(1).item())


def rollout(policy, model, env, n_steps, f):
    """n_steps greedy learner steps from a fresh reset; every f-th state of each episode
    labelled by a sampled expert action (the expert is queried at every step)."""
    states, actions = [], []
    obs, _ = env.reset()
    t = 0
    for _ in range(n_steps):
        a_e = expert_action(model, obs, False)
        if t % f == 0:
            states.append(obs.astype(np.float32))
            actions.append(a_e)
        a = greedy(policy, obs)
        obs, _, term, trunc, _ = env.step(a)
        t += 1
        if term or trunc:
            obs, _ = env.reset()
            t = 0
    return torch.tensor(np.array(states), dtype=torch.float32), torch.tensor(actions, dtype=torch.long)


def torch_ovi_run(model, env, offline, width, n, tau_e, f, seed):
    torch.manual_seed(seed)
    env.reset(seed=seed)
    off_s, off_a = offline
    sizes = [4, width, width, 2]
    policy = mlp(sizes)
    q = mlp(sizes)
    q_opt = torch.optim.Adam(q.parameters(), lr=1e-3)
    per_round = tau_e // n
    n_learner = per_round // 2
    n_expert = per_round - n_learner
    agg_s, agg_a = [], []
    for _ in range(n):
        s, a = rollout(policy, model, env, n_learner, f)
        idx = torch.randint(0, off_s.size(0), (n_expert,))
        agg_s += [s, off_s[idx]]
        agg_a += [a, off_a[idx]]
        S, A = torch.cat(agg_s), torch.cat(agg_a)
        rows = torch.arange(S.size(0))
        for _ in range(50):
            for _ in range(10):
                qv = q(S)
                with torch.no_grad():
                    pk = F.softmax(policy(S), dim=1)
                loss = -(qv[rows, A] - (qv * pk).sum(1)).mean()
                q_opt.zero_grad()
                loss.backward()
                q_opt.step()
            nxt = mlp(sizes)
            nxt.load_state_dict(copy.deepcopy(policy.state_dict()))
            p_opt = torch.optim.Adam(nxt.parameters(), lr=1e-3)
            with torch.no_grad():
                target = F.softmax(0.1 * q(S), dim=1)
            for _ in range(10):
                loss = -(target * F.log_softmax(nxt(S), dim=1)).sum(1).mean()
                p_opt.zero_grad()
                loss.backward()
                p_opt.step()
            policy = nxt
    rets = []
    for _ in range(10):
        obs, _ = env.reset()
        ret, done = 0.0, False
        while not done:
            a = greedy(policy, obs)
            obs, r, term, trunc, _ = env.step(a)
            ret += r
            done = term or trunc
        rets.append(ret)
    return float(np.mean(rets))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ovi", default=os.path.join(ROOT, "target/release/ovi"))
    ap.add_argument("--expert", default=os.path.join(ROOT, "../shared/reference/experts/ppo_CartPole_v1.zip"))
    ap.add_argument("--widths", type=int, nargs="+", default=[64, 2])
    ap.add_argument("--seeds", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    env = gym.make("CartPole-v1")
    model = load_expert(args.expert, env)
    # Set-up (not timed): mean expert length and the offline dataset (N_max = 25, f = 25).
    env.reset(seed=0)
    lens = []
    for _ in range(20):
        obs, _ = env.reset()
        t, done = 0, False
        while not done:
            obs, _, term, trunc, _ = env.step(expert_action(model, obs, True))
            t += 1
            done = term or trunc
        lens.append(t)
    mean_len = float(np.mean(lens))
    n, f = 10, 25
    tau_e = int(n * mean_len)
    env.reset(seed=0)
    s, a = [], []
    obs, _ = env.reset()
    t = 0
    for _ in range(int(25 * mean_len)):
        act = expert_action(model, obs, False)
        if t % f == 0:
            s.append(obs.astype(np.float32))
            a.append(act)
        obs, _, term, trunc, _ = env.step(act)
        t += 1
        if term or trunc:
            obs, _ = env.reset()
            t = 0
    offline = (torch.tensor(np.array(s)), torch.tensor(a, dtype=torch.long))
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; tau_E = {tau_e}")
    print(" width seed   torch s   ovi s   ratio   torch return  ovi normalized")
    for w in args.widths:
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            ret = torch_ovi_run(model, env, offline, w, n, tau_e, f, seed)
            t_torch = time.perf_counter() - t0
            out = subprocess.run([args.ovi, "run", "--env", "CartPole-v1", "--algo", "ovi", "--width", str(w),
                                  "--n-traj", str(n), "--seed", str(seed), "--expert", args.expert, "--json"],
                                 capture_output=True, text=True, check=True).stdout
            r = json.loads(out)
            print(f"{w:>6} {seed:>4} {t_torch:9.2f} {r['wall_s']:7.2f} {t_torch / r['wall_s']:6.1f}x"
                  f" {ret:12.1f} {r['normalized']:14.3f}", flush=True)
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
