//! Tabular behaviour cloning (L1950; LogLossBC's tabular maximum-likelihood solution):
//! `π_h(a|x)` = empirical frequency of `a` among the expert's stage-`h` visits to `x`,
//! uniform at states the data never visits.

use super::spoil::check_demos;
use crate::error::Result;
use crate::mdp::{Policy, Trajectory};

/// Fits per-stage empirical action frequencies; unseen `(h, x)` get the uniform law.
pub fn behavior_cloning(
    demos: &[Trajectory],
    horizon: usize,
    n_states: usize,
    n_actions: usize,
) -> Result<Policy> {
    check_demos(demos, horizon, n_states, n_actions)?;
    let mut counts = vec![0.0; horizon * n_states * n_actions];
    for t in demos {
        for h in 0..horizon {
            counts[(h * n_states + t.states[h]) * n_actions + t.actions[h]] += 1.0;
        }
    }
    Ok(frequencies_to_policy(counts, horizon, n_states, n_actions))
}

/// Normalizes per-(h, x) counts; rows with no data become uniform.
pub(crate) fn frequencies_to_policy(
    mut counts: Vec<f64>,
    horizon: usize,
    n_states: usize,
    n_actions: usize,
) -> Policy {
    for row in counts.chunks_mut(n_actions) {
        let total: f64 = row.iter().sum();
        if total > 0.0 {
            row.iter_mut().for_each(|c| *c /= total);
        } else {
            row.iter_mut().for_each(|c| *c = 1.0 / n_actions as f64);
        }
    }
    Policy::new(horizon, n_states, n_actions, counts).expect("normalized counts form a policy")
}
