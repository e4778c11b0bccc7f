//! # ovi-lab — experiments, result files, statistics and plots
//!
//! Modules by job:
//! - [`sweep`]: imitation-learning sweeps — TOML specs embedding one [`ovi_il::IlConfig`],
//!   the plan, the resumable parallel runner (whose [`sweep::run_one`] also serves `ovi run`),
//!   the run record and `runs.jsonl`, shards and Slurm.
//! - [`report`]: a sweep directory's cells (mean ± SEM), markdown, figures and the paper's
//!   qualitative claims checked on the cells.
//! - [`paper`]: the paper's experiments — the three tabular reproductions and the presets of
//!   its Gymnasium figures.
//! - [`dataset`]: offline expert datasets in files (the authors' `torch.save`, ovi's JSON).
//! - [`expert`]: experts (files, SB3 zips, shipped) as the learners' oracle;
//!   [`reference`](mod@reference): the layout of the paper's reference files, in a directory the caller names.
//! - [`tabular`]: `ovi tabular run|evaluate|instance` on the user's MDP files.
//! - [`out`]: atomic writes, the summary schema and statistics, PNG/SVG plots.
//!
//! Library code takes every path as an argument. Results, records and plots are written
//! here (and by the CLI); weight files go through `ovi_nn::io`.

pub mod dataset;
pub mod expert;
pub mod out;
pub mod paper;
pub mod reference;
pub mod report;
pub mod sweep;
pub mod tabular;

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
    #[error(transparent)]
    Il(#[from] ovi_il::IlError),
    #[error("{0}")]
    Invalid(String),
}
