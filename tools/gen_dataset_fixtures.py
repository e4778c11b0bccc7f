#!/usr/bin/env python3
"""Writes offline-dataset fixtures with real PyTorch's `torch.save`, in the format of the
authors' released datasets (`{"states": float32 [n, obs_dim], "actions": int64 [n]}`), for
`crates/ovi-lab/tests/dataset.rs`. The states are the first CartPole-v1 states of
`gymnasium.make("CartPole-v1")` after `reset(seed=0)` and one more `reset()` (where the authors'
released CartPole file and ovi's own collection from seed 0 both start), under alternating
actions, so the test can also check them against ovi's own CartPole.

Usage (needs torch and gymnasium; ovi itself never does):
    python3 -m venv /tmp/venv-ds && /tmp/venv-ds/bin/pip install torch gymnasium
    /tmp/venv-ds/bin/python tools/gen_dataset_fixtures.py
Output: crates/ovi-lab/tests/fixtures/{cartpole_5.pt, bad_float64_actions.pt, bad_nan.pt,
expected.json}.
"""
import json
import os

import gymnasium as gym
import numpy as np
import torch

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "ovi-lab", "tests", "fixtures")
os.makedirs(OUT, exist_ok=True)

env = gym.make("CartPole-v1")
env.reset(seed=0)
obs, _ = env.reset()
states, actions = [], []
for t in range(5):
    a = t % 2
    states.append(obs)
    actions.append(a)
    obs, *_ = env.step(a)
states = np.array(states, dtype=np.float32)
torch.save({"states": torch.tensor(states), "actions": torch.tensor(actions, dtype=torch.int64)},
           os.path.join(OUT, "cartpole_5.pt"))
# Actions as float64: the reader must refuse it by name.
torch.save({"states": torch.tensor(states), "actions": torch.tensor(actions, dtype=torch.float64)},
           os.path.join(OUT, "bad_float64_actions.pt"))
# A NaN state (row 1, column 2): the reader must refuse it with its place.
nan = states.copy()
nan[1, 2] = np.nan
torch.save({"states": torch.tensor(nan), "actions": torch.tensor(actions, dtype=torch.int64)},
           os.path.join(OUT, "bad_nan.pt"))
with open(os.path.join(OUT, "expected.json"), "w") as f:
    json.dump({"torch": torch.__version__, "gymnasium": gym.__version__,
               "states": [[float(v) for v in s] for s in states], "actions": actions}, f, indent=1)
print("wrote", OUT)
