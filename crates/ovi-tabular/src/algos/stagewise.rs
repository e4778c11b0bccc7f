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
    /// Expert queries made (PAPER-MAP §1.5).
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
    let Game {
        k: k_iters,
        schedule,
        tie,
    } = game;
    // π^k is a function of a state's signature, so the game runs on one row per signature.
    let grouped = class.group_samples(h, samples);
    let samples = &grouped;
    let na = class.n_actions();
    let n = samples.states.len();
    // Running Σ_{j<k} Q^j_h at the sampled states only: the Q-step needs π^k there alone.
    let mut cum = vec![0.0; n * na];
    let mut pi = vec![0.0; n * na];
    let mut q = vec![0.0; na];
    let mut chosen = Vec::with_capacity(k_iters);
    let mut scratch = Scratch::default();
    for k in 1..=k_iters {
        let eta = schedule.eta(k, na);
        for i in 0..n {
            softmax_into(&cum[i * na..(i + 1) * na], eta, &mut pi[i * na..(i + 1) * na]);
        }
        let m = class.best_response_with(h, samples, &pi, tie, rng, &mut scratch);
        for (i, &s) in samples.states.iter().enumerate() {
            class.values_into(&m, h, s, &mut q);
            for (c, v) in cum[i * na..(i + 1) * na].iter_mut().zip(&q) {
                *c += v;
            }
        }
        chosen.push(m);
    }
    StageSoftmax { h, chosen, schedule }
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
        let stage = solve_stage(class, h, &samples, game, rng);
        stage.materialize_into(class, &mut policy);
        stages.push(stage);
    }
    Ok((policy, stages, env_steps))
}
