#!/usr/bin/env python3
"""Golden LunarLander-v3 fixtures from the real Gymnasium package, for ovi-envs' parity tests.

Setup (once):
    python3 -m venv /tmp/venv-lunar && /tmp/venv-lunar/bin/pip install "gymnasium[box2d]==1.4.0"
    (the box2d extra builds pybox2d and may need `apt-get install swig`)
Run from the repository root:
    /tmp/venv-lunar/bin/python tools/gen_lunar_fixtures.py

Writes crates/ovi-envs/tests/fixtures/:
  lunar_traces.txt  full per-step traces (obs as f32 bit patterns, reward as f64 bits)
  lunar_sweep.txt   many long episodes: actions, first-contact step, end step, return
  lunar_heuristic.txt  closed-loop heuristic returns (mean, standard error) over many seeds
  lunar_unseeded.txt   reset(seed) then several unseeded resets: the stream must continue

Policies: "random" (uniform actions from a numpy Generator seeded 10_000 + seed),
"heuristic" (Gymnasium's own `heuristic` controller) and "eps" (the heuristic with
probability 0.3 of a random action instead; more varied episodes) and "ground" (the
heuristic until first contact, then noop with random engine pulses 15% of the time:
long episodes that hop and slide on the ground, stressing contacts and sleep). All
episodes run under gym.make's TimeLimit(1000). Recorded actions let the Rust side
replay the same action sequence open-loop.

Line formats (all numbers that must be exact are hex bit patterns):
  E <policy> <seed> <steps> <terminated 0/1> <truncated 0/1> <first_contact_step> <return f64 bits>
  A <actions as a digit string>
  O <8 x f32 bits>                    (traces: obs after reset, then after every step)
  R <f64 bits>                        (traces: reward of every step)
  F <8 x f32 bits>                    (sweep: first observation only)
first_contact_step is the 1-based step index at which a leg or the lander body first
touches the ground (-1 if never), i.e. observations 0..first_contact_step-1 come from
flight without any contact.
"""

import os
import struct
import sys

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

OUT = os.path.join("crates", "ovi-envs", "tests", "fixtures")
EPS = 0.3
GROUND_FIRE = 0.15


def f32hex(x):
    return struct.pack(">f", float(x)).hex()


def f64hex(x):
    return struct.pack(">d", float(x)).hex()


def run_episode(env, policy, seed):
    rng = np.random.default_rng(10_000 + seed)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    obs_list, rewards, actions = [obs], [], []
    first_contact = -1
    total = 0.0
    t = 0
    while True:
        if policy == "random":
            a = int(rng.integers(4))
        elif policy == "heuristic":
            a = int(heuristic(env, obs))
        elif policy == "eps":
            a = int(heuristic(env, obs))
            if rng.random() < EPS:
                a = int(rng.integers(4))
        else:  # "ground": heuristic in flight, then mostly noop with random engine pulses
            if first_contact < 0:
                a = int(heuristic(env, obs))
            else:
                a = int(rng.integers(4)) if rng.random() < GROUND_FIRE else 0
        obs, r, term, trunc, _ = env.step(a)
        t += 1
        actions.append(a)
        rewards.append(r)
        obs_list.append(obs)
        total += r
        touching = u.legs[0].ground_contact or u.legs[1].ground_contact or u.game_over
        if first_contact < 0 and touching:
            first_contact = t
        if term or trunc:
            return dict(
                policy=policy, seed=seed, steps=t, term=term, trunc=trunc,
                first_contact=first_contact, ret=total, actions=actions,
                obs=obs_list, rewards=rewards,
            )


def header(ep):
    return "E %s %d %d %d %d %d %s\n" % (
        ep["policy"], ep["seed"], ep["steps"], int(ep["term"]), int(ep["trunc"]),
        ep["first_contact"], f64hex(ep["ret"]),
    )


def main():
    os.makedirs(OUT, exist_ok=True)
    env = gym.make("LunarLander-v3")
    assert gym.__version__.startswith("1."), gym.__version__

    # Full traces: a few seeds of each policy.
    with open(os.path.join(OUT, "lunar_traces.txt"), "w") as f:
        f.write("# gymnasium %s numpy %s: tools/gen_lunar_fixtures.py\n" % (gym.__version__, np.__version__))
        for policy, seeds in [("random", range(0, 6)), ("heuristic", range(0, 6)), ("eps", range(0, 3)), ("ground", range(0, 3))]:
            for seed in seeds:
                ep = run_episode(env, policy, seed)
                f.write(header(ep))
                f.write("A " + "".join(map(str, ep["actions"])) + "\n")
                for o in ep["obs"]:
                    f.write("O " + " ".join(f32hex(v) for v in o) + "\n")
                for r in ep["rewards"]:
                    f.write("R " + f64hex(r) + "\n")

    # Sweep: many long episodes, actions + outcome only.
    n_sweep = int(os.environ.get("LUNAR_SWEEP", "104"))
    with open(os.path.join(OUT, "lunar_sweep.txt"), "w") as f:
        f.write("# gymnasium %s numpy %s: tools/gen_lunar_fixtures.py\n" % (gym.__version__, np.__version__))
        for policy in ["heuristic", "eps", "random", "ground"]:
            for seed in range(100, 100 + n_sweep):
                ep = run_episode(env, policy, seed)
                f.write(header(ep))
                f.write("A " + "".join(map(str, ep["actions"])) + "\n")
                f.write("F " + " ".join(f32hex(v) for v in ep["obs"][0]) + "\n")

    # Unseeded resets continue the generator: reset(seed=s), then episodes started by
    # reset() with no seed. Lines: "S <seed>", then per episode "A <actions>" and "F <obs
    # after the reset that started it>".
    with open(os.path.join(OUT, "lunar_unseeded.txt"), "w") as f:
        f.write("# gymnasium %s numpy %s: tools/gen_lunar_fixtures.py\n" % (gym.__version__, np.__version__))
        for seed in [42, 7]:
            f.write("S %d\n" % seed)
            obs, _ = env.reset(seed=seed)
            rng = np.random.default_rng(20_000 + seed)
            for _ in range(4):
                f.write("F " + " ".join(f32hex(v) for v in obs) + "\n")
                actions = []
                while True:
                    a = int(rng.integers(4))
                    actions.append(a)
                    _, _, term, trunc, _ = env.step(a)
                    if term or trunc:
                        break
                f.write("A " + "".join(map(str, actions)) + "\n")
                obs, _ = env.reset()

    # Heuristic closed loop over many seeds: the statistical check.
    n_heur = int(os.environ.get("LUNAR_HEUR", "1000"))
    rets = []
    for seed in range(n_heur):
        rets.append(run_episode(env, "heuristic", seed)["ret"])
    rets = np.array(rets)
    mean, se = rets.mean(), rets.std(ddof=1) / np.sqrt(len(rets))
    with open(os.path.join(OUT, "lunar_heuristic.txt"), "w") as f:
        f.write("# closed-loop Gymnasium heuristic, seeds 0..n-1, TimeLimit 1000: n mean stderr\n")
        f.write("%d %r %r\n" % (len(rets), float(mean), float(se)))
    print("heuristic over %d seeds: mean %.3f se %.3f" % (len(rets), mean, se), file=sys.stderr)


if __name__ == "__main__":
    main()
