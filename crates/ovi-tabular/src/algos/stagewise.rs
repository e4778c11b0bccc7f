//! The engine shared by OVI, alg:arbitrary_nu, RAOVI and SPOIL: stage by stage, collect
//! labelled states, then run `K` rounds of (best-response Q-step, softmax policy step).

use crate::class::{Scratch, StageSamples, TieBreak, ValueClass};
use crate::error::{Result, TabularError};
use crate::mdp::Policy;
use crate::rng::SimRng;
use crate::softmax::{softmax_into, StageSoftmax, StepSchedule};

/// What a stagewise algorithm returns.
#[derive(Clone, Debug)]
pub struct StagewiseRun {
    /// `π_out` materialized at every state.
    pub policy: Policy,
    /// The same policy, as chosen Q's per stage (evaluable lazily at any state).
    pub stages: Vec<StageSoftmax>,
    /// Expert queries made (one per labelled sample: τ_E per stage, `H·τ_E` for OVI;
    /// alg:interactive_finite-H L657).
    pub expert_queries: u64,
    /// Environment transitions simulated.
    pub env_steps: u64,
}

/// The parameters of the per-stage game: `K` rounds, the policy player's step sizes, and the
/// Q player's tie-breaking rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Game {
    pub k: usize,
    pub schedule: StepSchedule,
    pub tie: TieBreak,
}

/// Runs the `K`-round softmax game at stage `h` on `samples` (line:test and line:pi-alg).
pub fn solve_stage(
    class: &ValueClass,
    h: usize,
    samples: &StageSamples,
    game: Game,
    rng: &mut SimRng,
) -> StageSoftmax {
    let sigs: Vec<Vec<u64>> = samples.states.iter().map(|&s| class.signature(h, s)).collect();
    solve_stage_on(
        class,
        h,
        samples,
        &SignatureIndex::new(sigs.into_iter()),
        game,
        rng,
    )
    .0
}

/// Distinct class signatures of a set of states, with a representative state for each.
pub(crate) struct SignatureIndex {
    of: std::collections::HashMap<Vec<u64>, usize>,
    representative: Vec<usize>,
}

impl SignatureIndex {
    fn new(sigs: impl Iterator<Item = Vec<u64>>) -> Self {
        let mut of = std::collections::HashMap::new();
        let mut representative = Vec::new();
        for (s, sig) in sigs.enumerate() {
            of.entry(sig).or_insert_with(|| {
                representative.push(s);
                representative.len() - 1
            });
        }
        SignatureIndex { of, representative }
    }
    /// All states of stage `h`: group `g` holds the states whose `Q_h` rows agree for every member.
    fn of_stage(class: &ValueClass, h: usize) -> (Self, Vec<usize>) {
        let sigs: Vec<Vec<u64>> = (0..class.n_states()).map(|s| class.signature(h, s)).collect();
        let idx = SignatureIndex::new(sigs.iter().cloned());
        let group = sigs.iter().map(|sig| idx.of[sig]).collect();
        (idx, group)
    }
}

