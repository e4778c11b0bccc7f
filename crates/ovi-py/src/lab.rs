//! `ovi.sweep` and `ovi.reproduce`: `ovi-lab`'s resumable sweep runner, the paper's presets
//! and the report, as `ovi sweep` and `ovi reproduce` run them.

use ovi_lab::paper::presets::{keep_envs_with_experts, preset};
use ovi_lab::reference::Reference;
use ovi_lab::sweep::{default_jobs, run_sweep, SweepOptions, SweepSpec};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn lab_err(e: ovi_lab::LabError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn options(jobs: Option<usize>, reference: Option<Reference>) -> PyResult<SweepOptions> {
    if jobs == Some(0) {
        return Err(PyValueError::new_err("jobs: must be ≥ 1"));
    }
    Ok(SweepOptions {
        jobs: jobs.unwrap_or_else(default_jobs),
        reference,
        ..SweepOptions::default()
    })
}

/// Runs the sweep spec `spec_toml` (its text; `origin` names it in errors) into `out`,
/// resuming what `out/runs.jsonl` already has. Returns `(planned, skipped, ran, records)`.
#[pyfunction]
#[pyo3(signature = (spec_toml, origin, out, jobs=None))]
pub fn sweep(
    py: Python<'_>,
    spec_toml: &str,
    origin: &str,
    out: PathBuf,
    jobs: Option<usize>,
) -> PyResult<(usize, usize, usize, String)> {
    let spec = SweepSpec::from_toml(spec_toml, origin).map_err(lab_err)?;
    let opts = options(jobs, None)?;
    let s = py
        .allow_threads(|| run_sweep(&[spec], &out, &opts))
        .map_err(lab_err)?;
    Ok((s.planned, s.skipped, s.ran, s.records_path.display().to_string()))
}

/// `(planned, skipped, report markdown, files written, notes)`.
type Reproduced = (usize, usize, String, Vec<String>, Vec<String>);

/// A Gym reproduction (`size-scaling`, `gym-grid`) as `ovi reproduce NAME` runs it: its
/// preset sweeps into `out`, then the report. `reference` is the directory of the paper's
/// reference files (experts for envs without a shipped one, the paper's table). Returns
/// `(planned, skipped, report markdown, files written, notes)`.
#[pyfunction]
#[pyo3(signature = (name, out, seeds=None, full=false, jobs=None, reference=None))]
pub fn reproduce(
    py: Python<'_>,
    name: &str,
    out: PathBuf,
    seeds: Option<usize>,
    full: bool,
    jobs: Option<usize>,
    reference: Option<PathBuf>,
) -> PyResult<Reproduced> {
    if seeds == Some(0) {
        return Err(PyValueError::new_err("seeds: must be ≥ 1"));
    }
    let mut specs = preset(name, seeds, full).map_err(lab_err)?;
    let reference = reference.map(Reference::new);
    let notes =
        keep_envs_with_experts(&mut specs, &BTreeMap::new(), reference.as_ref(), full).map_err(lab_err)?;
    let opts = options(jobs, reference.clone())?;
    let compare = reference.as_ref().and_then(|r| r.normalized_returns());
    py.allow_threads(|| {
        let s = run_sweep(&specs, &out, &opts)?;
        let (md, files) = ovi_lab::report::report(&out, compare.as_deref())?;
        Ok::<_, ovi_lab::LabError>((
            s.planned,
            s.skipped,
            md,
            files.iter().map(|f| f.display().to_string()).collect(),
            notes,
        ))
    })
    .map_err(lab_err)
}
