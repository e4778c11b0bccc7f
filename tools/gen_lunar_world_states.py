#!/usr/bin/env python3
"""World states of Gymnasium's LunarLander step by step, from pybox2d, for ovi-envs' tests
of its Rust physics (crates/ovi-envs/src/physics/).

Setup (once):
    python3 -m venv /tmp/gymvenv && /tmp/gymvenv/bin/pip install "gymnasium[box2d]==1.*"
Run from the repository root:
    /tmp/gymvenv/bin/python tools/gen_lunar_world_states.py

Writes crates/ovi-envs/tests/fixtures/lunar_world_states.txt: for each episode, after the
reset and after every step, the state of every moving body (lander, left leg, right leg)
as pybox2d's Box2D holds it: position, angle, linear and angular velocity (f32 bit
patterns) and the awake flag. Seeds 3000.. are not used by any other fixture.

Policies are those of tools/gen_lunar_fixtures.py ("random", "heuristic", "eps",
"ground"); the actions are recorded, so the Rust side replays them open loop and
compares every body bit for bit after every step. Episodes run under gym.make's
TimeLimit(1000).

Line formats:
  E <env id> <policy> <seed> <steps>
  A <actions, discrete: a digit string>
  W <awake flags of lander, leg 0, leg 1 as 3 digits> <3 bodies x 6 f32 bits: x y angle vx vy omega>
"""

import os
import struct

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

OUT = os.path.join("crates", "ovi-envs", "tests", "fixtures", "lunar_world_states.txt")
EPS = 0.3
GROUND_FIRE = 0.15


def f32hex(x):
    return struct.pack(">f", float(x)).hex()


def world_line(u):
    bodies = [u.lander, u.legs[0], u.legs[1]]
    awake = "".join("1" if b.awake else "0" for b in bodies)
    vals = []
    for b in bodies:
        p, v = b.position, b.linearVelocity
        vals += [p[0], p[1], b.angle, v[0], v[1], b.angularVelocity]
    return "W " + awake + " " + " ".join(f32hex(x) for x in vals) + "\n"


def choose(policy, env, obs, rng, touched):
    if policy == "random":
        return int(rng.integers(4))
    if policy == "heuristic":
        return int(heuristic(env, obs))
    if policy == "eps":
        a = int(heuristic(env, obs))
        return int(rng.integers(4)) if rng.random() < EPS else a
    if not touched:
        return int(heuristic(env, obs))
    return int(rng.integers(4)) if rng.random() < GROUND_FIRE else 0


def episode(env, policy, seed, f):
    rng = np.random.default_rng(10_000 + seed)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    lines, actions, touched = [world_line(u)], [], False
    while True:
        a = choose(policy, env, obs, rng, touched)
        obs, _, term, trunc, _ = env.step(a)
        actions.append(a)
        lines.append(world_line(u))
        touched = touched or u.legs[0].ground_contact or u.legs[1].ground_contact or u.game_over
        if term or trunc:
            break
    f.write("E %s %s %d %d\n" % (env.spec.id, policy, seed, len(actions)))
    f.write("A " + "".join(map(str, actions)) + "\n")
    f.writelines(lines)


def main():
    env = gym.make("LunarLander-v3")
    with open(OUT, "w") as f:
        f.write("# gymnasium %s numpy %s: tools/gen_lunar_world_states.py\n" % (gym.__version__, np.__version__))
        for policy, seeds in [("random", [3000, 3001]), ("heuristic", [3002, 3003]), ("eps", [3004, 3005]), ("ground", [3006, 3007])]:
            for seed in seeds:
                episode(env, policy, seed, f)


if __name__ == "__main__":
    main()
