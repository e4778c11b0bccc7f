//! Discounted, stationary tabular MDPs (sec:infinite_horizon, L4071–L4088): `x_0 ~ ν0`,
//! `Q^π_γ(x,a) = E[Σ_t γ^t r_t]`, normalized occupancy `d^π_γ = (1−γ) Σ_t γ^t P^π[x_t = ·]`
//! and normalized return `J^π_γ = (1−γ) E[Σ_t γ^t r_t]`. A stationary policy is a
//! [`Policy`] with horizon 1. Values are exact: one dense linear solve per policy.

use crate::error::{check_distribution, Result, TabularError};
use crate::mdp::{dot, Policy};
use crate::rng::SimRng;

#[derive(Clone, Debug, PartialEq)]
pub struct DiscountedMdp {
    n_states: usize,
    n_actions: usize,
    gamma: f64,
    initial: Vec<f64>,
    /// Dense `[S][A][S]`.
    transitions: Vec<f64>,
    /// `[S][A]`, in `[0, 1]`.
    rewards: Vec<f64>,
}

impl DiscountedMdp {
    pub fn new(
        n_states: usize,
        n_actions: usize,
        gamma: f64,
        initial: Vec<f64>,
        transitions: Vec<f64>,
        rewards: Vec<f64>,
    ) -> Result<Self> {
        if !(0.0..1.0).contains(&gamma) {
            return Err(TabularError::param("gamma", "must be in [0, 1)"));
        }
        if initial.len() != n_states
            || transitions.len() != n_states * n_actions * n_states
            || rewards.len() != n_states * n_actions
        {
            return Err(TabularError::Shape {
                field: "discounted mdp".into(),
                expected: format!("initial [{n_states}], transitions [{n_states}][{n_actions}][{n_states}], rewards [{n_states}][{n_actions}]"),
                found: format!("{}, {}, {}", initial.len(), transitions.len(), rewards.len()),
            });
        }
        check_distribution(&initial, "initial", String::new)?;
        for (r, row) in transitions.chunks(n_states).enumerate() {
            check_distribution(row, "transitions", || {
                format!("[{}][{}]", r / n_actions, r % n_actions)
            })?;
        }
        if let Some(i) = rewards.iter().position(|r| !r.is_finite()) {
            return Err(TabularError::NotFinite {
                field: "rewards".into(),
                index: format!("[{}][{}]", i / n_actions, i % n_actions),
            });
        }
        // Values reach max|r| / (1 − γ); keep them (and gaps, squares) finite.
        let r_max = rewards.iter().fold(0.0f64, |m, r| m.max(r.abs()));
        if !(r_max / (1.0 - gamma) <= crate::mdp::MAX_RETURN) {
            return Err(TabularError::OutOfRange {
                field: "rewards".into(),
                index: "[..][..]".into(),
                message: format!(
                    "max |r| / (1 − γ) = {:e} is above the limit of {:e} (larger values overflow to infinity)",
                    r_max / (1.0 - gamma),
                    crate::mdp::MAX_RETURN
                ),
            });
        }
        Ok(DiscountedMdp {
            n_states,
            n_actions,
            gamma,
            initial,
            transitions,
            rewards,
        })
    }
    pub fn n_states(&self) -> usize {
        self.n_states
    }
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    fn p(&self, s: usize, a: usize) -> &[f64] {
        let b = (s * self.n_actions + a) * self.n_states;
        &self.transitions[b..b + self.n_states]
    }
    fn r(&self, s: usize, a: usize) -> f64 {
        self.rewards[s * self.n_actions + a]
    }

    /// `P_π[s][s']` and `r_π[s]`.
    fn induced(&self, pi: &Policy) -> (Vec<f64>, Vec<f64>) {
        let n = self.n_states;
        let mut pp = vec![0.0; n * n];
        let mut rp = vec![0.0; n];
        for s in 0..n {
            let p = pi.probs(0, s);
            for a in 0..self.n_actions {
                rp[s] += p[a] * self.r(s, a);
                for (t, &pt) in self.p(s, a).iter().enumerate() {
                    pp[s * n + t] += p[a] * pt;
                }
            }
        }
        (pp, rp)
    }

    /// `Q^π_γ` flattened `[S][A]` (unnormalized, in `[0, 1/(1−γ)]` for rewards in `[0,1]`).
    pub fn q_values(&self, pi: &Policy) -> Vec<f64> {
        let n = self.n_states;
        let (pp, rp) = self.induced(pi);
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = f64::from(u8::from(i == j)) - self.gamma * pp[i * n + j];
            }
        }
        let v = solve(n, m, rp);
        let mut q = vec![0.0; n * self.n_actions];
        for s in 0..n {
            for a in 0..self.n_actions {
                q[s * self.n_actions + a] = self.r(s, a) + self.gamma * dot(self.p(s, a), &v);
            }
        }
        q
    }

    /// Normalized return `J^π_γ = (1−γ) Σ_x ν0(x) V^π_γ(x)`.
    pub fn normalized_return(&self, pi: &Policy) -> f64 {
        let q = self.q_values(pi);
        let na = self.n_actions;
        (1.0 - self.gamma)
            * (0..self.n_states)
                .map(|s| self.initial[s] * dot(pi.probs(0, s), &q[s * na..(s + 1) * na]))
                .sum::<f64>()
    }

    /// Normalized occupancy `d^π_γ(x) = (1−γ) [ν0ᵀ (I − γ P_π)^{-1}](x)`.
    pub fn occupancy(&self, pi: &Policy) -> Vec<f64> {
        let n = self.n_states;
        let (pp, _) = self.induced(pi);
        // Transposed system: (I − γ P_π)ᵀ y = ν0.
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = f64::from(u8::from(i == j)) - self.gamma * pp[j * n + i];
            }
        }
        solve(n, m, self.initial.clone())
            .into_iter()
            .map(|y| (1.0 - self.gamma) * y)
            .collect()
    }

    /// A draw from `d^π_γ` by a geometric roll-out (the paper's "geometric rollout", L4108): `T` with
    /// `P(T = t) = (1−γ)γ^t`, then `T` steps of `π` from `x_0 ~ ν0`. Returns `(x_T, T)`.
    pub fn sample_occupancy(&self, pi: &Policy, rng: &mut SimRng) -> (usize, u64) {
        let mut s = rng.categorical(&self.initial);
        let mut t = 0;
        while rng.uniform() < self.gamma {
            let a = pi.sample(0, s, rng);
            s = rng.categorical(self.p(s, a));
            t += 1;
        }
        (s, t)
    }
}

/// Solves `m x = b` by Gaussian elimination with partial pivoting (`m` is `n×n`, row-major,
/// and nonsingular here because `I − γP` is strictly diagonally dominant for `γ < 1`).
fn solve(n: usize, mut m: Vec<f64>, mut b: Vec<f64>) -> Vec<f64> {
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| m[i * n + c].abs().total_cmp(&m[j * n + c].abs()))
            .expect("non-empty range");
        if p != c {
            for j in 0..n {
                m.swap(c * n + j, p * n + j);
            }
            b.swap(c, p);
        }
        let d = m[c * n + c];
        for i in c + 1..n {
            let f = m[i * n + c] / d;
            if f != 0.0 {
                for j in c..n {
                    m[i * n + j] -= f * m[c * n + j];
                }
                b[i] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| m[i * n + j] * x[j]).sum();
        x[i] = (b[i] - s) / m[i * n + i];
    }
    x
}
