#!/usr/bin/env python3
"""Golden LunarLanderContinuous-v3 traces from the real Gymnasium, for ovi-envs' parity tests.

Setup (once):
    python3 -m venv /tmp/gymvenv && /tmp/gymvenv/bin/pip install "gymnasium[box2d]==1.*"
Run from the repository root:
    /tmp/gymvenv/bin/python tools/gen_lunar_continuous_fixtures.py

Writes crates/ovi-envs/tests/fixtures/lunar_continuous_traces.txt. Seeds 4000.. are not
used by any other fixture. Actions are float32 (as an agent's Box(-1, 1, (2,), float32)
action is) and recorded as bit patterns, so the Rust side replays exactly the values
Gymnasium saw; Gymnasium clips them to [-1, 1] itself.

Policies:
  "random"    uniform float32 actions in [-1.3, 1.3]^2 (so clipping is exercised),
              numpy Generator seeded 10_000 + seed
  "heuristic" Gymnasium's own `heuristic` for the continuous lander, cast to float32
  "eps"       the heuristic, with probability 0.3 a random action instead
All episodes run under gym.make's TimeLimit(1000).

Line formats (hex bit patterns for everything that must be exact):
  E <policy> <seed> <steps> <terminated 0/1> <truncated 0/1> <return f64 bits>
  A <action 0 f32 bits> <action 1 f32 bits>      (one line per step)
  O <8 x f32 bits>                               (obs after reset, then after every step)
  R <f64 bits>                                   (reward of every step)
  W <awake x3> <lander, leg 0, leg 1: x y angle vx vy omega, f32 bits>
                                                 (after reset, then after every step)
"""

import os
import struct

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

OUT = os.path.join("crates", "ovi-envs", "tests", "fixtures", "lunar_continuous_traces.txt")
EPS = 0.3


def f32hex(x):
    return struct.pack(">f", float(x)).hex()


def f64hex(x):
    return struct.pack(">d", float(x)).hex()


def world_line(u):
    bodies = [u.lander, u.legs[0], u.legs[1]]
    awake = "".join("1" if b.awake else "0" for b in bodies)
    vals = []
    for b in bodies:
        p, v = b.position, b.linearVelocity
        vals += [p[0], p[1], b.angle, v[0], v[1], b.angularVelocity]
    return "W " + awake + " " + " ".join(f32hex(x) for x in vals) + "\n"


def choose(policy, env, obs, rng):
    rand = rng.uniform(-1.3, 1.3, size=2).astype(np.float32)
    if policy == "random":
        return rand
    a = np.asarray(heuristic(env, obs), dtype=np.float32)
    if policy == "eps" and rng.random() < EPS:
        return rand
    return a


def episode(env, policy, seed, f):
    rng = np.random.default_rng(10_000 + seed)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    obs_list, rewards, actions, worlds = [obs], [], [], [world_line(u)]
    total = 0.0
    while True:
        a = choose(policy, env, obs, rng)
        obs, r, term, trunc, _ = env.step(a)
        actions.append(a)
        rewards.append(r)
        obs_list.append(obs)
        worlds.append(world_line(u))
        total += r
        if term or trunc:
            break
    f.write("E %s %d %d %d %d %s\n" % (policy, seed, len(actions), int(term), int(trunc), f64hex(total)))
    for a in actions:
        f.write("A %s %s\n" % (f32hex(a[0]), f32hex(a[1])))
    for o in obs_list:
        f.write("O " + " ".join(f32hex(v) for v in o) + "\n")
    for r in rewards:
        f.write("R " + f64hex(r) + "\n")
    f.writelines(worlds)


def main():
    env = gym.make("LunarLanderContinuous-v3")
    assert gym.__version__.startswith("1."), gym.__version__
    with open(OUT, "w") as f:
        f.write("# gymnasium %s numpy %s: tools/gen_lunar_continuous_fixtures.py\n" % (gym.__version__, np.__version__))
        for policy, seeds in [("random", range(4000, 4003)), ("heuristic", range(4004, 4007)), ("eps", range(4008, 4011))]:
            for seed in seeds:
                episode(env, policy, seed, f)


if __name__ == "__main__":
    main()
