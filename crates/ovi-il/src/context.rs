//! What every run on one (environment, expert) shares: the measured expert (τ_E, R_E) and the
//! offline expert dataset, built once per sweep and read by all its runs; plus the seeding
//! and evaluation helpers the algorithms use.

use crate::config::{env_defaults_for, CommonConfig, EnvDefaults, OfflineSeed};
use crate::data::Dataset;
use crate::oracle::{sample_probs, ExpertOracle};
use crate::IlError;
use ovi_envs::{make_with, Action, Env};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

type Result<T> = std::result::Result<T, IlError>;

/// Episodes of the greedy expert whose mean length is the expert's episode length
/// (authors' `measure_mean_traj_len`: 200 episodes after `reset(seed=0)`).
const EXPERT_LENGTH_EPISODES: usize = 200;
/// Episodes of the greedy expert whose mean return is R_E (the authors evaluate 10).
const EXPERT_RETURN_EPISODES: usize = 10;

/// Makes a fresh environment for one use (measuring the expert, collecting, evaluating). Every
/// use starts with `reset(Some(seed))`, so a factory may also hand back the same underlying
/// environment each time, as long as it is not used by two runs at once.
pub type EnvFactory = Arc<dyn Fn() -> Result<Box<dyn Env>> + Send + Sync>;

/// Called from the roll-out and training loops; an `Err` stops the run with that error
/// (Python's Ctrl-C). The CLI and sweeps set none.
pub type Interrupt = Arc<dyn Fn() -> Result<()> + Send + Sync>;

/// The protocol facts of one environment that a run needs besides the env itself: the
/// paper's envs take them from [`env_defaults`] ([`EnvDefaults::protocol`]), other envs
/// state them ([`Protocol::custom`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Protocol {
    /// The env's name in records.
    pub id: String,
    /// Subsampling frequency f (overridden by `common.subsample`).
    pub subsample: usize,
    /// Zero point of the normalized return; `None`: runs report `normalized` as NaN.
    pub r_bad: Option<f64>,
    /// N_max: the offline dataset holds τ_E(N_max) steps; budgets N ≤ N_max.
    pub n_max: usize,
    /// Default SPOIL iterations, BC steps and DAgger steps per round.
    pub spoil_iterations: usize,
    pub bc_steps: usize,
    pub dagger_steps: usize,
}

impl Protocol {
    /// A protocol for an env outside the paper: f = 1, no R_bad, N_max = `n_max`, and the
    /// authors' defaults for the other envs (SPOIL 100 iterations, BC 100 steps, DAgger 10
    /// steps per round).
    pub fn custom(id: &str, n_max: usize) -> Protocol {
        Protocol {
            id: id.to_string(),
            subsample: 1,
            r_bad: None,
            n_max,
            spoil_iterations: 100,
            bc_steps: 100,
            dagger_steps: 10,
        }
    }
}

impl EnvDefaults {
    /// The paper's protocol for this env, with N_max = max(`n_max`, the paper's).
    pub fn protocol(&self, n_max: Option<usize>) -> Protocol {
        Protocol {
            id: self.id.to_string(),
            subsample: self.subsample,
            r_bad: Some(self.r_bad),
            n_max: n_max.unwrap_or(0).max(self.n_max()),
            spoil_iterations: self.spoil_iterations,
            bc_steps: self.bc_steps,
            dagger_steps: self.dagger_steps,
        }
    }
}

