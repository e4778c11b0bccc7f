//! Softmax iterates evaluated lazily from the list of chosen Q's (eq:updates-pi-first, L2974).
//!
//! The policy player's iterate at stage `h` is `π^k_h = softmax(η_k Σ_{j<k} Q^j_h)`; with a
//! constant `η` this is exactly OVI's mirror-descent step `π^{k+1} ∝ π^k exp(η Q^k)`, and with
//! `η_k = sqrt(log A / (k Q_max²))` it is the FTRL form of alg:arbitrary_nu / alg:adaptive.
//! The output is the per-stage average `π_out,h = (1/K) Σ_{k=1}^K π^k_h`. Because an iterate is
//! stored as the chosen members only, the policy is defined at every state, not just at the
//! sampled ones; [`StageSoftmax::probs`] evaluates it at any state in `O(K·A)`.

use crate::class::{Member, ValueClass};
use crate::mdp::Policy;

/// Step sizes `η_k` of the softmax player.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum StepSchedule {
    /// `η_k = η` for all `k`: mirror descent (OVI, alg:interactive_finite-H).
    Constant { eta: f64 },
    /// `η_k = sqrt(log A / (k Q_max²))`: anytime FTRL (lemma:FTRL; alg:arbitrary_nu, alg:adaptive).
    Ftrl { q_max: f64 },
}

impl StepSchedule {
    /// `η_k` for the 1-based iterate index `k`.
    #[inline]
    pub fn eta(&self, k: usize, n_actions: usize) -> f64 {
        match *self {
            StepSchedule::Constant { eta } => eta,
            StepSchedule::Ftrl { q_max } => ((n_actions as f64).ln() / (k as f64 * q_max * q_max)).sqrt(),
        }
    }
}

/// Numerically stable `out = softmax(scale · z)`. When `scale · z` overflows (a huge step
/// size), the result is the limit `scale → ∞`: uniform over the maximizers of `z` (of `−z`
/// for a negative scale), never NaN.
#[inline]
pub fn softmax_into(z: &[f64], scale: f64, out: &mut [f64]) {
    let m = z.iter().map(|&v| scale * v).fold(f64::NEG_INFINITY, f64::max);
    // A finite maximum means every `scale · v` is finite or −∞ (for finite `z`): the
    // usual path, unchanged. Otherwise (±∞, or NaN from ∞·0, which `max` skips) the limit.
    if !m.is_finite() {
        return softmax_limit(z, scale, out);
    }
    let mut sum = 0.0;
    for (o, &v) in out.iter_mut().zip(z) {
        let d = scale * v - m;
        // exp(0) is exactly 1: skipping the call at the maximum changes no bit and saves
        // one of two `exp` calls per row for two actions (the hard instances' case).
        *o = if d == 0.0 { 1.0 } else { d.exp() };
        sum += *o;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
}

/// [`softmax_into`]'s limit for an overflowing `scale · z`: uniform over the entries
/// maximizing `sign(scale) · z` (all entries when `scale` is 0 or NaN).
#[cold]
fn softmax_limit(z: &[f64], scale: f64, out: &mut [f64]) {
    let sign = if scale > 0.0 {
        1.0
    } else if scale < 0.0 {
        -1.0
    } else {
        0.0
    };
    let best = z.iter().map(|&v| sign * v).fold(f64::NEG_INFINITY, f64::max);
    let mut n = 0usize;
    for (o, &v) in out.iter_mut().zip(z) {
        *o = if sign * v == best { 1.0 } else { 0.0 };
        n += (*o == 1.0) as usize;
    }
    if n == 0 {
        out.iter_mut().for_each(|o| *o = 1.0);
        n = out.len();
    }
    for o in out.iter_mut() {
        *o /= n as f64;
    }
}

/// The stage-`h` output of a softmax player: the chosen `Q^1..Q^K` and the schedule.
#[derive(Clone, Debug, PartialEq)]
pub struct StageSoftmax {
    pub h: usize,
    pub chosen: Vec<Member>,
    pub schedule: StepSchedule,
}

impl StageSoftmax {
    /// Number of iterates `K` averaged in the output.
    pub fn k(&self) -> usize {
        self.chosen.len()
    }

    /// `π^k_h(·|s)` for the 1-based iterate `k ≤ K + 1`.
    pub fn iterate(&self, class: &ValueClass, k: usize, s: usize) -> Vec<f64> {
        let na = class.n_actions();
        let mut cum = vec![0.0; na];
        let mut q = vec![0.0; na];
        for m in &self.chosen[..k - 1] {
            class.values_into(m, self.h, s, &mut q);
            for (c, v) in cum.iter_mut().zip(&q) {
                *c += v;
            }
        }
        let mut out = vec![0.0; na];
        softmax_into(&cum, self.schedule.eta(k, na), &mut out);
        out
    }

    /// `π_out,h(·|s) = (1/K) Σ_{k=1}^K π^k_h(·|s)`, evaluated lazily.
    pub fn probs(&self, class: &ValueClass, s: usize) -> Vec<f64> {
        let na = class.n_actions();
        let mut cum = vec![0.0; na];
        let mut q = vec![0.0; na];
        let mut pk = vec![0.0; na];
        let mut acc = vec![0.0; na];
        let kk = self.chosen.len();
        if kk == 0 {
            return vec![1.0 / na as f64; na];
        }
        for (k, m) in self.chosen.iter().enumerate() {
            softmax_into(&cum, self.schedule.eta(k + 1, na), &mut pk);
            for (a, p) in acc.iter_mut().zip(&pk) {
                *a += p;
            }
            class.values_into(m, self.h, s, &mut q);
            for (c, v) in cum.iter_mut().zip(&q) {
                *c += v;
            }
        }
        acc.iter_mut().for_each(|a| *a /= kk as f64);
        acc
    }

    /// Writes `π_out,h` at every state into stage `h` of `policy`, evaluating once per
    /// distinct class signature (states with equal Q-values under every member share `π`).
    pub fn materialize_into(&self, class: &ValueClass, policy: &mut Policy) {
        let mut cache: std::collections::HashMap<Vec<u64>, Vec<f64>> = std::collections::HashMap::new();
        for s in 0..policy.n_states() {
            let p = cache
                .entry(class.signature(self.h, s))
                .or_insert_with(|| self.probs(class, s));
            policy.probs_mut(self.h, s).copy_from_slice(p);
        }
    }
}
