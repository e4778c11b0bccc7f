//! # ovi-lab — experiments, result files, statistics and plots
//!
//! Key pieces:
//! - [`synthetic`]: the paper's tabular experiments (`lower-bound` = fig:exp1,
//!   `dagger-vs-ovi` = fig:section4_experiments) and `offline-scaling` (beyond the paper).
//! - [`tabular_cmd`]: `ovi tabular run|evaluate|instance` on user MDP files.
//! - [`il_spec`], [`il_sweep`], [`il_report`], [`il_claims`]: imitation-learning sweeps (TOML
//!   specs, the resumable parallel runner), their reports and figures, and the paper's
//!   qualitative claims checked on a report.
//! - [`stats`]: [`stats::Summary`] (`summary.json` / `summary.csv`), means and standard errors.
//! - [`plot`]: PNG and SVG line plots with an embedded font.
//! - [`io`]: atomic writes (temporary file, then rename).
//!
//! This is the only library crate that touches the file system.

pub mod il_claims;
pub mod il_expert;
pub mod il_report;
pub mod il_spec;
pub mod il_sweep;
pub mod io;
pub mod plot;
pub mod stats;
pub mod synthetic;
pub mod tabular_cmd;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum LabError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Tabular {
        path: String,
        #[source]
        source: ovi_tabular::TabularError,
    },
    #[error("plot {path}: {message}")]
    Plot { path: String, message: String },
    #[error("{0}")]
    Invalid(String),
}
