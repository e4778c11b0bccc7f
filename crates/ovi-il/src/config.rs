//! Hyperparameters, their defaults and their checks. Every `Default` is the paper's or the
//! authors' value, and each field says where it comes from ("authors' code" = the authors'
//! released implementation, github.com/lviano/ovi, directory `gym_code/`). [`IlConfig::validate`]
//! is the one place a configuration is checked; specs, `ovi run --config` and presets all call it.

use crate::IlError;
use serde::{Deserialize, Serialize};

/// How the policy network is moved towards the current Q network.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PolicyStep {
    /// Fit π_ψ to softmax(η·Q_k) by cross-entropy (authors' "sm" mode, the reported one).
    #[default]
    Softmax,
    /// Fit π_ψ to the mirror-ascent target ∝ π_k·exp(η·Q_k) by cross-entropy
    /// (the paper's exponential-weights update, L663).
    MirrorAscent,
    /// Soft-DQN-style: regress the policy logits onto η·Q_k(s,·) (all actions, MSE), so the
    /// policy is the Boltzmann policy of a soft Q-network (alg:approximateOVI's wording).
    SoftDqn,
}

impl PolicyStep {
    pub fn name(self) -> &'static str {
        match self {
            PolicyStep::Softmax => "softmax",
            PolicyStep::MirrorAscent => "mirror-ascent",
            PolicyStep::SoftDqn => "soft-dqn",
        }
    }
}

/// The order of the two steps in each inner iteration of OVI and SPOIL.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepOrder {
    /// The Q step, then the policy step against the new Q (authors' code).
    #[default]
    QFirst,
    /// The policy step against the current Q, then the Q step against the new policy
    /// (`alg:approximateOVI`'s pseudo-code, lines 8–11).
    PolicyFirst,
}

/// OVI, stationary neural approximation (alg:approximateOVI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OviConfig {
    /// Inner iterations per round (paper's K = 50, L2424; authors' `L = 50`).
    pub inner_iterations: usize,
    /// Adam steps per Q update (authors' code: `Q_STEPS = 10`).
    pub q_steps: usize,
    /// Adam steps per policy fit (authors' code: `PI_STEPS = 10`).
    pub policy_steps: usize,
    /// Step size η (authors' code: `ETA = 0.1`).
    pub eta: f32,
    /// Q network learning rate (authors' code: `q_lr = 1e-3`).
    pub q_lr: f64,
    /// Policy network learning rate (authors' code: `PI_LR = 1e-3`).
    pub policy_lr: f64,
    /// Policy step (authors' reported results: "sm").
    pub policy_step: PolicyStep,
    /// Q step or policy step first in an inner iteration (authors' code: Q first).
    pub step_order: StepOrder,
    /// Fraction of each round's budget spent on learner roll-outs; the rest is drawn from the
    /// offline expert dataset (authors' code: `n_learner = tau_per_iter // 2`).
    pub learner_fraction: f64,
}

impl Default for OviConfig {
    fn default() -> Self {
        OviConfig {
            inner_iterations: 50,
            q_steps: 10,
            policy_steps: 10,
            eta: 0.1,
            q_lr: 1e-3,
            policy_lr: 1e-3,
            policy_step: PolicyStep::Softmax,
            step_order: StepOrder::QFirst,
            learner_fraction: 0.5,
        }
    }
}

/// SPOIL (offline; authors' "alg5").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpoilConfig {
    /// Outer iterations; `None` = the env default (authors' `k_alg5`: 100, Pendulum 200).
    pub iterations: Option<usize>,
    /// Authors' code: 10.
    pub q_steps: usize,
    /// Authors' code: 10.
    pub policy_steps: usize,
    /// Authors' code: 0.1.
    pub eta: f32,
    /// Authors' code: 1e-3.
    pub q_lr: f64,
    /// Authors' code: 1e-3.
    pub policy_lr: f64,
    /// Authors' reported results: "sm".
    pub policy_step: PolicyStep,
    /// Authors' code: Q step first.
    pub step_order: StepOrder,
}

impl Default for SpoilConfig {
    fn default() -> Self {
        SpoilConfig {
            iterations: None,
            q_steps: 10,
            policy_steps: 10,
            eta: 0.1,
            q_lr: 1e-3,
            policy_lr: 1e-3,
            policy_step: PolicyStep::Softmax,
            step_order: StepOrder::QFirst,
        }
    }
}

