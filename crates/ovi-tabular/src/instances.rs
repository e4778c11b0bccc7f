//! The paper's concrete instances (fig:hardMDPenv, fig:extended_hard,
//! fig:reward-realizability-hard-family, app:hard-decoder-exbmdp, thm:suboptimalrelaxed) with
//! their value classes, plus random MDPs.
//!
//! Rewards use the paper's shifted convention: the centered rewards in `[−1, 0]` plus 1, so
//! every reward is in `[0, 1]`, returns are in `[0, H]` and `Q_max = H` (L3547).
//! The shift is action-independent, so policies, gaps and comparisons are unchanged. Actions
//! `0` and `1` are the paper's `a_1 ≡ "+"` and `a_2 ≡ "−"`.

use crate::class::{FiniteClass, LinearClass, ThetaSet, ValueClass};
use crate::error::{Result, TabularError};
use crate::mdp::{evaluate, FiniteMdp, MdpBuilder, Policy};
use crate::rng::SimRng;

/// An MDP with its expert and (where the paper gives one) its value class.
#[derive(Clone, Debug)]
pub struct Instance {
    pub name: String,
    pub mdp: FiniteMdp,
    pub expert: Policy,
    pub class: Option<ValueClass>,
}

/// `Q^E` of `expert` in `mdp`, flattened `[H][S][A]`.
pub fn expert_q(mdp: &FiniteMdp, expert: &Policy) -> Vec<f64> {
    evaluate(mdp, expert).q
}

/// Which parameter `Θ ∈ {θ_1, θ_2}`: under `Theta1` the good action at every `x_-` is `a_1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Theta {
    Theta1,
    Theta2,
}

impl Theta {
    /// The good action at `x_-`.
    pub fn good(self) -> usize {
        match self {
            Theta::Theta1 => 0,
            Theta::Theta2 => 1,
        }
    }
}

/// thm:lower (fig:hardMDPenv, L3549–L3603): `M_1` (`Theta1`) or `M_2` (`Theta2`).
/// States `0 = x_start`, `1 = x_-`, `2 = x_end`; `Q = {Q^E of M_1, Q^E of M_2}`.
pub fn lower_bound(theta: Theta) -> Instance {
    let inst = lower_bound_any_algo(0, 0.0, &[], theta).expect("X = 0 is a valid family member");
    Instance {
        name: format!("lower-bound-m{}", theta.good() + 1),
        ..inst
    }
}

/// The 2-dimensional linear class of thm:lower, `Q_θ = φᵀθ` with a fixed offset coordinate
/// carrying the reward shift: `φ(x_-, a_1) = [0,1,1]`, `φ(x_-, a_2) = [1,0,1]`, zero features
/// elsewhere except the offset (`H − h + 1`), θ in the box `[−1,0]² × {1}` (which contains
/// θ_1 = [−1,0,1] and θ_2 = [0,−1,1]).
pub fn lower_bound_linear_class() -> ValueClass {
    let (hz, ns, na, d) = (2, 3, 2, 3);
    let mut f = vec![0.0; hz * ns * na * d];
    for h in 0..hz {
        for s in 0..ns {
            for a in 0..na {
                let b = ((h * ns + s) * na + a) * d;
                f[b + 2] = (hz - h) as f64;
                if h == 1 && s == 1 {
                    f[b + 1 - a] = 1.0;
                }
            }
        }
    }
    ValueClass::Linear(
        LinearClass::new(
            hz,
            ns,
            na,
            d,
            f,
            ThetaSet::Box {
                lo: vec![-1.0, -1.0, 1.0],
                hi: vec![0.0, 0.0, 1.0],
            },
        )
        .expect("valid by construction"),
    )
}

