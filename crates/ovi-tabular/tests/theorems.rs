//! The algorithms at their theorems' parameter settings, on random MDPs with a realizable
//! finite class and an optimal deterministic expert (so the uniform policy's gap exceeds ε
//! and the checks can fail).
//!
//! The theorems' `τ_E` bounds are astronomically loose (OVI at ε = 0.25, H = 2: ≈ 10⁹ samples
//! per stage), so every check below uses the theorem's `K` and `η` with a far smaller `τ_E`:
//! a stronger claim than the theorem's, and one that still must hold on average.

use ovi_tabular::algos::arbitrary_nu::{ovi_arbitrary_nu, ArbitraryNuParams, Sampling};
use ovi_tabular::algos::ovi::{ovi, OviParams};
use ovi_tabular::algos::q_ovi::{q_ovi, QOviParams};
use ovi_tabular::algos::q_ovi_discounted::{q_ovi_discounted, QOviDiscountedParams};
use ovi_tabular::algos::raovi::{raovi, RaoviParams};
use ovi_tabular::algos::TheoremInputs;
use ovi_tabular::discounted::DiscountedMdp;
use ovi_tabular::instances::{expert_q, members_with_truth, random, Instance};
use ovi_tabular::{expected_return, optimal_values, CountingExpert, FiniteClass, Policy, SimRng, ValueClass};

const H: usize = 2;
const S: usize = 4;
const A: usize = 2;
const N: usize = 4;

/// A random MDP whose expert is optimal and deterministic, with Q^E hidden among random tables.
fn optimal_instance(seed: u64) -> Instance {
    let mut rng = SimRng::new(seed);
    let base = random(H, S, A, 1, &mut rng).unwrap();
    let v = optimal_values(&base.mdp);
    let expert = Policy::deterministic(H, S, A, |h, s| {
        let q = v.q(h, s);
        (0..A).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap()
    });
    let qe = expert_q(&base.mdp, &expert);
    let members = members_with_truth(&qe, N, &mut rng, |rng| {
        (0..qe.len()).map(|_| rng.uniform() * H as f64).collect()
    });
    Instance {
        class: Some(ValueClass::Finite(FiniteClass::new(H, S, A, members).unwrap())),
        expert,
        ..base
    }
}

fn inputs(eps: f64) -> TheoremInputs {
    TheoremInputs {
        epsilon: eps,
        delta: 0.1,
        horizon: H,
        q_max: H as f64,
        n_actions: A,
        log_class_size: (N as f64).ln(),
    }
}

fn gap(inst: &Instance, pi: &Policy) -> f64 {
    expected_return(&inst.mdp, &inst.expert) - expected_return(&inst.mdp, pi)
}

const SEEDS: u64 = 6;

#[test]
fn ovi_reaches_epsilon() {
    let eps = 0.25;
    let mut cfg = OviParams::theorem(&inputs(eps)).unwrap();
    assert_eq!(
        cfg.k,
        (36.0 * 4.0 * 4.0 * 2f64.ln() / (eps * eps)).ceil() as usize
    );
    assert!(cfg.tau_e > 100_000_000, "the theorem's τ_E is {}", cfg.tau_e);
    cfg.tau_e = 300;
    let (mut total, mut uniform) = (0.0, 0.0);
    for seed in 0..SEEDS {
        let inst = optimal_instance(seed);
        let mut ex = CountingExpert::new(inst.expert.clone());
        let run = ovi(
            &inst.mdp,
            &mut ex,
            inst.class.as_ref().unwrap(),
            &cfg,
            &mut SimRng::new(100 + seed),
        )
        .unwrap();
        assert_eq!(run.expert_queries, (H * cfg.tau_e) as u64);
        total += gap(&inst, &run.policy) / SEEDS as f64;
        uniform += gap(&inst, &Policy::uniform(H, S, A)) / SEEDS as f64;
    }
    assert!(
        uniform > eps,
        "uniform gap {uniform} must exceed ε for the check to bite"
    );
    assert!(total <= eps, "OVI mean gap {total} > ε = {eps}");
}

