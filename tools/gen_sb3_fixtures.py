#!/usr/bin/env python3
"""Generate tiny Stable-Baselines3 zips + expected outputs for crates/ovi-sb3 tests.

Run from the repo root inside a venv with stable-baselines3 2.x, gymnasium, torch:
    python tools/gen_sb3_fixtures.py
Writes crates/ovi-sb3/tests/fixtures/*.zip and expected.json. Deterministic (seeded).

Besides models saved by SB3 2.x itself, it hand-builds zips that mimic SB3 1.x's shared
trunk (`mlp_extractor.shared_net.*`) by rewriting policy.pth with torch.save, and
zips that must be rejected (float64 tensor, non-contiguous tensor, CNN keys).
"""
import io
import json
import os
import zipfile

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from stable_baselines3 import A2C, DQN, PPO, SAC

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "ovi-sb3", "tests", "fixtures")
os.makedirs(OUT, exist_ok=True)
torch.manual_seed(0)
np.random.seed(0)
torch.set_num_threads(1)

expected = {}


def obs_batch(env_id, n=5, seed=0):
    env = gym.make(env_id)
    env.observation_space.seed(seed)
    obs = [env.observation_space.sample() for _ in range(n)]
    # Clip CartPole's unbounded velocities to a sane range.
    return np.clip(np.array(obs, dtype=np.float32), -3.0, 3.0)


def strip_optimizer(path):
    """Drop policy.optimizer.pth to keep fixtures small (the importer never reads it)."""
    with zipfile.ZipFile(path) as z:
        entries = {n: z.read(n) for n in z.namelist() if n != "policy.optimizer.pth"}
    write_zip(path, entries)


def write_zip(path, entries):
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for n, b in entries.items():
            z.writestr(n, b)


def record_actor_critic(name, model, env_id):
    obs = obs_batch(env_id)
    pol = model.policy
    pol.set_training_mode(False)
    with torch.no_grad():
        t = torch.as_tensor(obs)
        feats = pol.extract_features(t)
        lat_pi, lat_vf = pol.mlp_extractor(feats)
        logits = pol.action_net(lat_pi)
        probs = pol.get_distribution(t).distribution.probs
        values = pol.predict_values(t)
    expected[name] = {
        "algo": type(model).__name__.lower(),
        "obs": obs.tolist(),
        "logits": logits.double().tolist(),
        "probs": probs.double().tolist(),
        "values": values.squeeze(-1).double().tolist(),
    }


def record_dqn(name, model, env_id):
    obs = obs_batch(env_id)
    with torch.no_grad():
        q = model.policy.q_net(torch.as_tensor(obs))
    expected[name] = {"algo": "dqn", "obs": obs.tolist(), "q_values": q.double().tolist()}


# 1. PPO, SB3 2.x separate pi/vf, tanh (default), CartPole.
m = PPO("MlpPolicy", "CartPole-v1", n_steps=64, batch_size=32, n_epochs=1,
        policy_kwargs=dict(net_arch=[8, 8]), seed=1, device="cpu")
m.learn(64)
p = os.path.join(OUT, "ppo_cartpole_tanh.zip")
m.save(p)
strip_optimizer(p)
record_actor_critic("ppo_cartpole_tanh", m, "CartPole-v1")
ppo_cartpole = m

# 2. A2C, relu, different pi/vf widths, Acrobot.
m = A2C("MlpPolicy", "Acrobot-v1", n_steps=8,
        policy_kwargs=dict(net_arch=dict(pi=[8, 6], vf=[5]), activation_fn=nn.ReLU,
                           ortho_init=False),  # PyTorch default init: O(1) logits
        seed=2, device="cpu")
m.learn(16)
p = os.path.join(OUT, "a2c_acrobot_relu.zip")
m.save(p)
strip_optimizer(p)
record_actor_critic("a2c_acrobot_relu", m, "Acrobot-v1")

# 3. DQN, default relu, CartPole.
m = DQN("MlpPolicy", "CartPole-v1", learning_starts=0, buffer_size=100, batch_size=8,
        train_freq=4, policy_kwargs=dict(net_arch=[8, 8]), seed=3, device="cpu")
m.learn(32)
p = os.path.join(OUT, "dqn_cartpole_relu.zip")
m.save(p)
strip_optimizer(p)
record_dqn("dqn_cartpole_relu", m, "CartPole-v1")

# 4. DQN, tanh, MountainCar (3 actions, 2-dim obs), no hidden layer beyond one.
m = DQN("MlpPolicy", "MountainCar-v0", learning_starts=0, buffer_size=100, batch_size=8,
        policy_kwargs=dict(net_arch=[6], activation_fn=nn.Tanh), seed=4, device="cpu")