/// thm:lower_any_algo (fig:extended_hard, L3712–L3773): copies `i = 0..=X`, states
/// `3i = x^i_start`, `3i+1 = x^i_-`, `3i+2 = x^i_end`; `ν0(x^0_start) = 1 − Xq`,
/// `ν0(x^i_start) = q = 8ε/X`. `modes[i−1]` is copy `i`'s mode (`0 = "+"`, `1 = "−"`): that
/// action goes straight to `x^i_end`, the other to `x^i_-`. Copy 0 is always mode "+".
/// The expert plays the mode at starts, the good action at `x_-`, action 0 at `x_end`.
pub fn lower_bound_any_algo(x: usize, epsilon: f64, modes: &[usize], theta: Theta) -> Result<Instance> {
    if x > 0 && !(epsilon > 0.0 && epsilon <= 0.125) {
        return Err(TabularError::param("epsilon", "must be in (0, 1/8]"));
    }
    if modes.len() != x || modes.iter().any(|&m| m > 1) {
        return Err(TabularError::param(
            "modes",
            format!("need {x} modes, each 0 or 1"),
        ));
    }
    let (mdp, expert) = lower_bound_mdp(x, epsilon, modes, theta)?;
    // Q^E depends on Θ only (the expert never reaches x_-, and both start actions are worth
    // the same), so the class is {Q^E under θ_1, Q^E under θ_2}, shared by all modes.
    let members = [Theta::Theta1, Theta::Theta2]
        .into_iter()
        .map(|t| {
            let (m, e) = lower_bound_mdp(x, epsilon, modes, t)?;
            Ok(expert_q(&m, &e))
        })
        .collect::<Result<Vec<_>>>()?;
    let (hz, ns, na) = (mdp.horizon(), mdp.n_states(), mdp.n_actions());
    let class = FiniteClass::new(hz, ns, na, members)?;
    Ok(Instance {
        name: format!("lower-bound-any-algo-x{x}"),
        mdp,
        expert,
        class: Some(ValueClass::Finite(class)),
    })
}

/// A uniformly random member of the thm:lower_any_algo family (modes and Θ).
pub fn lower_bound_any_algo_random(x: usize, epsilon: f64, rng: &mut SimRng) -> Result<Instance> {
    let modes: Vec<usize> = (0..x).map(|_| rng.below(2)).collect();
    let theta = if rng.bernoulli(0.5) {
        Theta::Theta1
    } else {
        Theta::Theta2
    };
    lower_bound_any_algo(x, epsilon, &modes, theta)
}

fn lower_bound_mdp(x: usize, epsilon: f64, modes: &[usize], theta: Theta) -> Result<(FiniteMdp, Policy)> {
    let q = if x > 0 { 8.0 * epsilon / x as f64 } else { 0.0 };
    let (hz, ns, na) = (2, 3 * (x + 1), 2);
    let mut b = MdpBuilder::new(hz, ns, na);
    let mode = |i: usize| if i == 0 { 0 } else { modes[i - 1] };
    for i in 0..=x {
        let (start, minus, end) = (3 * i, 3 * i + 1, 3 * i + 2);
        b.initial(start, if i == 0 { 1.0 - x as f64 * q } else { q });
        for s in [start, minus, end] {
            for a in 0..na {
                // Unspecified (stage, state, action): centered reward 0 (shifted 1), go to x_end.
                for h in 0..hz {
                    b.reward(h, s, a, 1.0).deterministic(h, s, a, end);
                }
            }
        }
        b.deterministic(0, start, 1 - mode(i), minus);
        b.reward(1, minus, 1 - theta.good(), 0.0);
    }
    let expert = Policy::deterministic(hz, ns, na, |h, s| match (h, s % 3) {
        (0, 0) => mode(s / 3),
        (1, 1) => theta.good(),
        _ => 0,
    });
    Ok((b.build()?, expert))
}

/// thm:reward-realizability-lb (fig:reward-realizability-hard-family, L3367–L3410): copies
/// `i = 0..=X` with states `3i = x^i_start`, `3i+1 = x^i_+`, `3i+2 = x^i_-`; `q = 4ε/X`;
/// `P_1(x^i_+ | x^i_start, a) = 1{a = b_i}` (`b_0 = 0`); `r_2(x^i_+, ·) = 1`, other rewards 0.
/// The expert plays `b_i` at starts and 0 at stage 2; `J^E = 1`, `Q_max = 1`. The class is
/// `{Q^{E,b'} : b' ∈ {0,1}^X}` (one member per instance, 2^X of them), built for `X ≤ 12`.
pub fn reward_realizability(x: usize, epsilon: f64, bits: &[usize]) -> Result<Instance> {
    if x == 0 || !(epsilon > 0.0 && epsilon <= 0.25) {
        return Err(TabularError::param("x/epsilon", "need X ≥ 1 and ε in (0, 1/4]"));
    }
    if bits.len() != x || bits.iter().any(|&b| b > 1) {
        return Err(TabularError::param("bits", format!("need {x} bits, each 0 or 1")));
    }
    let build = |bits: &[usize]| -> Result<(FiniteMdp, Policy)> {
        let q = 4.0 * epsilon / x as f64;
        let (hz, ns, na) = (2, 3 * (x + 1), 2);
        let bit = |i: usize| if i == 0 { 0 } else { bits[i - 1] };
        let mut b = MdpBuilder::new(hz, ns, na);
        for i in 0..=x {
            let (start, plus, minus) = (3 * i, 3 * i + 1, 3 * i + 2);
            b.initial(start, if i == 0 { 1.0 - x as f64 * q } else { q });
            for s in [start, plus, minus] {
                for a in 0..na {
                    b.deterministic(0, s, a, minus).deterministic(1, s, a, s);
                }
            }
            b.deterministic(0, start, bit(i), plus);
            for a in 0..na {
                b.reward(1, plus, a, 1.0);
            }
        }
        let expert = Policy::deterministic(
            hz,
            ns,
            na,
            |h, s| if h == 0 && s % 3 == 0 { bit(s / 3) } else { 0 },
        );
        Ok((b.build()?, expert))
    };
    let (mdp, expert) = build(bits)?;
    let class = if x <= 12 {
        let members = (0..1usize << x)
            .map(|code| {
                let bb: Vec<usize> = (0..x).map(|i| (code >> i) & 1).collect();
                let (m, e) = build(&bb)?;
                Ok(expert_q(&m, &e))
            })
            .collect::<Result<Vec<_>>>()?;
        Some(ValueClass::Finite(FiniteClass::new(
            2,
            mdp.n_states(),
            2,
            members,
        )?))
    } else {
        None
    };
    Ok(Instance {
        name: format!("reward-realizability-x{x}"),
        mdp,
        expert,
        class,
    })
}

