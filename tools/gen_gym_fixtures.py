#!/usr/bin/env python3
"""Golden traces from the real Gymnasium for ovi-envs' classic-control environments.

Usage (inside a venv with `pip install "gymnasium==1.4.*"`):
    python tools/gen_gym_fixtures.py [OUT_DIR]   # default crates/ovi-envs/tests/fixtures

Writes one compact JSON file per environment (`classic_<id>.json`) plus
`vec_cartpole_same_step.json`. Observations are stored as the float32 bit patterns
(`obs.view(np.uint32)`) so the Rust side can compare first observations bit for bit.

The heuristic policies below are mirrored exactly in `crates/ovi-envs/tests/gym_parity.rs`
(they use float64 arithmetic on the float32 observations, so both sides agree bit for bit).
"""
import json
import math
import pathlib
import sys
import warnings

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

warnings.filterwarnings("ignore")

N_BINS = 11  # the paper's Pendulum discretization


# ---- heuristic policies (mirrored in Rust) -------------------------------------------
def cartpole_ctrl(o):
    return 1 if float(o[2]) + 0.5 * float(o[3]) > 0 else 0


def cartpole_stat(o):
    return 1 if float(o[2]) > 0 else 0


def acrobot_ctrl(o):
    return 2 if float(o[4]) + 0.5 * float(o[5]) > 0 else 0


def mountaincar_ctrl(o):
    return 2 if float(o[1]) >= 0 else 0


def pendulum_ctrl(o):
    c, s, thdot = float(o[0]), float(o[1]), float(o[2])
    th = math.atan2(s, c)
    if c > 0.85:
        u = -(8.0 * th + 2.0 * thdot)
    else:
        e = 0.5 * thdot * thdot - 15.0 * (1.0 - c)
        sg = 1.0 if thdot >= 0 else -1.0
        u = 2.0 * sg if e < 0 else -0.5 * sg
    return min(max(u, -2.0), 2.0)


def pendulum_disc_ctrl(o, n=N_BINS):
    u = pendulum_ctrl(o)
    return int(min(max(math.floor((u + 2.0) / (4.0 / (n - 1)) + 0.5), 0), n - 1))


LINSPACE = np.linspace(-2.0, 2.0, N_BINS)


def to_env_action(env_id, disc, a):
    """What our Rust env receives, as Gymnasium receives it."""
    if env_id == "Pendulum-v1":
        if disc:
            return np.array([LINSPACE[a]], dtype=np.float32)
        return np.array([a], dtype=np.float32)
    return int(a)


MASK64 = (1 << 64) - 1


def splitmix64(x):
    """One splitmix64 output for counter x (mirrored in Rust's parity sweep)."""
    z = (x + 0x9E3779B97F4A7C15) & MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def sweep_action(env_id, disc, n_actions, seed, t):
    x = splitmix64((seed << 20) ^ t)
    if env_id == "Pendulum-v1" and not disc:
        return float(np.float32((x >> 11) * 2.0**-53 * 5.0 - 2.5))
    return x % n_actions


def sweep(env_id, disc, seeds):
    """Many seeded episodes with splitmix64 actions; one compact summary row each:
    [seed, length, return, terminated, truncated, last obs bits...]."""
    env = gym.make(env_id)
    n = N_BINS if disc else int(getattr(env.action_space, "n", 0))
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        ret, t = 0.0, 0
        while True:
            a = sweep_action(env_id, disc, n, seed, t)
            obs, r, te, tr, _ = env.step(to_env_action(env_id, disc, a))
            ret += float(r)
            t += 1
            if te or tr:
                rows.append([seed, t, ret, int(te), int(tr)] + bits(obs))
                break
    return rows


def bits(obs):
    return [int(x) for x in np.asarray(obs, dtype=np.float32).view(np.uint32)]


def run_episode(env, env_id, disc, seed, policy, rng):
    """One episode; `seed=None` continues the generator (unseeded reset)."""
    obs, _ = env.reset(seed=seed)
    ep = {"seed": seed, "actions": [], "obs": [bits(obs)], "rewards": [], "terminated": [], "truncated": []}
    while True:
        if policy == "random":
            if env_id == "Pendulum-v1" and not disc:
                # float32 torques, deliberately beyond [-2, 2] to exercise clipping.
                a = float(np.float32(rng.uniform(-2.5, 2.5)))
            else:
                a = int(rng.integers(env.action_space.n if not disc else N_BINS))
        else:
            a = policy(obs)
        obs, r, te, tr, _ = env.step(to_env_action(env_id, disc, a))
        ep["actions"].append(a)
        ep["obs"].append(bits(obs))
        ep["rewards"].append(float(r))
        ep["terminated"].append(int(te))
        ep["truncated"].append(int(tr))
        if te or tr:
            return ep, float(sum(ep["rewards"]))