/// Behavioural cloning (authors' "alg6").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BcConfig {
    /// Full-batch Adam steps; `None` = env default (authors' `bc_steps`: 100, Pendulum 1500).
    pub steps: Option<usize>,
    /// Authors' code: `PI_LR = 1e-3`.
    pub lr: f64,
}

impl Default for BcConfig {
    fn default() -> Self {
        BcConfig {
            steps: None,
            lr: 1e-3,
        }
    }
}

/// DAgger with a decaying expert mixture (authors' "alg7").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaggerConfig {
    /// Adam steps per round; `None` = env default (authors' `dagger_pi_steps`: 10,
    /// CartPole 20, Pendulum 50).
    pub steps_per_round: Option<usize>,
    /// Authors' code: 1e-3.
    pub lr: f64,
    /// Mixture decay: the expert acts w.p. (1 − alpha)^k in round k (authors' code: 0.1).
    pub alpha: f64,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        DaggerConfig {
            steps_per_round: None,
            lr: 1e-3,
            alpha: 0.1,
        }
    }
}

/// Settings shared by all algorithms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommonConfig {
    /// Greedy evaluation episodes per trained learner (authors' `N_EVAL_EPISODES = 10`).
    pub eval_episodes: usize,
    /// Hidden layers of both networks (authors' code: 2, tanh).
    pub hidden_layers: usize,
    /// Label every f-th state of an episode; `None` = env default (authors' runs: CartPole 25,
    /// Acrobot 15, LunarLander 5, Pendulum 5).
    pub subsample: Option<usize>,
    /// How many expert trajectories' worth of steps the offline dataset is collected for:
    /// τ_E of this N. `None` = N_max, the largest budget of the runs (the protocol:
    /// budget N uses the first N/N_max of the data). The authors' code caches that dataset
    /// in a file whose name does not record N_max, so a dataset collected for an earlier,
    /// larger budget list would be reused unchanged by later runs with a smaller one (and then
    /// N = N_max uses all of it); setting this to the larger list's N_max emulates that (our
    /// hypothesis for the paper's CartPole baselines, not confirmed: the file is not public).
    pub offline_trajectories: Option<usize>,
    /// Seed of the offline dataset's collection (environment reset and expert sampling).
    /// The authors collect it once with seed 0, so all learner seeds of a cell share one
    /// dataset draw and the cell's standard error does not include the dataset's variance;
    /// other values measure it (`bench/bc_vs_torch.py`, README). Default 0.
    pub offline_seed: u64,
}

impl Default for CommonConfig {
    fn default() -> Self {
        CommonConfig {
            eval_episodes: 10,
            hidden_layers: 2,
            subsample: None,
            offline_trajectories: None,
            offline_seed: 0,
        }
    }
}

/// All hyperparameters of one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IlConfig {
    pub common: CommonConfig,
    pub ovi: OviConfig,
    pub spoil: SpoilConfig,
    pub bc: BcConfig,
    pub dagger: DaggerConfig,
}

/// The error for a bad configuration field (`common.eval_episodes`, `ovi.q_lr`, …).
fn bad(field: &str, message: impl Into<String>) -> IlError {
    IlError::Config {
        field: field.to_string(),
        message: message.into(),
    }
}

fn at_least_one(field: &str, v: usize) -> Result<(), IlError> {
    if v == 0 {
        return Err(bad(field, "must be ≥ 1"));
    }
    Ok(())
}

/// An optional count: unset means the env default; set, it must be ≥ 1.
fn unset_or_at_least_one(field: &str, v: Option<usize>) -> Result<(), IlError> {
    v.map_or(Ok(()), |v| at_least_one(field, v))
}

fn learning_rate(field: &str, v: f64) -> Result<(), IlError> {
    if v > 0.0 && v.is_finite() {
        return Ok(());
    }
    Err(bad(field, format!("learning rate {v} must be > 0")))
}

fn finite(field: &str, v: f32) -> Result<(), IlError> {
    if v.is_finite() {
        return Ok(());
    }
    Err(bad(field, "must be finite"))
}

fn probability(field: &str, v: f64) -> Result<(), IlError> {
    if (0.0..=1.0).contains(&v) {
        return Ok(());
    }
    Err(bad(field, "must be in [0, 1]"))
}