/// A uniformly random balanced decoder `b : {0,1}^n → {0,1}` (`|b⁻¹(0)| = |b⁻¹(1)| = 2^{n−1}`).
pub fn random_balanced_decoder(n: usize, rng: &mut SimRng) -> Vec<usize> {
    let m = 1usize << n;
    let mut idx: Vec<usize> = (0..m).collect();
    for i in (1..m).rev() {
        idx.swap(i, rng.below(i + 1));
    }
    let mut b = vec![0; m];
    for &w in &idx[..m / 2] {
        b[w] = 1;
    }
    b
}

/// Exogenous Block MDP, hard-decoder family (app:hard-decoder-exbmdp, L2179–L2391).
/// Stage-1 observations are the `2^n` words `w` (state `w`), uniform under `ν0`, with latent
/// `s_1 = b(w)` and exogenous noise `ξ` = rank of `w` within `b⁻¹(s_1)` (the fixed bijection
/// `η^b_s` is "enumerate `b⁻¹(s)` in increasing order"). Stage-2 states are
/// `2^n + y·2^{n−1} + ξ` for `y ∈ {G_00, G_01, G_10, G_11, B}` (`y = 0..5`, `G_{s,p} = 2s + p`).
/// Actions `0, 1` (safe) go to `G_{s_1, a}`, action 2 to `B`; `r_2((y,ξ),a) = 1{y∈G}(1{a=0} +
/// ½·1{a=1})`. Expert: `b(w)` at stage 1, action 1 at stage 2 (`J^E = 1/2`, optimum 1). Class:
/// `Q^{α,β}` linear in `(α, β) ∈ [0,1]²`.
pub fn exbmdp(n: usize, decoder: &[usize]) -> Result<Instance> {
    if n == 0 || n > 16 {
        return Err(TabularError::param("n", "must be in 1..=16"));
    }
    let m = 1usize << n;
    if decoder.len() != m || decoder.iter().any(|&v| v > 1) || decoder.iter().sum::<usize>() != m / 2 {
        return Err(TabularError::param(
            "decoder",
            format!("must be {m} bits with exactly {} ones", m / 2),
        ));
    }
    let half = m / 2;
    let ns = m + 5 * half;
    let (hz, na) = (2, 3);
    let mut rank = vec![0usize; m];
    let mut seen = [0usize; 2];
    for w in 0..m {
        rank[w] = seen[decoder[w]];
        seen[decoder[w]] += 1;
    }
    let stage2 = |y: usize, xi: usize| m + y * half + xi;
    let mut b = MdpBuilder::new(hz, ns, na);
    for w in 0..m {
        b.initial(w, 1.0 / m as f64);
    }
    for s in 0..ns {
        for a in 0..na {
            b.deterministic(0, s, a, s).deterministic(1, s, a, s);
        }
    }
    for w in 0..m {
        let (s1, xi) = (decoder[w], rank[w]);
        b.deterministic(0, w, 0, stage2(2 * s1, xi));
        b.deterministic(0, w, 1, stage2(2 * s1 + 1, xi));
        b.deterministic(0, w, 2, stage2(4, xi));
    }
    let mut features = vec![0.0; hz * ns * na * 2];
    for s in 0..ns {
        for a in 0..2 {
            features[((s) * na + a) * 2] = 0.5;
        }
    }
    for y in 0..4 {
        for xi in 0..half {
            let s = stage2(y, xi);
            b.reward(1, s, 0, 1.0).reward(1, s, 1, 0.5);
            features[((ns + s) * na) * 2 + 1] = 1.0;
            features[((ns + s) * na + 1) * 2 + 1] = 0.5;
        }
    }
    let mdp = b.build()?;
    let expert = Policy::deterministic(hz, ns, na, |h, s| if h == 0 && s < m { decoder[s] } else { 1 });
    let class = LinearClass::new(
        hz,
        ns,
        na,
        2,
        features,
        ThetaSet::Box {
            lo: vec![0.0, 0.0],
            hi: vec![1.0, 1.0],
        },
    )?;
    Ok(Instance {
        name: format!("exbmdp-n{n}"),
        mdp,
        expert,
        class: Some(ValueClass::Linear(class)),
    })
}