/// Everything fixed per (environment, expert): measured expert statistics and the offline
/// expert dataset, built once and shared (read-only) by every run of a sweep.
#[derive(Clone)]
pub struct EnvContext {
    pub protocol: Protocol,
    /// Makes the env of each use (see [`EnvFactory`]).
    pub factory: EnvFactory,
    /// Checked from the roll-out and training loops (see [`Interrupt`]).
    pub interrupt: Option<Interrupt>,
    pub obs_dim: usize,
    pub n_actions: usize,
    /// Subsampling frequency f in use.
    pub subsample: usize,
    /// Mean length of 200 deterministic expert episodes from seed 0 (authors'
    /// `measure_mean_traj_len`); τ_E = ⌊N × this⌋.
    pub mean_expert_len: f64,
    /// R_E: mean return of the deterministic expert over 10 episodes from seed 0.
    pub expert_return: f64,
    /// N_max of the offline dataset (prefixes serve smaller N).
    pub n_max: usize,
    /// The offline expert dataset: τ_E(N_max) env steps of the stochastic expert from the
    /// draw's seed, every f-th state of each episode labelled with the action the expert
    /// took. With per-seed draws it is seed 0's draw (the others are collected on first use,
    /// see [`OfflineDraw::PerSeed`]).
    pub offline: Dataset,
    /// Which offline dataset each learner seed trains on.
    pub draw: OfflineDraw,
}

/// Where a run's offline dataset comes from.
#[derive(Clone, Debug)]
pub enum OfflineDraw {
    /// `offline` for every learner seed: collected with this seed (`common.offline_seed = k`).
    Shared(u64),
    /// `offline` for every learner seed: given by the caller (a file, Python arrays).
    Given,
    /// Learner seed s trains on the draw collected with seed s, of `steps` env steps.
    /// Collection is a pure function of s, so the cache only saves time.
    PerSeed {
        steps: usize,
        cache: Arc<Mutex<HashMap<u64, Arc<Dataset>>>>,
    },
}

impl OfflineDraw {
    /// How records name the draw: `per-seed`, `seed k`, or `given`.
    pub fn label(&self) -> String {
        match self {
            OfflineDraw::Shared(k) => format!("seed {k}"),
            OfflineDraw::Given => "given".into(),
            OfflineDraw::PerSeed { .. } => "per-seed".into(),
        }
    }
}

/// What one run with budget N may use (the authors' accounting).
pub(crate) struct Budget {
    /// N rounds of the interactive algorithms.
    pub rounds: usize,
    /// ⌊τ_E/N⌋ env steps per round.
    pub per_round: usize,
    /// Rows an interactive run's aggregate may reach (network buffers are sized for it).
    pub interactive_rows: usize,
}

