//! `ovi-il`: imitation learning with small networks over any [`ovi_envs::Env`] and any
//! [`ExpertOracle`] — the learners of the paper's Gymnasium experiments.
//!
//! Key types:
//! - [`ExpertOracle`]: state → action distribution (sampled for labels, argmax for eval).
//! - [`Dataset`]: labelled states; the one data type of every algorithm.
//! - [`EnvContext`]: per-environment measured expert return and episode length (τ_E) and
//!   the offline expert dataset whose prefixes serve every budget N.
//! - [`run`] with [`RunSpec`] / [`Algo`] ([`Algo::Ovi`] = alg:approximateOVI, SPOIL, BC,
//!   DAgger) and [`IlConfig`] (defaults = the paper's/authors' values) → [`RunOutcome`]
//!   (return, normalized return, expert queries, env steps).
//!
//! Each run is single-threaded and deterministic: the same context, spec and config give
//! bit-identical outcomes, so sweeps may run runs on any number of threads.

pub mod config;
mod data;
mod oracle;
mod run;

pub use config::{
    env_defaults, BcConfig, CommonConfig, DaggerConfig, EnvDefaults, IlConfig, OviConfig, PolicyStep,
    SpoilConfig, PAPER_ENVS,
};
pub use data::Dataset;
pub use oracle::{sample_probs, ExpertOracle};
pub use run::{evaluate, mix_seed, run, Algo, EnvContext, RunOutcome, RunSpec};

/// Errors of `ovi-il`.
#[derive(Debug, thiserror::Error)]
pub enum IlError {
    #[error("environment: {0}")]
    Env(#[from] ovi_envs::EnvError),
    #[error("network: {0}")]
    Nn(#[from] ovi_nn::NnError),
    #[error("{0}")]
    Invalid(String),
}
