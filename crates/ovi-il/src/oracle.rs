//! The expert as the learners see it: a state → action-distribution oracle.

/// An expert policy over a discrete action space. Learners *sample* labels from
/// [`ExpertOracle::action_probs`] (the authors query SB3's `predict(deterministic=False)`)
/// and evaluate the expert with [`ExpertOracle::greedy_action`] (`deterministic=True`).
///
/// `Sync` so one expert can serve every run of a parallel sweep.
pub trait ExpertOracle: Sync {
    fn n_actions(&self) -> usize;
    /// The law labels are sampled from; writes `n_actions()` probabilities into `out`.
    fn action_probs(&self, obs: &[f32], out: &mut [f32]);
    /// The deterministic (argmax) action.
    fn greedy_action(&self, obs: &[f32]) -> usize;
    /// [`ExpertOracle::action_probs`] over `n` row-major observations.
    fn action_probs_batch(&self, obs: &[f32], n: usize, out: &mut [f32]) {
        let a = self.n_actions();
        if n == 0 {
            return;
        }
        let d = obs.len() / n;
        for (row, o) in obs.chunks_exact(d).zip(out.chunks_exact_mut(a)) {
            self.action_probs(row, o);
        }
    }
    /// [`ExpertOracle::greedy_action`] over `n` row-major observations.
    fn greedy_actions_batch(&self, obs: &[f32], n: usize, out: &mut [usize]) {
        if n == 0 {
            return;
        }
        let d = obs.len() / n;
        for (row, o) in obs.chunks_exact(d).zip(out.iter_mut()) {
            *o = self.greedy_action(row);
        }
    }
}

/// Inverse-CDF sample from a probability row at `u ∈ [0, 1)`; falls back to the last
/// action with mass when rounding leaves `u` past the total.
pub fn sample_probs(p: &[f32], u: f64) -> usize {
    let total: f64 = p.iter().map(|&x| x as f64).sum();
    let target = u * total;
    let mut acc = 0.0f64;
    for (k, &x) in p.iter().enumerate() {
        acc += x as f64;
        if target < acc {
            return k;
        }
    }
    p.iter().rposition(|&x| x > 0.0).unwrap_or(0)
}