/// Splitmix64: derives independent streams (network inits, sampling) from one run seed.
pub fn mix_seed(seed: u64, tag: u64) -> u64 {
    let mut z = seed ^ tag.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform draw in [0, 1) with 53 random bits.
pub(crate) fn u01(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// Python's `round()` (half to even), which the authors use for the offline prefix length.
fn round_half_even(x: f64) -> usize {
    let r = x.round();
    let v = if (x - x.trunc()).abs() == 0.5 && (r as i64) % 2 != 0 {
        r - x.signum()
    } else {
        r
    };
    v.max(0.0) as usize
}

/// The factory of a registered env (`make_with(id, discretize)`).
pub fn registry_factory(id: &str, discretize: Option<usize>) -> EnvFactory {
    let id = id.to_string();
    Arc::new(move || Ok(make_with(&id, discretize)?))
}

/// One expert label: an action sampled from the expert's distribution at `obs`.
pub(crate) fn sample_expert(
    expert: &dyn ExpertOracle,
    obs: &[f32],
    probs: &mut [f32],
    rng: &mut ChaCha8Rng,
) -> usize {
    expert.action_probs(obs, probs);
    sample_probs(probs, u01(rng))
}

/// Runs `episodes` episodes after one `reset(seed)`, as the authors' evaluation does
/// (`env.reset(seed=seed)`, then `env.reset()` per episode); returns each episode's return.
pub fn evaluate(
    d: &EnvDefaults,
    seed: u64,
    episodes: usize,
    act: impl FnMut(&[f32]) -> Result<usize>,
) -> Result<Vec<f64>> {
    let mut env = make_with(d.id, d.discretize)?;
    evaluate_env(env.as_mut(), seed, episodes, act)
}

/// [`evaluate`] on a given env.
pub fn evaluate_env(
    env: &mut dyn Env,
    seed: u64,
    episodes: usize,
    mut act: impl FnMut(&[f32]) -> Result<usize>,
) -> Result<Vec<f64>> {
    env.reset(Some(seed));
    let mut returns = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let mut obs = env.reset(None);
        let mut ret = 0.0;
        loop {
            let a = act(&obs)?;
            let o = env.step_into(&Action::Discrete(a), &mut obs)?;
            ret += o.reward;
            if o.terminated || o.truncated {
                break;
            }
        }
        returns.push(ret);
    }
    Ok(returns)
}

impl EnvContext {
    /// Measures the expert and collects the offline dataset. `n_max` overrides the env
    /// default (it is raised to at least the paper's N_max); of `common`, `subsample`,
    /// `offline_trajectories` and `offline_seed` shape the collection (the rest is unused here).
    pub fn build(
        env_id: &str,
        expert: &dyn ExpertOracle,
        n_max: Option<usize>,
        common: &CommonConfig,
    ) -> Result<EnvContext> {
        if common.offline_dataset.is_some() {
            return Err(IlError::Invalid(
                "common.offline_dataset: EnvContext::build reads no files; load the dataset (ovi_lab::dataset) and pass it to EnvContext::build_with".into(),
            ));
        }
        let defaults = env_defaults_for(env_id, common.protocol).ok_or_else(|| {
            IlError::Invalid(format!(
                "env {env_id:?}: no paper protocol (known: {})",
                crate::PAPER_ENVS.join(", ")
            ))
        })?;
        let factory = registry_factory(defaults.id, defaults.discretize);
        EnvContext::build_with(defaults.protocol(n_max), factory, expert, common, None, None)
    }

    /// [`EnvContext::build`] over any env: `factory` makes it, `protocol` states the facts
    /// `env_defaults` gives the paper's envs (its `n_max` is used as is). `offline`, when
    /// given, is the offline expert dataset (not collected; budget N uses its first
    /// round(len·N/N_max) rows). `interrupt` is checked from every loop.
    pub fn build_with(
        protocol: Protocol,
        factory: EnvFactory,
        expert: &dyn ExpertOracle,
        common: &CommonConfig,
        offline: Option<Dataset>,
        interrupt: Option<Interrupt>,
    ) -> Result<EnvContext> {
        let env_id = protocol.id.clone();
        let mut env = factory()?;
        let obs_dim = env.observation_space().dim();
        let n_actions = match env.action_space() {
            ovi_envs::Space::Discrete(n) => n,
            s => {
                return Err(IlError::Invalid(format!(
                    "env {env_id}: action space {s:?} is not discrete"
                )))
            }
        };
        if expert.n_actions() != n_actions {
            return Err(IlError::Invalid(format!(
                "expert has {} actions, env {env_id} has {n_actions}",
                expert.n_actions()
            )));
        }
        let subsample = common.subsample.unwrap_or(protocol.subsample);
        if subsample == 0 {
            return Err(IlError::Invalid("subsample: must be ≥ 1".into()));
        }
        if common.offline_trajectories == Some(0) {
            return Err(IlError::Invalid("offline_trajectories: must be ≥ 1".into()));
        }
        let n_max = protocol.n_max;
        if n_max == 0 {
            return Err(IlError::Invalid("n_max: must be ≥ 1".into()));
        }
        if let Some(d) = &offline {
            if let Some(k) = common.offline_seed {
                return Err(IlError::Config {
                    field: "common.offline_seed".into(),
                    message: format!("{k} does not apply to a given offline dataset (it is one draw)"),
                });
            }
            if d.obs_dim != obs_dim || d.obs.len() != d.len() * obs_dim {
                return Err(IlError::Invalid(format!(
                    "offline dataset: observations of {} values, env {env_id} has {obs_dim}",
                    d.obs_dim
                )));
            }
            if let Some(i) = d.obs.iter().position(|v| !v.is_finite()) {
                return Err(IlError::Invalid(format!(
                    "offline dataset: state {} (row {}, column {}) is not finite",
                    d.obs[i],
                    i / obs_dim,
                    i % obs_dim
                )));
            }
            if let Some(a) = d.actions.iter().find(|&&a| a >= n_actions) {
                return Err(IlError::Invalid(format!(
                    "offline dataset: action {a} outside env {env_id}'s {n_actions} actions"
                )));
            }
        }
        let check = |_: ()| -> Result<()> { interrupt.as_ref().map_or(Ok(()), |f| f()) };
        let mean_expert_len = mean_expert_length(env.as_mut(), expert, &check)?;
        let mut eval_env = factory()?;
        let returns = evaluate_env(eval_env.as_mut(), 0, EXPERT_RETURN_EPISODES, |o| {
            check(())?;
            Ok(expert.greedy_action(o))
        })?;
        drop(eval_env);
        let expert_return = returns.iter().sum::<f64>() / returns.len() as f64;
        // τ_E(N_max) steps of the stochastic expert (or of `offline_trajectories`).
        let steps = (common.offline_trajectories.unwrap_or(n_max) as f64 * mean_expert_len) as usize;
        let (offline, draw) = match offline {
            Some(d) => (d, OfflineDraw::Given),
            None => {
                let seed = common.offline_seed.map_or(0, |k| k.draw_seed(0));
                let d = collect_offline(env.as_mut(), expert, steps, subsample, seed, obs_dim, &check)?;
                let draw = match common.offline_seed {
                    Some(OfflineSeed::Fixed(k)) => OfflineDraw::Shared(k),
                    None | Some(OfflineSeed::PerSeed) => OfflineDraw::PerSeed {
                        steps,
                        cache: Arc::new(Mutex::new(HashMap::from([(0, Arc::new(d.clone()))]))),
                    },
                };
                (d, draw)
            }
        };
        drop(env);
        Ok(EnvContext {
            protocol,
            factory,
            interrupt,
            obs_dim,
            n_actions,
            subsample,
            mean_expert_len,
            expert_return,
            n_max,
            offline,
            draw,
        })
    }

    /// A fresh env from the context's factory.
    pub fn make_env(&self) -> Result<Box<dyn Env>> {
        (self.factory)()
    }

    /// Runs the interrupt hook, if any.
    pub fn check(&self) -> Result<()> {
        self.interrupt.as_ref().map_or(Ok(()), |f| f())
    }

    /// τ_E = ⌊N × mean expert episode length⌋ (authors: `int(N * mean_traj_len)`).
    pub fn tau_e(&self, n_traj: usize) -> usize {
        (n_traj as f64 * self.mean_expert_len) as usize
    }

    /// The offline dataset for budget N: the first round(len·N/N_max) samples of the draw
    /// learner seed `seed` trains on (collected here on first use with per-seed draws).
    pub fn offline_prefix(&self, n_traj: usize, seed: u64, expert: &dyn ExpertOracle) -> Result<Dataset> {
        let draw = self.offline_draw(seed, expert)?;
        Ok(draw.prefix(round_half_even(
            draw.len() as f64 * n_traj as f64 / self.n_max as f64,
        )))
    }

    /// The whole offline dataset learner seed `seed` trains on.
    pub fn offline_draw(&self, seed: u64, expert: &dyn ExpertOracle) -> Result<Arc<Dataset>> {
        let OfflineDraw::PerSeed { steps, cache } = &self.draw else {
            return Ok(Arc::new(self.offline.clone()));
        };
        if let Some(d) = cache.lock().map_err(|_| poisoned())?.get(&seed) {
            return Ok(d.clone());
        }
        // Collected outside the lock: two threads may both collect a seed's draw, and get the
        // same bits (collection is a pure function of the seed).
        let mut env = self.make_env()?;
        let check = |_: ()| self.check();
        let d = Arc::new(collect_offline(
            env.as_mut(),
            expert,
            *steps,
            self.subsample,
            seed,
            self.obs_dim,
            &check,
        )?);
        cache.lock().map_err(|_| poisoned())?.insert(seed, d.clone());
        Ok(d)
    }

    /// The budget of a run with N = `n_traj`.
    pub(crate) fn budget(&self, n_traj: usize) -> Budget {
        let tau_e = self.tau_e(n_traj);
        // Buffer sizing only (seed 0's draw stands for every draw; the buffers grow if needed).
        let offline_rows = round_half_even(self.offline.len() as f64 * n_traj as f64 / self.n_max as f64)
            .min(self.offline.len());
        let interactive_rows = offline_rows.max(tau_e / self.subsample.max(1) + tau_e);
        Budget {
            rounds: n_traj,
            per_round: tau_e / n_traj,
            interactive_rows,
        }
    }

    /// (R − R_bad)/(R_E − R_bad); NaN when the protocol has no R_bad.
    pub fn normalize(&self, ret: f64) -> f64 {
        match self.protocol.r_bad {
            Some(r_bad) => (ret - r_bad) / (self.expert_return - r_bad),
            None => f64::NAN,
        }
    }
}

impl std::fmt::Debug for EnvContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvContext")
            .field("protocol", &self.protocol)
            .field("obs_dim", &self.obs_dim)
            .field("n_actions", &self.n_actions)
            .field("subsample", &self.subsample)
            .field("mean_expert_len", &self.mean_expert_len)
            .field("expert_return", &self.expert_return)
            .field("n_max", &self.n_max)
            .field("offline_len", &self.offline.len())
            .field("draw", &self.draw.label())
            .finish_non_exhaustive()
    }
}

