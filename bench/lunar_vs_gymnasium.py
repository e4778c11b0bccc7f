#!/usr/bin/env python3
"""LunarLander-v3 steps/s on one core: Gymnasium vs ovi-envs, measured in the same run.

Both sides step with uniformly random actions, reset on termination or at the
1000-step time limit, single-threaded. Run from the repository root with a Python that
has `gymnasium[box2d]` (see tools/gen_lunar_fixtures.py for the venv):

    python bench/lunar_vs_gymnasium.py [--steps 200000] [--repeats 3]

The Rust side is `crates/ovi-envs/examples/bench_lunar.rs`, built here with
`cargo build --release`. If `taskset` exists both sides are pinned to CPU 0.
"""

import argparse
import json
import os
import sys
import shutil
import subprocess
import time

import gymnasium as gym
import numpy as np


def pin():
    return ["taskset", "-c", "0"] if shutil.which("taskset") else []


def bench_gymnasium(steps, seed):
    env = gym.make("LunarLander-v3")
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 4, size=steps)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    if pin() and os.environ.get("OVI_BENCH_PINNED") != "1":
        os.environ["OVI_BENCH_PINNED"] = "1"
        os.execvp(pin()[0], pin() + [sys.executable] + sys.argv)

    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "ovi-envs", "--example", "bench_lunar"],
        check=True,
    )
    target = os.environ.get("CARGO_TARGET_DIR", "target")
    exe = os.path.join(target, "release", "examples", "bench_lunar")

    gym_rates, ovi_rates = [], []
    for r in range(args.repeats):
        gym_rates.append(bench_gymnasium(args.steps, r))
        out = subprocess.run([exe, str(args.steps), str(r)], check=True, capture_output=True, text=True)
        ovi_rates.append(json.loads(out.stdout.strip().splitlines()[-1])["steps_per_sec"])
    g, o = max(gym_rates), max(ovi_rates)
    print(json.dumps({"env": "LunarLander-v3", "steps": args.steps, "repeats": args.repeats,
                      "gymnasium_steps_per_sec": round(g, 1), "ovi_steps_per_sec": round(o, 1),
                      "ratio": round(o / g, 2), "gymnasium": gym.__version__}))
    print(f"LunarLander-v3: ovi {o:,.0f} steps/s, Gymnasium {g:,.0f} steps/s, ratio {o / g:.2f}x (best of {args.repeats})")


if __name__ == "__main__":
    main()