#[test]
fn q_ovi_reaches_epsilon() {
    let eps = 0.5;
    let cfg = QOviParams::theorem(&inputs(eps)).unwrap();
    assert!(cfg.k > 10_000);
    let (mut total, mut uniform) = (0.0, 0.0);
    for seed in 0..SEEDS {
        let inst = optimal_instance(seed);
        let ValueClass::Finite(class) = inst.class.as_ref().unwrap() else {
            unreachable!()
        };
        let mut ex = CountingExpert::new(inst.expert.clone());
        let run = q_ovi(&inst.mdp, &mut ex, class, &cfg, &mut SimRng::new(200 + seed)).unwrap();
        assert_eq!(run.expert_queries, (H * cfg.k) as u64);
        total += gap(&inst, &run.policy) / SEEDS as f64;
        uniform += gap(&inst, &Policy::uniform(H, S, A)) / SEEDS as f64;
    }
    assert!(uniform > eps / 2.0, "uniform gap {uniform}");
    assert!(total <= eps, "Q-OVI mean gap {total} > ε = {eps}");
}

#[test]
fn arbitrary_nu_and_raovi_reach_epsilon() {
    let eps = 0.25;
    let mut cfg = ArbitraryNuParams::theorem(&inputs(eps), Sampling::OnPolicy).unwrap();
    cfg.tau_e = 300;
    let mut rcfg = RaoviParams::theorem(&inputs(eps)).unwrap();
    assert!((rcfg.alpha - (1.0 - eps / (2.0 * H as f64 * H as f64))).abs() < 1e-15);
    rcfg.tau_e = 300;
    rcfg.k = cfg.k;
    let (mut g_nu, mut g_ra) = (0.0, 0.0);
    for seed in 0..SEEDS {
        let inst = optimal_instance(seed);
        let class = inst.class.as_ref().unwrap();
        let mut ex = CountingExpert::new(inst.expert.clone());
        let run = ovi_arbitrary_nu(&inst.mdp, &mut ex, class, &cfg, &mut SimRng::new(300 + seed)).unwrap();
        g_nu += gap(&inst, &run.policy) / SEEDS as f64;
        let mut ex = CountingExpert::new(inst.expert.clone());
        let run = raovi(&inst.mdp, &mut ex, class, &rcfg, &mut SimRng::new(400 + seed)).unwrap();
        // ≤ h queries per stage-h sample (1-based h): at most τ_E·H(H+1)/2 in all.
        assert!(run.expert_queries <= (rcfg.tau_e * H * (H + 1) / 2) as u64);
        assert!(run.expert_queries >= (rcfg.tau_e * H) as u64);
        g_ra += gap(&inst, &run.policy) / SEEDS as f64;
    }
    assert!(g_nu <= eps, "alg:arbitrary_nu mean gap {g_nu}");
    assert!(g_ra <= eps, "RAOVI mean gap {g_ra}");
}

#[test]
fn discounted_q_ovi_reaches_epsilon() {
    let (s, a, gamma, eps) = (5usize, 3usize, 0.6, 0.15);
    let mut rng = SimRng::new(77);
    let simplex = ovi_tabular::instances::random_simplex;
    let mut total = 0.0;
    for _ in 0..SEEDS {
        let init = simplex(s, &mut rng);
        let trans: Vec<f64> = (0..s * a).flat_map(|_| simplex(s, &mut rng)).collect();
        let rew: Vec<f64> = (0..s * a).map(|_| rng.uniform()).collect();
        let mdp = DiscountedMdp::new(s, a, gamma, init, trans, rew).unwrap();
        // Expert: greedy w.r.t. Q* found by policy iteration on exact evaluations.
        let mut pi = Policy::uniform(1, s, a);
        for _ in 0..50 {
            let q = mdp.q_values(&pi);
            pi = Policy::deterministic(1, s, a, |_, x| {
                (0..a)
                    .max_by(|&i, &j| q[x * a + i].total_cmp(&q[x * a + j]))
                    .unwrap()
            });
        }
        let qe = mdp.q_values(&pi);
        let class: Vec<Vec<f64>> = (0..4)
            .map(|i| {
                if i == 2 {
                    qe.clone()
                } else {
                    (0..s * a).map(|_| rng.uniform() / (1.0 - gamma)).collect()
                }
            })
            .collect();
        let cfg = QOviDiscountedParams::theorem(eps, gamma, class.len()).unwrap();
        let mut ex = CountingExpert::new(pi.clone());
        let run = q_ovi_discounted(&mdp, &mut ex, &class, &cfg, &mut rng).unwrap();
        assert_eq!(run.expert_queries, cfg.k as u64);
        total += (mdp.normalized_return(&pi) - run.expected_return) / SEEDS as f64;
    }
    assert!(
        total <= eps,
        "discounted Q-OVI mean normalized gap {total} > ε = {eps}"
    );
}
