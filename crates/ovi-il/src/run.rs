//! The four learners and the per-environment context they share.

use crate::config::{env_defaults, CommonConfig, EnvDefaults, IlConfig, PolicyStep};
use crate::data::Dataset;
use crate::oracle::{sample_probs, ExpertOracle};
use crate::IlError;
use ovi_envs::{make_with, Action, Env};
use ovi_nn::{loss, Activation, AdamConfig, Mlp, Trainer};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

type Result<T> = std::result::Result<T, IlError>;

/// The learning algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    Ovi,
    Spoil,
    Bc,
    Dagger,
}

impl Algo {
    pub const ALL: [Algo; 4] = [Algo::Ovi, Algo::Spoil, Algo::Bc, Algo::Dagger];
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ovi => "ovi",
            Algo::Spoil => "spoil",
            Algo::Bc => "bc",
            Algo::Dagger => "dagger",
        }
    }
    /// The label the paper and `paper-normalized-returns.csv` use.
    pub fn paper_name(self) -> &'static str {
        match self {
            Algo::Ovi => "OVI",
            Algo::Spoil => "SPOIL",
            Algo::Bc => "BC",
            Algo::Dagger => "DAgger",
        }
    }
    pub fn parse(s: &str) -> Option<Algo> {
        Algo::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(s) || a.paper_name().eq_ignore_ascii_case(s))
    }
    /// Interactive algorithms query the expert along learner roll-outs.
    pub fn interactive(self) -> bool {
        matches!(self, Algo::Ovi | Algo::Dagger)
    }
}

/// Everything fixed per (environment, expert): measured expert statistics and the offline
/// expert dataset, built once and shared (read-only) by every run of a sweep.
#[derive(Clone, Debug)]
pub struct EnvContext {
    pub defaults: EnvDefaults,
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
    /// The offline expert dataset: τ_E(N_max) env steps of the stochastic expert from seed 0,
    /// every f-th state of each episode labelled with the action the expert took.
    pub offline: Dataset,
}

/// Splitmix64: derives independent streams (network inits, sampling) from one run seed.
pub fn mix_seed(seed: u64, tag: u64) -> u64 {
    let mut z = seed ^ tag.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn u01(rng: &mut ChaCha8Rng) -> f64 {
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

fn make_env(d: &EnvDefaults) -> Result<Box<dyn Env>> {
    Ok(make_with(d.id, d.discretize)?)
}

fn sample_expert(expert: &dyn ExpertOracle, obs: &[f32], probs: &mut [f32], rng: &mut ChaCha8Rng) -> usize {
    expert.action_probs(obs, probs);
    sample_probs(probs, u01(rng))
}

/// Runs `episodes` episodes after one `reset(seed)`, as the authors' evaluation does
/// (`env.reset(seed=seed)`, then `env.reset()` per episode); returns each episode's return.
pub fn evaluate(
    d: &EnvDefaults,
    seed: u64,
    episodes: usize,
    mut act: impl FnMut(&[f32]) -> Result<usize>,
) -> Result<Vec<f64>> {
    let mut env = make_env(d)?;
    env.reset(Some(seed));
    let mut rets = Vec::with_capacity(episodes);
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
        rets.push(ret);
    }
    Ok(rets)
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
        let (subsample, offline_trajectories) = (common.subsample, common.offline_trajectories);
        let defaults = env_defaults(env_id).ok_or_else(|| IlError::Invalid(format!("env {env_id:?}: no paper protocol (known: CartPole-v1, Acrobot-v1, LunarLander-v3, Pendulum-v1)")))?;
        let mut env = make_env(&defaults)?;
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
        let subsample = subsample.unwrap_or(defaults.subsample);
        if subsample == 0 {
            return Err(IlError::Invalid("subsample: must be ≥ 1".into()));
        }
        let n_max = n_max.unwrap_or(0).max(defaults.n_max());
        if offline_trajectories == Some(0) {
            return Err(IlError::Invalid("offline_trajectories: must be ≥ 1".into()));
        }
        // Mean expert episode length: 200 deterministic episodes after reset(seed=0).
        env.reset(Some(0));
        let mut total_len = 0usize;
        for _ in 0..200 {
            let mut obs = env.reset(None);
            loop {
                total_len += 1;
                let o = env.step_into(&Action::Discrete(expert.greedy_action(&obs)), &mut obs)?;
                if o.terminated || o.truncated {
                    break;
                }
            }
        }
        let mean_expert_len = total_len as f64 / 200.0;
        let rets = evaluate(&defaults, 0, 10, |o| Ok(expert.greedy_action(o)))?;
        let expert_return = rets.iter().sum::<f64>() / rets.len() as f64;
        // Offline dataset: seed 0, stochastic expert, τ_E(N_max) steps, every f-th state.
        let steps = (offline_trajectories.unwrap_or(n_max) as f64 * mean_expert_len) as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(common.offline_seed, 0x0FF1));
        let mut probs = vec![0.0; n_actions];
        let mut offline = Dataset::new(obs_dim);
        env.reset(Some(common.offline_seed));
        let mut obs = env.reset(None);
        let mut t = 0usize;
        for _ in 0..steps {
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
        Ok(EnvContext {
            defaults,
            obs_dim,
            n_actions,
            subsample,
            mean_expert_len,
            expert_return,
            n_max,
            offline,
        })
    }

    /// τ_E = ⌊N × mean expert episode length⌋ (authors: `int(N * mean_traj_len)`).
    pub fn tau_e(&self, n_traj: usize) -> usize {
        (n_traj as f64 * self.mean_expert_len) as usize
    }

    /// The offline dataset for budget N: its first round(len·N/N_max) samples.
    pub fn offline_prefix(&self, n_traj: usize) -> Dataset {
        self.offline.prefix(round_half_even(
            self.offline.len() as f64 * n_traj as f64 / self.n_max as f64,
        ))
    }

    /// (R − R_bad)/(R_E − R_bad).
    pub fn normalize(&self, ret: f64) -> f64 {
        (ret - self.defaults.r_bad) / (self.expert_return - self.defaults.r_bad)
    }
}