fn poisoned() -> IlError {
    IlError::Invalid("offline draw cache: a thread panicked while holding it".into())
}

/// Mean length of the greedy expert's episodes after `reset(seed=0)`.
fn mean_expert_length(
    env: &mut dyn Env,
    expert: &dyn ExpertOracle,
    check: &dyn Fn(()) -> Result<()>,
) -> Result<f64> {
    env.reset(Some(0));
    let mut total_len = 0usize;
    for _ in 0..EXPERT_LENGTH_EPISODES {
        let mut obs = env.reset(None);
        loop {
            check(())?;
            total_len += 1;
            let o = env.step_into(&Action::Discrete(expert.greedy_action(&obs)), &mut obs)?;
            if o.terminated || o.truncated {
                break;
            }
        }
    }
    Ok(total_len as f64 / EXPERT_LENGTH_EPISODES as f64)
}

/// The offline dataset: `steps` env steps of the stochastic expert after `reset(seed)`, every
/// f-th state of each episode labelled with the action the expert took there.
fn collect_offline(
    env: &mut dyn Env,
    expert: &dyn ExpertOracle,
    steps: usize,
    subsample: usize,
    seed: u64,
    obs_dim: usize,
    check: &dyn Fn(()) -> Result<()>,
) -> Result<Dataset> {
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(seed, 0x0FF1));
    let mut probs = vec![0.0; expert.n_actions()];
    let mut offline = Dataset::new(obs_dim);
    env.reset(Some(seed));
    let mut obs = env.reset(None);
    let mut t = 0usize;
    for _ in 0..steps {
        check(())?;
        let a = sample_expert(expert, &obs, &mut probs, &mut rng);
        if t.is_multiple_of(subsample) {
            offline.push(&obs, a);
        }
        let o = env.step_into(&Action::Discrete(a), &mut obs)?;
        t += 1;
        if o.terminated || o.truncated {
            obs = env.reset(None);
            t = 0;
        }
    }
    Ok(offline)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_round() {
        assert_eq!(round_half_even(2.5), 2);
        assert_eq!(round_half_even(3.5), 4);
        assert_eq!(round_half_even(3.4), 3);
        assert_eq!(round_half_even(0.5), 0);
        assert_eq!(round_half_even(200.0), 200);
    }
}
