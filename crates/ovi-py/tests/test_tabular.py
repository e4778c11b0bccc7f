"""ovi.tabular: MDPs from numpy arrays, evaluation against a numpy backward induction."""

import numpy as np
import pytest

import ovi.tabular as tab


def random_mdp(rng, h=4, s=5, a=3):
    p = rng.random((h, s, a, s))
    p /= p.sum(axis=3, keepdims=True)
    r = rng.random((h, s, a))
    nu = rng.random(s)
    return nu / nu.sum(), p, r


def numpy_values(nu, p, r, pi=None):
    h, s, a, _ = p.shape
    v = np.zeros((h + 1, s))
    q = np.zeros((h, s, a))
    for t in reversed(range(h)):
        q[t] = r[t] + p[t] @ v[t + 1]
        v[t] = q[t].max(axis=1) if pi is None else (pi[t] * q[t]).sum(axis=1)
    return q, v


def test_values_match_numpy():
    rng = np.random.default_rng(0)
    nu, p, r = random_mdp(rng)
    m = tab.MDP(nu, p, r)
    assert m.shape == (4, 5, 3)
    pi = rng.random((4, 5, 3))
    pi /= pi.sum(axis=2, keepdims=True)
    q, v = m.evaluate(pi)
    q2, v2 = numpy_values(nu, p, r, pi)
    np.testing.assert_allclose(q, q2, rtol=1e-12)
    np.testing.assert_allclose(v, v2, rtol=1e-12)
    qs, vs = m.optimal()
    np.testing.assert_allclose(vs, numpy_values(nu, p, r)[1], rtol=1e-12)
    greedy = m.greedy_policy(qs)
    assert tab.evaluate(m, greedy) == pytest.approx(float(nu @ vs[0]))
    d = m.occupancy(pi)
    assert d.shape == (4, 5)
    np.testing.assert_allclose(d.sum(axis=1), 1.0)
    np.testing.assert_allclose(d[0], nu)


def test_bad_shapes_raise():
    rng = np.random.default_rng(1)
    nu, p, r = random_mdp(rng)
    with pytest.raises(ValueError):
        tab.MDP(nu, p[..., :2], r)
    with pytest.raises(ValueError):
        tab.MDP(nu, p, r[:, :, :2])
    with pytest.raises(ValueError):
        tab.MDP(nu[:2], p, r)
    with pytest.raises(ValueError):
        tab.MDP(nu, p * 2, r)  # rows do not sum to 1
    m = tab.MDP(nu, p, r)
    with pytest.raises(ValueError):
        m.evaluate(np.ones((4, 5, 2)) / 2)


@pytest.mark.parametrize("algo", ["bc", "dagger", "spoil", "ovi"])
def test_run_matches_ovi_tabular_run(ovi_bin, tmp_path, algo):
    import json
    import subprocess

    rng = np.random.default_rng(2)
    nu, p, r = random_mdp(rng, h=3, s=4, a=2)
    m = tab.MDP(nu, p, r)
    expert = m.greedy_policy(m.optimal()[0])
    q_class = np.stack([m.optimal()[0], rng.random((3, 4, 2))])
    f = tmp_path / "mdp.json"
    f.write_text(json.dumps({
        "horizon": 3, "n_states": 4, "n_actions": 2, "initial": nu.tolist(), "transitions": p.tolist(),
        "rewards": r.tolist(), "expert": expert.tolist(), "q_class": q_class.tolist(),
    }))
    cli = json.loads(subprocess.run(
        [ovi_bin, "tabular", "run", "--mdp", str(f), "--algo", algo, "--seed", "7", "--tau-e", "5"],
        check=True, capture_output=True, text=True,
    ).stdout)
    ours = m.run(algo, expert, seed=7, tau_e=5, q_class=q_class)
    assert ours["policy"].tolist() == cli["policy"]
    for k in ["j_expert", "j_out", "gap", "expert_queries", "env_steps"]:
        assert ours[k] == cli[k], k
    with pytest.raises(ValueError, match="unknown"):
        m.run("nope", expert)
    with pytest.raises(ValueError, match="tau_e"):
        m.run(algo, expert, tau_e=0)
