//! `ovi-il`: imitation learning with small networks over any [`ovi_envs::Env`] and any
//! [`ExpertOracle`] — the learners of the paper's Gymnasium experiments (`fig:size_scaling`,
//! `fig:gym`).
//!
//! Read an algorithm in `algos/` beside its paper label: `algos/ovi.rs` (`alg:approximateOVI`),
//! `algos/spoil.rs`, `algos/bc.rs`, `algos/dagger.rs`. They are written over shared pieces:
//! - [`EnvContext`] (`context`): the per-environment facts every run shares — the measured
//!   expert return and episode length (τ_E) and the offline expert dataset, whose prefixes
//!   serve every budget N;
//! - `collect`: learner roll-outs labelled by the expert (OVI's and DAgger's data);
//! - `learner`: the policy and Q networks and their update steps (the Q step, the policy step
//!   towards a [`PolicyStep`] target, the cross-entropy fit to labels);
//! - [`Dataset`], [`ExpertOracle`], and [`IlConfig`] (every hyperparameter with its source).
//!
//! [`train`] checks a [`RunSpec`] and its [`IlConfig`] and dispatches to the algorithm; [`run`]
//! also evaluates the trained [`Policy`]. Each run is single-threaded
//! and deterministic: the same context, spec and config give bit-identical outcomes, so sweeps
//! may run runs on any number of threads.

mod algo;
mod algos;
mod collect;
pub mod config;
mod context;
mod data;
mod learner;
mod oracle;
mod run;

pub use algo::{Algo, UnknownAlgo};
pub use algos::{Policy, Trained};
pub use config::{
    env_defaults, env_defaults_for, BcConfig, CommonConfig, DaggerConfig, EnvDefaults, IlConfig, OfflineSeed,
    OviConfig, PolicyStep, ProtocolName, SpoilConfig, StepOrder, PAPER_ENVS,
};
pub use context::{
    evaluate, evaluate_env, mix_seed, registry_factory, EnvContext, EnvFactory, Interrupt, OfflineDraw,
    Protocol,
};
pub use data::Dataset;
pub use oracle::{sample_probs, ExpertOracle};
pub use run::{run, train, train_and_evaluate, RunOutcome, RunSpec, MAX_WIDTH};

/// Errors of `ovi-il`.
#[derive(Debug, thiserror::Error)]
pub enum IlError {
    #[error("environment: {0}")]
    Env(#[from] ovi_envs::EnvError),
    #[error("network: {0}")]
    Nn(#[from] ovi_nn::NnError),
    /// A configuration field out of range; `field` is its dotted name (`ovi.q_lr`).
    #[error("{field}: {message}")]
    Config { field: String, message: String },
    #[error("{0}")]
    Invalid(String),
    /// The run's interrupt hook stopped it (e.g. Ctrl-C in Python).
    #[error("interrupted: {0}")]
    Interrupted(String),
}
