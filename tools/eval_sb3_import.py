#!/usr/bin/env python3
"""End-to-end check of ovi-sb3's import of an SB3 zip (works on SB3 1.x / gym 0.21 zips
that current SB3 cannot load).

1. Loads the raw state dict from the zip's policy.pth with torch (no SB3 involved) and
   runs the network as SB3 builds it (shared_net -> policy_net/value_net -> heads, or
   q_net.q_net), comparing it with (a) a numpy forward of the weights ovi-sb3
   extracted and (b) ovi-sb3's own forward outputs on the probe observations, both
   from the JSON the Rust example `sb3_to_json` writes.
2. Runs Gymnasium episodes with the *Rust-extracted* weights, deterministic argmax.

    cargo run -p ovi-sb3 --example sb3_to_json -- MODEL.zip /tmp/m.json
    python tools/eval_sb3_import.py MODEL.zip /tmp/m.json CartPole-v1 [episodes]
"""
import io
import json
import re
import sys
import zipfile

import gymnasium as gym
import numpy as np
import torch


def torch_forward(sd, x, act):
    """SB3's MlpExtractor / QNetwork forward from raw state dict keys."""
    def seq(prefix, h):
        idx = sorted({int(m.group(1)) for k in sd for m in [re.match(re.escape(prefix) + r"\.(\d+)\.weight$", k)] if m})
        for n, i in enumerate(idx):
            h = h @ sd[f"{prefix}.{i}.weight"].T + sd[f"{prefix}.{i}.bias"]
            if prefix != "q_net.q_net" or n + 1 < len(idx):
                h = act(h)
        return h
    if "q_net.q_net.0.weight" in sd:
        return seq("q_net.q_net", x), None
    h = seq("mlp_extractor.shared_net", x)
    pi = seq("mlp_extractor.policy_net", h)
    vf = seq("mlp_extractor.value_net", h)
    logits = pi @ sd["action_net.weight"].T + sd["action_net.bias"]
    value = vf @ sd["value_net.weight"].T + sd["value_net.bias"]
    return logits, value[:, 0]


def rust_forward(layers, x, act):
    h = x
    for n, l in enumerate(layers):
        w = np.asarray(l["weight"], dtype=np.float32).reshape(l["out_dim"], l["in_dim"])
        h = h @ w.T + np.asarray(l["bias"], dtype=np.float32)
        if n + 1 < len(layers):
            h = act(h)
    return h


def main():
    zpath, jpath, env_id = sys.argv[1:4]
    episodes = int(sys.argv[4]) if len(sys.argv) > 4 else 100
    with zipfile.ZipFile(zpath) as z:
        sd = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    doc = json.load(open(jpath))
    m, probe = doc["model"], doc["probe"]
    act_np = {"tanh": np.tanh, "relu": lambda v: np.maximum(v, 0)}[m["activation"]]
    act_t = {"tanh": torch.tanh, "relu": torch.relu}[m["activation"]]

    rng = np.random.default_rng(0)
    obs = rng.uniform(-2, 2, size=(1000, m["obs_dim"])).astype(np.float32)
    with torch.no_grad():
        t_out, t_val = torch_forward(sd, torch.as_tensor(obs), act_t)
    r_out = rust_forward(m["policy"], obs, act_np)
    diff = float(np.abs(r_out - t_out.numpy()).max())
    line = f"max|logits_rust - logits_torch| = {diff:.3g}"
    if t_val is not None:
        r_val = rust_forward(m["value"], obs, act_np)[:, 0]
        line += f", max|value diff| = {float(np.abs(r_val - t_val.numpy()).max()):.3g}"
    print(line)
    # The Rust forward pass itself (Sb3Model::action_logits / value) vs torch.
    pobs = torch.as_tensor(np.asarray(probe["obs"], dtype=np.float32))
    with torch.no_grad():
        p_out, p_val = torch_forward(sd, pobs, act_t)
    line = f"Rust forward vs torch ({len(pobs)} obs): max|out diff| = " \
        f"{float(np.abs(np.asarray(probe['out']) - p_out.double().numpy()).max()):.3g}"
    if p_val is not None:
        line += f", max|value diff| = {float(np.abs(np.asarray(probe['value']) - p_val.double().numpy()).max()):.3g}"
    print(line)

    env = gym.make(env_id)
    rets = []
    for ep in range(episodes):
        o, _ = env.reset(seed=ep)
        done, ret = False, 0.0
        while not done:
            z = rust_forward(m["policy"], np.asarray(o, dtype=np.float32)[None], act_np)[0]
            o, r, term, trunc, _ = env.step(int(np.argmax(z)))
            ret += r
            done = term or trunc
        rets.append(ret)
    rets = np.array(rets)
    print(f"{env_id}: {episodes} episodes, deterministic argmax, mean return {rets.mean():.2f} "
          f"± {rets.std(ddof=0):.2f} (std), stderr {rets.std(ddof=1) / np.sqrt(episodes):.2f}, "
          f"min {rets.min():.0f}, max {rets.max():.0f}")


if __name__ == "__main__":
    main()
