//! `ovi-rl`: the reinforcement-learning algorithms that train the paper's experts, written
//! to follow Stable-Baselines3 2.x's algorithms and defaults (module docs cite the SB3
//! source they follow).
//!
//! Key items:
//! - [`ppo::PpoConfig`] / [`ppo::train_ppo`]: PPO with separate policy and value MLPs,
//!   GAE, per-minibatch advantage normalization, clipped surrogate, joint grad clipping,
//!   SB3's truncation bootstrap; [`ppo::compute_gae`] on its own for tests.
//! - [`dqn::DqnConfig`] / [`dqn::train_dqn`]: DQN with replay, hard target updates,
//!   linear ε schedule, Huber loss, grad clipping.
//! - [`train_expert`]: either algorithm → an [`ovi_expert::Expert`] with the metadata the
//!   `ovi-expert-v1` format asks for (command, training config, deterministic eval).
//! - [`TrainStats`], [`RlError`].
//!
//! Runs are single-threaded (no rayon; `ovi-nn`'s products run on the calling thread) and
//! every random draw comes from a stream seeded by the run seed, so the same seed gives
//! bit-identical weights.

pub mod common;
pub mod dqn;
pub mod ppo;

use std::collections::BTreeMap;

use ovi_expert::{Expert, ExpertKind};
use serde::{Deserialize, Serialize};

pub use dqn::{train_dqn, DqnConfig, DqnOutput};
pub use ppo::{train_ppo, PpoConfig, PpoOutput};

#[derive(Debug, thiserror::Error)]
pub enum RlError {
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error(transparent)]
    Nn(#[from] ovi_nn::NnError),
    #[error("environment: {0}")]
    Env(#[from] ovi_envs::EnvError),
    #[error(transparent)]
    Expert(#[from] ovi_expert::ExpertError),
}

pub type Result<T, E = RlError> = std::result::Result<T, E>;

/// What a training run did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainStats {
    pub timesteps: u64,
    pub episodes: usize,
    /// Mean return of the last 100 training episodes (SB3's `ep_rew_mean`).
    pub mean_return_last100: Option<f64>,
    pub gradient_steps: u64,
    pub seconds: f64,
}

/// Which algorithm [`train_expert`] runs, with its configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "algo", rename_all = "lowercase")]
pub enum AlgoConfig {
    Ppo(PpoConfig),
    Dqn(DqnConfig),
}

/// Trains an expert and wraps it as an [`Expert`] whose metadata records `command`, the
/// full training config (JSON), the training stats, and a deterministic evaluation over
/// `eval_episodes` episodes (seeded with `eval_seed`; skipped when 0).
pub fn train_expert(
    env_id: &str,
    discretize: Option<usize>,
    algo: &AlgoConfig,
    command: &str,
    eval_episodes: usize,
    eval_seed: u64,
    progress: bool,
) -> Result<(Expert, TrainStats)> {
    let (kind, policy, value, stats) = match algo {
        AlgoConfig::Ppo(c) => {
            let o = train_ppo(env_id, discretize, c, progress)?;
            (ExpertKind::Ppo, o.policy, Some(o.value), o.stats)
        }
        AlgoConfig::Dqn(c) => {
            let o = train_dqn(env_id, discretize, c, progress)?;
            (ExpertKind::Dqn, o.q_net, None, o.stats)
        }
    };
    let mut md = BTreeMap::new();
    md.insert("source".to_string(), "ovi expert train".to_string());
    md.insert("command".to_string(), command.to_string());
    md.insert(
        "training_config".to_string(),
        serde_json::to_string(algo).unwrap_or_default(),
    );
    md.insert(
        "training_stats".to_string(),
        serde_json::to_string(&stats).unwrap_or_default(),
    );
    let mut e = Expert::new(kind, env_id, discretize, policy, value, md)?;
    if eval_episodes > 0 {
        let r = e.evaluate(eval_episodes, false, eval_seed)?;
        e.metadata
            .insert("eval_mean_return".into(), r.mean_return.to_string());
        e.metadata
            .insert("eval_std_return".into(), r.std_return.to_string());
        e.metadata.insert("eval_episodes".into(), r.episodes.to_string());
        e.metadata.insert("eval_seed".into(), eval_seed.to_string());
    }
    Ok((e, stats))
}