/// ex:QfromPI / sec:Qisweaker1: the support-indicator class
/// `Q̃^π_h(x,a) = Q_max·1{a ∈ supp π_h(·|x)}` built from a finite policy class (duplicates,
/// i.e. policies with the same supports, collapse to one member).
pub fn support_class(policies: &[Policy], q_max: f64) -> Result<FiniteClass> {
    let first = policies
        .first()
        .ok_or_else(|| TabularError::param("policies", "need at least one policy"))?;
    let (hz, ns, na) = (first.horizon(), first.n_states(), first.n_actions());
    let mut members: Vec<Vec<f64>> = Vec::new();
    for (i, p) in policies.iter().enumerate() {
        if (p.horizon(), p.n_states(), p.n_actions()) != (hz, ns, na) {
            return Err(TabularError::param(
                "policies",
                format!("policy {i} has a different shape"),
            ));
        }
        let m: Vec<f64> = p
            .as_slice()
            .iter()
            .map(|&x| if x > 0.0 { q_max } else { 0.0 })
            .collect();
        if !members.contains(&m) {
            members.push(m);
        }
    }
    FiniteClass::new(hz, ns, na, members)
}

/// thm:suboptimalrelaxed (L2161–L2177): one absorbing state, actions `{a_1, a_2}`, horizon `H`;
/// in `M_i` `r(x, a_i) = 1` and the other action pays 0; the expert plays `a_i` w.p. 0.9.
/// `Q = {Q̃}` with `Q̃_h ≡ H` (relaxed-realizable, since the expert's support is all of `A`).
/// Every VI output is uniform: `J^out = 0.5H` against `J^E = 0.9H`.
pub fn suboptimal_expert(horizon: usize, good_action: usize) -> Result<Instance> {
    if horizon == 0 || good_action > 1 {
        return Err(TabularError::param(
            "horizon/good_action",
            "need H ≥ 1 and action 0 or 1",
        ));
    }
    crate::mdp::check_size(horizon, 1, 2)?;
    let mut b = MdpBuilder::new(horizon, 1, 2);
    b.initial(0, 1.0);
    for h in 0..horizon {
        for a in 0..2 {
            b.deterministic(h, 0, a, 0);
        }
        b.reward(h, 0, good_action, 1.0);
    }
    let mdp = b.build()?;
    let mut probs = vec![0.1; horizon * 2];
    for h in 0..horizon {
        probs[h * 2 + good_action] = 0.9;
    }
    let expert = Policy::new(horizon, 1, 2, probs)?;
    let class = FiniteClass::new(horizon, 1, 2, vec![vec![horizon as f64; horizon * 2]])?;
    Ok(Instance {
        name: format!("suboptimal-expert-h{horizon}"),
        mdp,
        expert,
        class: Some(ValueClass::Finite(class)),
    })
}

/// A point drawn uniformly from the probability simplex of dimension `n` (normalized
/// exponentials).
pub fn random_simplex(n: usize, rng: &mut SimRng) -> Vec<f64> {
    let e: Vec<f64> = (0..n).map(|_| -(1.0 - rng.uniform()).ln()).collect();
    let t: f64 = e.iter().sum();
    e.into_iter().map(|v| v / t).collect()
}

