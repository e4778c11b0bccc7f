//! The performance-difference lemma (lem:performance-difference, L2896; its discounted form in
//! the proof of thm:Qfirst_infinite, L4130–L4133) holds exactly on random MDPs and policies.

use ovi_tabular::discounted::DiscountedMdp;
use ovi_tabular::instances::random;
use ovi_tabular::{evaluate, expected_return, occupancy, Policy, SimRng};
use proptest::prelude::*;

fn random_policy(h: usize, s: usize, a: usize, rng: &mut SimRng) -> Policy {
    let p = (0..h * s)
        .flat_map(|_| ovi_tabular::instances::random_simplex(a, rng))
        .collect();
    Policy::new(h, s, a, p).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn finite_horizon_pdl(seed in 0u64..1_000_000, h in 1usize..6, s in 1usize..7, a in 2usize..5) {
        let mut rng = SimRng::new(seed);
        let inst = random(h, s, a, 1, &mut rng).unwrap();
        let pi = random_policy(h, s, a, &mut rng);
        let qe = evaluate(&inst.mdp, &inst.expert);
        let d = occupancy(&inst.mdp, &pi);
        let mut rhs = 0.0;
        for hh in 0..h {
            for x in 0..s {
                let (pe, pp, q) = (inst.expert.probs(hh, x), pi.probs(hh, x), qe.q(hh, x));
                rhs += d[hh * s + x] * (0..a).map(|b| (pe[b] - pp[b]) * q[b]).sum::<f64>();
            }
        }
        let lhs = expected_return(&inst.mdp, &inst.expert) - expected_return(&inst.mdp, &pi);
        prop_assert!((lhs - rhs).abs() <= 1e-12, "lhs {lhs} rhs {rhs}");
    }

    #[test]
    fn discounted_pdl(seed in 0u64..1_000_000, s in 1usize..7, a in 2usize..5, g in 0.0f64..0.95) {
        let mut rng = SimRng::new(seed);
        let simplex = ovi_tabular::instances::random_simplex;
        let init = simplex(s, &mut rng);
        let trans: Vec<f64> = (0..s * a).flat_map(|_| simplex(s, &mut rng)).collect();
        let rew: Vec<f64> = (0..s * a).map(|_| rng.uniform()).collect();
        let mdp = DiscountedMdp::new(s, a, g, init, trans, rew).unwrap();
        let pe = random_policy(1, s, a, &mut rng);
        let pi = random_policy(1, s, a, &mut rng);
        let qe = mdp.q_values(&pe);
        let d = mdp.occupancy(&pi);
        let rhs: f64 = (0..s)
            .map(|x| d[x] * (0..a).map(|b| (pe.probs(0, x)[b] - pi.probs(0, x)[b]) * qe[x * a + b]).sum::<f64>())
            .sum();
        let lhs = mdp.normalized_return(&pe) - mdp.normalized_return(&pi);
        prop_assert!((lhs - rhs).abs() <= 1e-12, "lhs {lhs} rhs {rhs}");
        prop_assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn occupancy_matches_sampling() {
    let mut rng = SimRng::new(5);
    let inst = random(3, 4, 2, 1, &mut rng).unwrap();
    let d = occupancy(&inst.mdp, &inst.expert);
    let n = 200_000;
    let mut c = [0.0; 12];
    for _ in 0..n {
        let t = ovi_tabular::sample_trajectory(&inst.mdp, &inst.expert, &mut rng);
        for h in 0..3 {
            c[h * 4 + t.states[h]] += 1.0 / n as f64;
        }
    }
    for i in 0..12 {
        assert!((c[i] - d[i]).abs() < 0.005, "{i}: {} vs {}", c[i], d[i]);
    }
}
