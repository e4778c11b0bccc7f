"""The built-in envs as gymnasium.Envs: registered, check_env-clean, the same episodes as
Gymnasium's own, and VecEnv's same-step autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ovi

GYM_IDS = ["CartPole-v1", "Acrobot-v1", "MountainCar-v0", "Pendulum-v1"]


@pytest.mark.parametrize("env_id", ovi.ENV_IDS)
def test_registered_and_check_env(env_id):
    env = gym.make(f"ovi/{env_id}")
    assert env.render_mode is None
    assert env.observation_space.dtype == np.float32
    check_env(env.unwrapped)


@pytest.mark.parametrize("env_id", GYM_IDS)
def test_spaces_match_gymnasium(env_id):
    ours, theirs = gym.make(f"ovi/{env_id}"), gym.make(env_id)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space


@pytest.mark.parametrize("env_id", GYM_IDS)
@pytest.mark.parametrize("seed", [0, 1, 42])
def test_same_episodes_as_gymnasium(env_id, seed):
    ours, theirs = gym.make(f"ovi/{env_id}"), gym.make(env_id)
    rng = np.random.default_rng(seed)
    theirs.action_space.seed(seed)
    for episode in range(2):
        s = seed if episode == 0 else None
        o1, _ = ours.reset(seed=s)
        o2, _ = theirs.reset(seed=s)
        assert o1.dtype == o2.dtype and o1.tobytes() == o2.tobytes()
        for t in range(1000):
            a = theirs.action_space.sample()
            o1, r1, te1, tr1, _ = ours.step(a)
            o2, r2, te2, tr2, _ = theirs.step(a)
            assert o1.tobytes() == o2.tobytes(), (episode, t)
            assert float(r1) == float(r2) and te1 == te2 and tr1 == tr2, (episode, t)
            if te1 or tr1:
                break
    del rng


def test_vec_env_same_step_autoreset():
    n = 4
    venv = ovi.VecEnv("CartPole-v1", n)
    singles = [ovi.OviEnv("CartPole-v1") for _ in range(n)]
    obs = venv.reset(seed=7)[0]
    for i, e in enumerate(singles):
        assert obs[i].tobytes() == e.reset(seed=7 + i)[0].tobytes()
    rng = np.random.default_rng(0)
    finished = 0
    for _ in range(300):
        acts = rng.integers(0, 2, size=n)
        obs, rew, term, trunc, info = venv.step(acts)
        assert obs.shape == (n, 4) and obs.dtype == np.float32
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(int(acts[i]))
            assert r == rew[i] and te == term[i] and tr == trunc[i]
            if te or tr:
                finished += 1
                assert info["_final_obs"][i]
                assert info["final_obs"][i].tobytes() == o.tobytes()
                o, _ = e.reset()
            assert obs[i].tobytes() == o.tobytes()
    assert finished > 0
    assert venv.single_action_space == gym.spaces.Discrete(2)


def test_discretized_pendulum_and_bad_arguments():
    env = ovi.OviEnv("Pendulum-v1", discretize=11)
    assert env.action_space == gym.spaces.Discrete(11)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(11)
    with pytest.raises(TypeError):
        env.step("left")
    with pytest.raises(ValueError, match="unknown environment id"):
        ovi.OviEnv("NoSuchEnv-v0")
    with pytest.raises(ValueError):
        ovi.OviEnv("CartPole-v1", render_mode="human")
    with pytest.raises(ValueError):
        ovi.VecEnv("CartPole-v1", 0)
    venv = ovi.VecEnv("CartPole-v1", 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError):
        venv.step([0, 1, 1])
    with pytest.raises(RuntimeError):
        e = ovi.OviEnv("CartPole-v1")
        e.step(0)  # before reset