/// A random realizable contextual bandit (H = 1), MUWU's setting (Joshi et al. 2025): the
/// initial distribution uniform on the simplex over `n_contexts`; a binary true reward with
/// each answer correct w.p. 0.4 (at least one per context), hidden at a random position among
/// `class_size − 1` random binary rewards; the expert uniform over the correct answers
/// (optimal, `J^E = 1`). Returns the MDP (its reward the true one), the reward class and the
/// expert.
pub fn realizable_bandit(
    n_contexts: usize,
    n_actions: usize,
    class_size: usize,
    rng: &mut SimRng,
) -> Result<(FiniteMdp, FiniteClass, Policy)> {
    let (ns, na, m) = (n_contexts, n_actions, class_size);
    let bit = |rng: &mut SimRng, p: f64| if rng.bernoulli(p) { 1.0 } else { 0.0 };
    let mut rstar: Vec<f64> = (0..ns * na).map(|_| bit(rng, 0.4)).collect();
    for x in 0..ns {
        if rstar[x * na..(x + 1) * na].iter().all(|&v| v == 0.0) {
            rstar[x * na + rng.below(na)] = 1.0;
        }
    }
    let members = members_with_truth(&rstar, m, rng, |rng| {
        (0..ns * na).map(|_| bit(rng, 0.5)).collect()
    });
    let mut b = MdpBuilder::new(1, ns, na);
    for (s, p) in random_simplex(ns, rng).into_iter().enumerate() {
        b.initial(s, p);
    }
    for s in 0..ns {
        for a in 0..na {
            b.deterministic(0, s, a, s).reward(0, s, a, rstar[s * na + a]);
        }
    }
    let probs = rstar
        .chunks(na)
        .flat_map(|row| {
            let c: f64 = row.iter().sum();
            row.iter().map(move |v| v / c)
        })
        .collect();
    Ok((
        b.build()?,
        FiniteClass::new(1, ns, na, members)?,
        Policy::new(1, ns, na, probs)?,
    ))
}

/// The members of a realizable finite class: `size` tables, `truth` at a position drawn first
/// from `rng`, every other table drawn by `other` in order.
pub fn members_with_truth(
    truth: &[f64],
    size: usize,
    rng: &mut SimRng,
    mut other: impl FnMut(&mut SimRng) -> Vec<f64>,
) -> Vec<Vec<f64>> {
    let pos = rng.below(size);
    (0..size)
        .map(|i| if i == pos { truth.to_vec() } else { other(rng) })
        .collect()
}

/// A random MDP (rows uniform on the simplex), a random stochastic expert, and a finite class
/// of `class_size` tables containing `Q^E` (at a random position) plus random tables in
/// `[0, H]` — realizable by construction.
pub fn random(
    horizon: usize,
    n_states: usize,
    n_actions: usize,
    class_size: usize,
    rng: &mut SimRng,
) -> Result<Instance> {
    if horizon == 0 || n_states == 0 || n_actions < 2 || class_size == 0 {
        return Err(TabularError::param(
            "random",
            "need H ≥ 1, S ≥ 1, A ≥ 2, class size ≥ 1",
        ));
    }
    crate::mdp::check_size(horizon, n_states, n_actions)?;
    let class_entries = class_size.checked_mul(horizon * n_states * n_actions);
    if class_entries.is_none_or(|n| n > crate::mdp::MAX_TRANSITION_ENTRIES) {
        return Err(TabularError::TooLarge(format!(
            "a class of {class_size} tables [{horizon}][{n_states}][{n_actions}] is above the limit of {} entries",
            crate::mdp::MAX_TRANSITION_ENTRIES
        )));
    }
    let simplex = random_simplex;
    let mut b = MdpBuilder::new(horizon, n_states, n_actions);
    for (s, p) in simplex(n_states, rng).into_iter().enumerate() {
        b.initial(s, p);
    }
    for h in 0..horizon {
        for s in 0..n_states {
            for a in 0..n_actions {
                for (t, p) in simplex(n_states, rng).into_iter().enumerate() {
                    b.transition(h, s, a, t, p);
                }
                b.reward(h, s, a, rng.uniform());
            }
        }
    }
    let mdp = b.build()?;
    let probs: Vec<f64> = (0..horizon * n_states)
        .flat_map(|_| simplex(n_actions, rng))
        .collect();
    let expert = Policy::new(horizon, n_states, n_actions, probs)?;
    let qe = expert_q(&mdp, &expert);
    let members = members_with_truth(&qe, class_size, rng, |rng| {
        (0..qe.len()).map(|_| rng.uniform() * horizon as f64).collect()
    });
    let class = FiniteClass::new(horizon, n_states, n_actions, members)?;
    Ok(Instance {
        name: format!("random-h{horizon}-s{n_states}-a{n_actions}"),
        mdp,
        expert,
        class: Some(ValueClass::Finite(class)),
    })
}