def returns(env_id, disc, policy, seeds):
    env = gym.make(env_id)
    out = []
    for s in seeds:
        _, ret = run_episode(env, env_id, disc, s, policy, None)
        out.append(ret)
    return out


def stats(rs):
    rs = np.asarray(rs, dtype=np.float64)
    return {"mean": float(rs.mean()), "se": float(rs.std(ddof=1) / math.sqrt(len(rs))), "n": len(rs)}


CASES = [
    # (env_id, discretize, controller name, controller fn, stat policy name, stat fn)
    ("CartPole-v1", None, "cartpole_ctrl", cartpole_ctrl, "cartpole_stat", cartpole_stat),
    ("Acrobot-v1", None, "acrobot_ctrl", acrobot_ctrl, "acrobot_ctrl", acrobot_ctrl),
    ("MountainCar-v0", None, "mountaincar_ctrl", mountaincar_ctrl, "mountaincar_ctrl", mountaincar_ctrl),
    ("Pendulum-v1", None, "pendulum_ctrl", pendulum_ctrl, "pendulum_ctrl", pendulum_ctrl),
    ("Pendulum-v1", N_BINS, "pendulum_disc_ctrl", pendulum_disc_ctrl, "pendulum_disc_ctrl", pendulum_disc_ctrl),
]

TRACE_SEEDS = [0, 1, 42, 2**40 + 3]
STAT_SEEDS = list(range(300))
SWEEP_SEEDS = list(range(1000, 1400))  # the Rust test uses the same seeds and a disjoint set


def main():
    out_dir = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else
                           pathlib.Path(__file__).resolve().parent.parent / "crates/ovi-envs/tests/fixtures")
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = {"gymnasium": gym.__version__, "numpy": np.__version__}
    for env_id, disc, cname, cfn, sname, sfn in CASES:
        env = gym.make(env_id)
        traces = []
        for seed in TRACE_SEEDS:
            for pname in ["random", cname]:
                rng = np.random.default_rng(seed + 7)
                policy = "random" if pname == "random" else cfn
                # A seeded episode, then two unseeded ones continuing the stream.
                eps = []
                for k, s in enumerate([seed, None, None]):
                    if k > 0 and seed != TRACE_SEEDS[0]:
                        break
                    ep, _ = run_episode(env, env_id, disc, s, policy, rng)
                    eps.append(ep)
                traces.append({"policy": pname, "episodes": eps})
        doc = {
            **meta,
            "env": env_id,
            "discretize": disc,
            "max_episode_steps": env.spec.max_episode_steps,
            "traces": traces,
            "sweep": sweep(env_id, disc, SWEEP_SEEDS),
            "stat": {"policy": sname, "seeds": [STAT_SEEDS[0], STAT_SEEDS[-1] + 1],
                     **stats(returns(env_id, disc, sfn, STAT_SEEDS))},
        }
        name = env_id + (f"_d{disc}" if disc else "")
        path = out_dir / f"classic_{name}.json"
        path.write_text(json.dumps(doc, separators=(",", ":")))
        n_steps = sum(len(e["actions"]) for t in traces for e in t["episodes"])
        ends = [("T" if e["terminated"][-1] else "") + ("t" if e["truncated"][-1] else "")
                for t in traces for e in t["episodes"]]
        sw = doc["sweep"]
        print(f"{path.name}: sweep {len(sw)} episodes ({sum(r[3] for r in sw)} terminated, {sum(r[1] for r in sw)} steps)")
        print(f"{path.name}: {n_steps} steps, ends {ends}, stat {doc['stat']['mean']:.3f} ± {doc['stat']['se']:.3f}")

    # Vector env: Gymnasium's SyncVectorEnv in SAME_STEP autoreset mode.
    num_envs, seed, T = 4, 123, 300
    venv = gym.make_vec("CartPole-v1", num_envs=num_envs, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})
    obs, _ = venv.reset(seed=seed)
    reset_obs = [bits(o) for o in obs]
    rng = np.random.default_rng(5)
    steps = []
    for _ in range(T):
        acts = rng.integers(2, size=num_envs)
        obs, r, te, tr, info = venv.step(acts)
        fin = [None] * num_envs
        if "final_obs" in info:
            for i in range(num_envs):
                if info["_final_obs"][i]:
                    fin[i] = bits(info["final_obs"][i])
        steps.append({"actions": [int(a) for a in acts], "obs": [bits(o) for o in obs],
                      "rewards": [float(x) for x in r], "terminated": [int(x) for x in te],
                      "truncated": [int(x) for x in tr], "final_obs": fin})
    doc = {**meta, "env": "CartPole-v1", "num_envs": num_envs, "seed": seed,
           "reset_obs": reset_obs, "steps": steps}
    (out_dir / "vec_cartpole_same_step.json").write_text(json.dumps(doc, separators=(",", ":")))
    print("vec_cartpole_same_step.json:", sum(sum(s["terminated"]) for s in steps), "terminations")


if __name__ == "__main__":
    main()