p = os.path.join(OUT, "dqn_mountaincar_tanh.zip")
m.save(p)
strip_optimizer(p)
record_dqn("dqn_mountaincar_tanh", m, "MountainCar-v0")


# 5./6. SB3 1.x-style shared trunk, hand-built from the PPO zip's data entry.
def shared_trunk_zip(name, shared, pi, vf, obs_dim=4, n_act=2, act=nn.Tanh):
    """Mimic SB3 1.x MlpExtractor: shared_net, then policy_net / value_net, then heads."""
    def seq(sizes, d_in):
        layers = []
        for h in sizes:
            layers += [nn.Linear(d_in, h), act()]
            d_in = h
        return nn.Sequential(*layers), d_in
    shared_net, d = seq(shared, obs_dim)
    policy_net, dp = seq(pi, d)
    value_net, dv = seq(vf, d)
    action_head = nn.Linear(dp, n_act)
    value_head = nn.Linear(dv, 1)
    sd = {}
    for prefix, mod in [("mlp_extractor.shared_net", shared_net),
                        ("mlp_extractor.policy_net", policy_net),
                        ("mlp_extractor.value_net", value_net),
                        ("action_net", action_head), ("value_net", value_head)]:
        for k, v in mod.state_dict().items():
            sd[f"{prefix}.{k}"] = v
    buf = io.BytesIO()
    torch.save(sd, buf)
    with zipfile.ZipFile(os.path.join(OUT, "ppo_cartpole_tanh.zip")) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    entries["policy.pth"] = buf.getvalue()
    entries["_stable_baselines3_version"] = b"1.7.0"
    write_zip(os.path.join(OUT, name + ".zip"), entries)
    obs = obs_batch("CartPole-v1")
    with torch.no_grad():
        t = torch.as_tensor(obs)
        h = shared_net(t)
        logits = action_head(policy_net(h))
        values = value_head(value_net(h)).squeeze(-1)
    expected[name] = {
        "algo": "ppo", "obs": obs.tolist(), "logits": logits.double().tolist(),
        "probs": torch.softmax(logits, -1).double().tolist(), "values": values.double().tolist(),
        "n_shared": len(shared),
    }
    return sd, entries


shared_sd, shared_entries = shared_trunk_zip("ppo_shared_v1_style", [8, 8], [], [])
shared_trunk_zip("ppo_mixed_v1_style", [8], [6], [4])


# 7. Rejected: float64 tensor, non-contiguous tensor, CNN-like extra parameter.
def variant(name, mutate):
    sd = {k: v.clone() for k, v in shared_sd.items()}
    mutate(sd)
    buf = io.BytesIO()
    torch.save(sd, buf)
    entries = dict(shared_entries)
    entries["policy.pth"] = buf.getvalue()
    write_zip(os.path.join(OUT, name + ".zip"), entries)


variant("bad_float64", lambda sd: sd.__setitem__("action_net.weight", sd["action_net.weight"].double()))
variant("bad_noncontig", lambda sd: sd.__setitem__(
    "mlp_extractor.shared_net.2.weight", sd["mlp_extractor.shared_net.2.weight"].t().contiguous().t()))
variant("bad_cnn_keys", lambda sd: sd.__setitem__("features_extractor.cnn.0.weight", torch.zeros(4, 1, 3, 3)))

# 8. Rejected: Box action space (SAC and PPO on Pendulum).
m = SAC("MlpPolicy", "Pendulum-v1", buffer_size=10, policy_kwargs=dict(net_arch=[4]), seed=5, device="cpu")
p = os.path.join(OUT, "sac_pendulum.zip")
m.save(p, exclude=["replay_buffer"])
strip_optimizer(p)
m = PPO("MlpPolicy", "Pendulum-v1", n_steps=8, batch_size=8, policy_kwargs=dict(net_arch=[4]), seed=6, device="cpu")
p = os.path.join(OUT, "ppo_pendulum_box.zip")
m.save(p)
strip_optimizer(p)

# 9. Missing policy.pth.
with zipfile.ZipFile(os.path.join(OUT, "ppo_cartpole_tanh.zip")) as z:
    entries = {n: z.read(n) for n in z.namelist() if n != "policy.pth"}
write_zip(os.path.join(OUT, "bad_no_policy.zip"), entries)

with open(os.path.join(OUT, "expected.json"), "w") as f:
    json.dump(expected, f, indent=1)
print("wrote", sorted(os.listdir(OUT)))