/// One run of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RunSpec {
    pub algo: Algo,
    /// Hidden units per layer of the learner's networks.
    pub width: usize,
    /// N: expert trajectories (offline) or labelled learner rounds (interactive).
    pub n_traj: usize,
    pub seed: u64,
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// Mean greedy return over the evaluation episodes.
    pub ret: f64,
    pub normalized: f64,
    /// Expert labels obtained by interaction (learner/mixture roll-outs).
    pub expert_queries: usize,
    /// Offline expert samples used (BC/SPOIL: the prefix; OVI: draws from it).
    pub offline_samples: usize,
    /// Environment steps taken by the learner's data collection (not evaluation).
    pub env_steps: usize,
    /// Size of the final training set.
    pub dataset_size: usize,
    pub eval_returns: Vec<f64>,
}

/// The learner's networks and every buffer the inner loops need, allocated once.
struct Learner {
    policy: Trainer,
    q: Option<Trainer>,
    a: usize,
    /// π_k's logits and probabilities on the current dataset (fixed within an inner iteration).
    pi_logits: Vec<f32>,
    pi_probs: Vec<f32>,
    /// The policy target (softmax(ηQ), the mirror-ascent target, or ηQ).
    target: Vec<f32>,
}

impl Learner {
    fn new(
        ctx: &EnvContext,
        width: usize,
        layers: usize,
        seed: u64,
        policy_lr: f64,
        q_lr: Option<f64>,
        rows: usize,
    ) -> Result<Self> {
        let mut sizes = vec![ctx.obs_dim];
        sizes.extend(std::iter::repeat_n(width, layers));
        sizes.push(ctx.n_actions);
        let pol = Mlp::torch_default(&sizes, Activation::Tanh, mix_seed(seed, 1))?;
        let policy = Trainer::new(pol, AdamConfig::adam(policy_lr), rows)?;
        let q = match q_lr {
            Some(lr) => Some(Trainer::new(
                Mlp::torch_default(&sizes, Activation::Tanh, mix_seed(seed, 2))?,
                AdamConfig::adam(lr),
                rows,
            )?),
            None => None,
        };
        Ok(Learner {
            policy,
            q,
            a: ctx.n_actions,
            pi_logits: Vec::new(),
            pi_probs: Vec::new(),
            target: Vec::new(),
        })
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize> {
        Ok(loss::argmax(self.policy.forward(obs, 1)?))
    }

    /// `steps` Adam steps on the Q network maximizing mean(Q(s,a_E) − Σ_a π_k(a|s)Q(s,a)),
    /// with π_k's probabilities computed once (they do not change during the Q update).
    fn q_update(&mut self, data: &Dataset, steps: usize) -> Result<()> {
        let (n, a) = (data.len(), self.a);
        let logits = self.policy.forward(&data.obs, n)?;
        self.pi_logits.clear();
        self.pi_logits.extend_from_slice(logits);
        self.pi_probs.resize(n * a, 0.0);
        loss::softmax(&self.pi_logits, a, &mut self.pi_probs)?;
        let q = self.q.as_mut().expect("q network");
        let probs = &self.pi_probs;
        // The first step reuses the forward pass that built the last policy target, when it
        // was on this same dataset (the Q network has not changed since).
        for _ in 0..steps {
            q.step_after_forward(&data.obs, n, |out, d| {
                loss::ovi_linear_loss(out, n, a, &data.actions, probs, d)
            })?;
        }
        Ok(())
    }

    /// Fits the policy (warm-started, fresh Adam) to the target built from the current Q
    /// (computed once per fit, since Q is fixed during it).
    fn policy_update(&mut self, data: &Dataset, steps: usize, eta: f32, mode: PolicyStep) -> Result<()> {
        let (n, a) = (data.len(), self.a);
        let qv = self.q.as_mut().expect("q network").forward(&data.obs, n)?;
        self.target.clear();
        match mode {
            PolicyStep::Softmax => {
                self.target.extend(qv.iter().map(|&v| eta * v));
                let mut p = std::mem::take(&mut self.target);
                softmax_in_place(&mut p, a);
                self.target = p;
            }
            PolicyStep::MirrorAscent => {
                // log π_k + ηQ, up to a per-row constant (the log-partition of π_k's logits).
                self.target
                    .extend(qv.iter().zip(&self.pi_logits).map(|(&v, &z)| z + eta * v));
                let mut p = std::mem::take(&mut self.target);
                softmax_in_place(&mut p, a);
                self.target = p;
            }
            PolicyStep::SoftDqn => self.target.extend(qv.iter().map(|&v| eta * v)),
        }
        self.policy.opt.reset();
        let target = &self.target;
        // The first step reuses π_k's forward pass from `q_update` on this same dataset
        // (`step_after_forward` checks that it was the last forward and runs it otherwise).
        for _ in 0..steps {
            match mode {
                PolicyStep::SoftDqn => {
                    self.policy.step_after_forward(&data.obs, n, |z, d| {
                        let scale = 2.0 / (n * a) as f32;
                        let mut total = 0.0f64;
                        for ((dz, &zk), &t) in d.iter_mut().zip(z).zip(target) {
                            let e = zk - t;
                            total += (e * e) as f64;
                            *dz = scale * e;
                        }
                        Ok((total / (n * a).max(1) as f64) as f32)
                    })?;
                }
                _ => {
                    self.policy.step_after_forward(&data.obs, n, |z, d| {
                        loss::cross_entropy_soft_grad(z, n, a, target, d)
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Fits the policy to the hard labels (BC/DAgger): `steps` full-batch Adam steps.
    fn fit_labels(&mut self, data: &Dataset, steps: usize, fresh_adam: bool) -> Result<()> {
        let (n, a) = (data.len(), self.a);
        if fresh_adam {
            self.policy.opt.reset();
        }
        for _ in 0..steps {
            self.policy.step(&data.obs, n, |z, d| {
                loss::cross_entropy(z, n, a, &data.actions, d)
            })?;
        }
        Ok(())
    }
}

fn softmax_in_place(x: &mut [f32], a: usize) {
    for row in x.chunks_exact_mut(a) {
        let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut s = 0.0f32;
        for v in row.iter_mut() {
            *v = (*v - m).exp();
            s += *v;
        }
        let inv = 1.0 / s;
        row.iter_mut().for_each(|v| *v *= inv);
    }
}

/// Interaction state of one run: its env (seeded once with the run seed, then continued
/// across rounds as the authors' `env.reset()` does) and its sampling stream.
struct Collector<'a> {
    env: Box<dyn Env>,
    expert: &'a dyn ExpertOracle,
    probs: Vec<f32>,
    obs: Vec<f32>,
    rng: ChaCha8Rng,
    f: usize,
    env_steps: usize,
    queries: usize,
}

impl Collector<'_> {
    /// `n_steps` env steps from a fresh `reset()`, labelling every f-th state of each episode
    /// with a sampled expert action. The expert plays (its sampled action) with probability
    /// `expert_prob`, the learner's greedy action otherwise.
    fn collect(
        &mut self,
        learner: &mut Learner,
        n_steps: usize,
        expert_prob: f64,
        out: &mut Dataset,
    ) -> Result<()> {
        self.obs = self.env.reset(None);
        let mut t = 0usize;
        for _ in 0..n_steps {
            let mut label = None;
            if t.is_multiple_of(self.f) {
                let a = sample_expert(self.expert, &self.obs, &mut self.probs, &mut self.rng);
                out.push(&self.obs, a);
                self.queries += 1;
                label = Some(a);
            }
            let act = if expert_prob > 0.0 && u01(&mut self.rng) < expert_prob {
                match label {
                    Some(a) => a,
                    None => sample_expert(self.expert, &self.obs, &mut self.probs, &mut self.rng),
                }
            } else {
                learner.greedy(&self.obs)?
            };
            let o = self.env.step_into(&Action::Discrete(act), &mut self.obs)?;
            self.env_steps += 1;
            t += 1;
            if o.terminated || o.truncated {
                self.obs = self.env.reset(None);
                t = 0;
            }
        }
        Ok(())
    }
}

/// Trains one learner and evaluates it greedily.
///
/// - **OVI** (stationary neural approximation, `alg:approximateOVI`): N rounds (N = `n_traj`).
///   Each round's budget ⌊τ_E/N⌋ is split: ⌊half⌋ env steps of the current policy rolled out
///   greedily, every f-th state labelled with a sampled expert action, and the rest drawn
///   uniformly (with replacement) from the offline prefix; both join an aggregate kept across
///   rounds. Then `inner_iterations` times: a Q step (`q_steps` Adam steps on
///   −mean(Q(s,a_E) − Σ_a π_k(a|s)Q(s,a)), one persistent Adam) and a policy step (fresh Adam,
///   `policy_steps` steps towards the [`PolicyStep`] target). Output: the last policy.
/// - **SPOIL**: the same Q and policy steps, `iterations` times, on the offline prefix.
/// - **BC**: `steps` full-batch Adam steps of cross-entropy on the offline prefix.
/// - **DAgger**: N rounds of ⌊τ_E/N⌋ steps under the mixture that plays the expert w.p.
///   (1 − α)^k in round k (k = 1..N), labelling every f-th state, aggregating, and refitting
///   warm-started with a fresh Adam for `steps_per_round` steps.
pub fn run(
    ctx: &EnvContext,
    expert: &dyn ExpertOracle,
    spec: &RunSpec,
    cfg: &IlConfig,
) -> Result<RunOutcome> {
    if spec.width == 0 {
        return Err(IlError::Invalid("width: must be ≥ 1".into()));
    }
    if spec.n_traj == 0 {
        return Err(IlError::Invalid("n_traj: must be ≥ 1".into()));
    }
    if spec.n_traj > ctx.n_max {
        return Err(IlError::Invalid(format!(
            "n_traj {} exceeds the offline dataset's N_max {}",
            spec.n_traj, ctx.n_max
        )));
    }
    if cfg.common.hidden_layers == 0 {
        return Err(IlError::Invalid("common.hidden_layers: must be ≥ 1".into()));
    }
    let d = &ctx.defaults;
    let n = spec.n_traj;
    let tau_e = ctx.tau_e(n);
    let offline = ctx.offline_prefix(n);
    let layers = cfg.common.hidden_layers;
    let rows_hint = offline.len().max(tau_e / ctx.subsample.max(1) + tau_e);
    let mut collector = Collector {
        env: make_env(d)?,
        expert,
        probs: vec![0.0; ctx.n_actions],
        obs: Vec::new(),
        rng: ChaCha8Rng::seed_from_u64(mix_seed(spec.seed, 3)),
        f: ctx.subsample,
        env_steps: 0,
        queries: 0,
    };
    collector.env.reset(Some(spec.seed));
    let mut offline_samples = 0usize;
    let (mut learner, dataset_size) = match spec.algo {
        Algo::Ovi => {
            let c = &cfg.ovi;
            let mut l = Learner::new(
                ctx,
                spec.width,
                layers,
                spec.seed,
                c.policy_lr,
                Some(c.q_lr),
                rows_hint,
            )?;
            let per_round = tau_e / n;
            let n_learner = (per_round as f64 * c.learner_fraction).floor() as usize;
            let n_expert = per_round - n_learner;
            let mut agg = Dataset::new(ctx.obs_dim);
            for _ in 0..n {
                collector.collect(&mut l, n_learner, 0.0, &mut agg)?;
                if !offline.is_empty() {
                    for _ in 0..n_expert {
                        let i = (collector.rng.next_u64() % offline.len() as u64) as usize;
                        agg.push(offline.state(i), offline.actions[i]);
                        offline_samples += 1;
                    }
                }
                if agg.is_empty() {
                    continue;
                }
                for _ in 0..c.inner_iterations {
                    l.q_update(&agg, c.q_steps)?;
                    l.policy_update(&agg, c.policy_steps, c.eta, c.policy_step)?;
                }
            }
            (l, agg.len())
        }
        Algo::Spoil => {
            let c = &cfg.spoil;
            let mut l = Learner::new(
                ctx,
                spec.width,
                layers,
                spec.seed,
                c.policy_lr,
                Some(c.q_lr),
                offline.len(),
            )?;
            if !offline.is_empty() {
                for _ in 0..c.iterations.unwrap_or(d.spoil_iterations) {
                    l.q_update(&offline, c.q_steps)?;
                    l.policy_update(&offline, c.policy_steps, c.eta, c.policy_step)?;
                }
            }
            offline_samples = offline.len();
            (l, offline.len())
        }
        Algo::Bc => {
            let c = &cfg.bc;
            let mut l = Learner::new(ctx, spec.width, layers, spec.seed, c.lr, None, offline.len())?;
            if !offline.is_empty() {
                l.fit_labels(&offline, c.steps.unwrap_or(d.bc_steps), false)?;
            }
            offline_samples = offline.len();
            (l, offline.len())
        }
        Algo::Dagger => {
            let c = &cfg.dagger;
            let mut l = Learner::new(ctx, spec.width, layers, spec.seed, c.lr, None, rows_hint)?;
            let per_round = tau_e / n;
            let mut agg = Dataset::new(ctx.obs_dim);
            for k in 1..=n {
                let beta = (1.0 - c.alpha).powi(k as i32);
                collector.collect(&mut l, per_round, beta, &mut agg)?;
                if !agg.is_empty() {
                    l.fit_labels(&agg, c.steps_per_round.unwrap_or(d.dagger_steps), true)?;
                }
            }
            (l, agg.len())
        }
    };
    let eval_returns = evaluate(d, spec.seed, cfg.common.eval_episodes, |o| learner.greedy(o))?;
    let ret = eval_returns.iter().sum::<f64>() / eval_returns.len().max(1) as f64;
    Ok(RunOutcome {
        ret,
        normalized: ctx.normalize(ret),
        expert_queries: collector.queries,
        offline_samples,
        env_steps: collector.env_steps,
        dataset_size,
        eval_returns,
    })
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
