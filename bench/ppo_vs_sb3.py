#!/usr/bin/env python3
"""PPO wall time: Stable-Baselines3 (PyTorch, one thread) vs `ovi expert train`, same run.

Both train CartPole-v1 with the paper experts' settings (8 envs, n_steps 2048, batch 64,
10 epochs, lr 3e-4, gamma 0.99, GAE 0.95, clip 0.2, ent 0.01, vf 0.5, max grad norm 0.5,
separate [64, 64] tanh nets) for --steps environment steps (both round up to whole
8x2048 rollouts), and the script prints steps/s of each and the ratio. SB3 and ovi runs are
interleaved (--repeats) so machine load hits both sides.

Setup (once):
    python3 -m venv /tmp/venv-rl && /tmp/venv-rl/bin/pip install stable-baselines3 gymnasium
    cargo build --release -p ovi-cli
Run:
    /tmp/venv-rl/bin/python bench/ppo_vs_sb3.py --ovi target/release/ovi --steps 100000
"""
import argparse
import os
import subprocess
import tempfile
import time


def run_sb3(steps: int, seed: int) -> tuple[int, float]:
    import torch
    torch.set_num_threads(1)
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
    model = PPO(
        "MlpPolicy", env, n_steps=2048, batch_size=64, n_epochs=10, learning_rate=3e-4,
        gamma=0.99, gae_lambda=0.95, clip_range=0.2, ent_coef=0.01, vf_coef=0.5,
        max_grad_norm=0.5, policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]),
                                              activation_fn=torch.nn.Tanh),
        seed=seed, device="cpu", verbose=0,
    )
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    return model.num_timesteps, time.perf_counter() - t


def run_ovi(ovi: str, steps: int, seed: int) -> tuple[int, float]:
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "e.safetensors")
        t = time.perf_counter()
        p = subprocess.run([ovi, "expert", "train", "--env", "CartPole-v1", "--steps", str(steps),
                            "--seed", str(seed), "--eval-episodes", "0", "--out", out],
                           capture_output=True, text=True, check=True)
        secs = time.perf_counter() - t
    # "trained N steps in ..." on stderr
    n = int(p.stderr.split("trained ")[1].split(" ")[0])
    return n, secs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ovi", default="target/release/ovi")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--ovi-steps", type=int, default=None, help="ovi run length (default --steps)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    sb3_rates, ovi_rates = [], []
    for r in range(a.repeats):
        n, s = run_sb3(a.steps, a.seed + r)
        sb3_rates.append(n / s)
        print(f"sb3  run {r}: {n} steps in {s:.2f} s = {n / s:.0f} steps/s", flush=True)
        n, s = run_ovi(a.ovi, a.ovi_steps or a.steps, a.seed + r)
        ovi_rates.append(n / s)
        print(f"ovi  run {r}: {n} steps in {s:.2f} s = {n / s:.0f} steps/s (process wall time)", flush=True)
    sb3 = sum(sb3_rates) / len(sb3_rates)
    ovi = sum(ovi_rates) / len(ovi_rates)
    print(f"PPO CartPole-v1: ovi {ovi:.0f} steps/s, SB3 {sb3:.0f} steps/s, ratio {ovi / sb3:.1f}x")
    print(f"  => 1M-step expert: ovi ≈ {1_015_808 / ovi:.0f} s, SB3 ≈ {1_015_808 / sb3:.0f} s")


if __name__ == "__main__":
    main()