impl IlConfig {
    /// Checks every field, naming the first bad one (`common.eval_episodes: must be ≥ 1`).
    pub fn validate(&self) -> Result<(), IlError> {
        let c = &self.common;
        at_least_one("common.eval_episodes", c.eval_episodes)?;
        at_least_one("common.hidden_layers", c.hidden_layers)?;
        unset_or_at_least_one("common.subsample", c.subsample)?;
        unset_or_at_least_one("common.offline_trajectories", c.offline_trajectories)?;
        let o = &self.ovi;
        at_least_one("ovi.inner_iterations", o.inner_iterations)?;
        at_least_one("ovi.q_steps", o.q_steps)?;
        at_least_one("ovi.policy_steps", o.policy_steps)?;
        finite("ovi.eta", o.eta)?;
        learning_rate("ovi.q_lr", o.q_lr)?;
        learning_rate("ovi.policy_lr", o.policy_lr)?;
        probability("ovi.learner_fraction", o.learner_fraction)?;
        let s = &self.spoil;
        unset_or_at_least_one("spoil.iterations", s.iterations)?;
        at_least_one("spoil.q_steps", s.q_steps)?;
        at_least_one("spoil.policy_steps", s.policy_steps)?;
        finite("spoil.eta", s.eta)?;
        learning_rate("spoil.q_lr", s.q_lr)?;
        learning_rate("spoil.policy_lr", s.policy_lr)?;
        unset_or_at_least_one("bc.steps", self.bc.steps)?;
        learning_rate("bc.lr", self.bc.lr)?;
        let d = &self.dagger;
        unset_or_at_least_one("dagger.steps_per_round", d.steps_per_round)?;
        learning_rate("dagger.lr", d.lr)?;
        probability("dagger.alpha", d.alpha)
    }

    /// Parses the TOML tables `[common]`, `[ovi]`, `[spoil]`, `[bc]`, `[dagger]` (unknown keys
    /// refused) and validates the result.
    pub fn from_toml(text: &str) -> Result<IlConfig, IlError> {
        let cfg: IlConfig = toml::from_str(text).map_err(|e| IlError::Invalid(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Per-environment facts of the paper's Gym protocol.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvDefaults {
    pub id: &'static str,
    /// Action bins for continuous envs (authors: Pendulum `linspace(−2, 2, 11)`).
    pub discretize: Option<usize>,
    /// Subsampling frequency f (authors' runs, see [`CommonConfig::subsample`]).
    pub subsample: usize,
    /// Zero point of the normalized return (paper, sec:more-gym).
    pub r_bad: f64,
    /// The paper's budgets N for fig:gym (authors' plotting scripts).
    pub budgets: &'static [usize],
    /// SPOIL iterations, BC steps, DAgger steps per round (authors' `env_configs.py`).
    pub spoil_iterations: usize,
    pub bc_steps: usize,
    pub dagger_steps: usize,
    /// The paper's expert return (used only to normalize reference tables).
    pub paper_expert_return: f64,
}

impl EnvDefaults {
    /// Largest paper budget: the offline dataset holds τ_E(N_max) steps.
    pub fn n_max(&self) -> usize {
        self.budgets.iter().copied().max().unwrap_or(1)
    }
}

/// The four environments of fig:size_scaling / fig:gym.
pub const PAPER_ENVS: [&str; 4] = ["CartPole-v1", "Acrobot-v1", "LunarLander-v3", "Pendulum-v1"];

/// Defaults for a paper environment, by id or alias (the env registry's: `LunarLander-v2`
/// is v3, as the authors ran it).
pub fn env_defaults(id: &str) -> Option<EnvDefaults> {
    let id = ovi_envs::resolve(id).ok()?;
    let d = |id,
             discretize,
             subsample,
             r_bad,
             budgets,
             spoil_iterations,
             bc_steps,
             dagger_steps,
             paper_expert_return| EnvDefaults {
        id,
        discretize,
        subsample,
        r_bad,
        budgets,
        spoil_iterations,
        bc_steps,
        dagger_steps,
        paper_expert_return,
    };
    Some(match id {
        "CartPole-v1" => d(
            "CartPole-v1",
            None,
            25,
            8.0,
            &[1, 2, 3, 5, 7, 10],
            100,
            100,
            20,
            500.0,
        ),
        "Acrobot-v1" => d(
            "Acrobot-v1",
            None,
            15,
            -500.0,
            &[1, 2, 3, 5, 7, 10],
            100,
            100,
            10,
            -77.1,
        ),
        "LunarLander-v3" => d(
            "LunarLander-v3",
            None,
            5,
            -600.0,
            &[2, 3, 5, 10, 15],
            100,
            100,
            10,
            270.0,
        ),
        "Pendulum-v1" => d(
            "Pendulum-v1",
            Some(11),
            5,
            -1650.0,
            &[1, 3, 5, 7, 10, 15],
            200,
            1500,
            50,
            -176.6,
        ),
        _ => return None,
    })
}