/// The game at stage `h`, tracking `π^k` on every signature group of `groups` (whose
/// representatives are states of the stage, or the samples themselves). Returns the chosen
/// Q's and the per-group average `(1/K) Σ_k π^k` — the same numbers [`StageSoftmax::probs`]
/// computes lazily, evaluated once per group. `π^k` depends on a state only through its
/// signature, so grouping changes no result.
fn solve_stage_on(
    class: &ValueClass,
    h: usize,
    samples: &StageSamples,
    groups: &SignatureIndex,
    game: Game,
    rng: &mut SimRng,
) -> (StageSoftmax, Vec<f64>) {
    let Game {
        k: k_iters,
        schedule,
        tie,
    } = game;
    let na = class.n_actions();
    let ng = groups.representative.len();
    // Samples aggregated per group; `rows[j]` is the group of the j-th aggregated row.
    let mut rows: Vec<usize> = Vec::new();
    let mut grouped = StageSamples {
        n_actions: na,
        ..Default::default()
    };
    let mut row_of_group = vec![usize::MAX; ng];
    for (i, &s) in samples.states.iter().enumerate() {
        let g = groups.of[&class.signature(h, s)];
        if row_of_group[g] == usize::MAX {
            row_of_group[g] = rows.len();
            rows.push(g);
            grouped.states.push(groups.representative[g]);
            grouped.counts.extend(std::iter::repeat_n(0.0, na));
            grouped.totals.push(0.0);
        }
        let r = row_of_group[g];
        for a in 0..na {
            grouped.counts[r * na + a] += samples.counts[i * na + a];
        }
        grouped.totals[r] += samples.totals[i];
    }
    // Running Σ_{j<k} Q^j_h and π^k on every group; the Q-step reads the sampled rows.
    let mut cum = vec![0.0; ng * na];
    let mut pi = vec![0.0; ng * na];
    let mut acc = vec![0.0; ng * na];
    let mut pi_rows = vec![0.0; rows.len() * na];
    let mut q = vec![0.0; na];
    let mut chosen = Vec::with_capacity(k_iters);
    let mut scratch = Scratch::default();
    for k in 1..=k_iters {
        let eta = schedule.eta(k, na);
        for g in 0..ng {
            let (c, p) = (&cum[g * na..(g + 1) * na], &mut pi[g * na..(g + 1) * na]);
            softmax_into(c, eta, p);
            for (a, v) in acc[g * na..(g + 1) * na].iter_mut().zip(p.iter()) {
                *a += v;
            }
        }
        for (j, &g) in rows.iter().enumerate() {
            pi_rows[j * na..(j + 1) * na].copy_from_slice(&pi[g * na..(g + 1) * na]);
        }
        let m = class.best_response_with(h, &grouped, &pi_rows, tie, rng, &mut scratch);
        for g in 0..ng {
            class.values_into(&m, h, groups.representative[g], &mut q);
            for (c, v) in cum[g * na..(g + 1) * na].iter_mut().zip(&q) {
                *c += v;
            }
        }
        chosen.push(m);
    }
    if k_iters > 0 {
        acc.iter_mut().for_each(|a| *a /= k_iters as f64);
    }
    (StageSoftmax { h, chosen, schedule }, acc)
}

/// Validates the iteration count and sample size shared by every stagewise algorithm.
pub(crate) fn check_k_tau(k: usize, tau_e: usize) -> Result<()> {
    if k == 0 {
        return Err(TabularError::param("k", "must be at least 1"));
    }
    if tau_e == 0 {
        return Err(TabularError::param("tau_e", "must be at least 1"));
    }
    Ok(())
}

/// Runs all stages in order; `collect(h, π_out so far, rng)` returns the stage-`h` labelled
/// pairs and the env steps it used. Stage `h`'s data may depend on `π_out,1..h−1` (the design
/// point of L650), which is fixed by then.
pub(crate) fn run_stages(
    class: &ValueClass,
    horizon: usize,
    n_states: usize,
    game: Game,
    rng: &mut SimRng,
    mut collect: impl FnMut(usize, &Policy, &mut SimRng) -> Result<(Vec<(usize, usize)>, u64)>,
) -> Result<(Policy, Vec<StageSoftmax>, u64)> {
    let na = class.n_actions();
    let mut policy = Policy::uniform(horizon, n_states, na);
    let mut stages = Vec::with_capacity(horizon);
    let mut env_steps = 0;
    for h in 0..horizon {
        let (pairs, steps) = collect(h, &policy, rng)?;
        env_steps += steps;
        let samples = StageSamples::from_pairs(&pairs, na);
        let (groups, group_of_state) = SignatureIndex::of_stage(class, h);
        let (stage, avg) = solve_stage_on(class, h, &samples, &groups, game, rng);
        for (s, &g) in group_of_state.iter().enumerate() {
            policy.probs_mut(h, s).copy_from_slice(&avg[g * na..(g + 1) * na]);
        }
        stages.push(stage);
    }
    Ok((policy, stages, env_steps))
}
