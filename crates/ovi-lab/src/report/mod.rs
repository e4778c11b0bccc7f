//! `ovi report DIR [--compare CSV]`: aggregates every `runs.jsonl` below DIR (shards
//! included) into [`cells`], writes `report.csv` and `report.json`, draws the [`figures`]
//! (PNG + SVG), and returns the [`markdown`] table — beside a reference table if given —
//! followed by the paper's qualitative [`claims`] checked on the cells (also `claims.csv`).
//! Claims depend on cells only; this module puts the pieces together.

pub mod cells;
pub mod claims;
pub mod figures;
pub mod markdown;

pub mod provenance;

use crate::out::io::write_atomic;
use crate::sweep::record::{load_records, Record};
use crate::LabError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Everything `ovi report` does: reads the records below `dir` (never modifying them),
/// writes the report files into `out` (default `dir`), and returns the markdown and the files
/// written.
pub fn report(
    dir: &Path,
    out: Option<&Path>,
    compare: Option<&Path>,
) -> Result<(String, Vec<PathBuf>), LabError> {
    let out = out.unwrap_or(dir);
    let (records, notes) = load_records(dir)?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    if records.is_empty() {
        return Err(LabError::Invalid(format!(
            "{}: no run records (runs.jsonl) found",
            dir.display()
        )));
    }
    refuse_mixed_settings(&records)?;
    let provenance = provenance::Provenance::read(dir, &records)?;
    let mut rows = cells::aggregate(&records);
    provenance.mark_planned(&mut rows);
    let reference = compare.map(cells::read_csv).transpose()?;
    let mut files = Vec::new();
    let csv = out.join("report.csv");
    write_atomic(&csv, cells::to_csv(&rows).as_bytes())?;
    files.push(csv);
    let json = out.join("report.json");
    write_atomic(
        &json,
        serde_json::to_string_pretty(&rows).unwrap_or_default().as_bytes(),
    )?;
    files.push(json);
    let checks = claims::check(&rows);
    if !checks.is_empty() {
        let claims = out.join("claims.csv");
        write_atomic(&claims, claims::to_csv(&checks).as_bytes())?;
        files.push(claims);
    }
    let reference_checks = reference.as_deref().map(claims::check);
    let md = provenance.markdown(&notes)
        + &markdown::markdown(&rows, reference.as_deref())
        + &provenance.completeness(&rows)
        + &claims::markdown(&checks, reference_checks.as_deref());
    let mdp = out.join("report.md");
    write_atomic(&mdp, md.as_bytes())?;
    files.push(mdp);
    files.extend(figures::figures(&rows, reference.as_deref(), out)?);
    Ok((md, files))
}

/// A cell's records must come from one settings group: refuses a directory that mixes
/// records of the same cell made with different settings.
fn refuse_mixed_settings(records: &[Record]) -> Result<(), LabError> {
    let mut by_cell: BTreeMap<(&str, &str, usize, usize), &str> = BTreeMap::new();
    for r in records {
        let cell = (r.env.as_str(), r.algo.as_str(), r.width, r.n_traj);
        match by_cell.insert(cell, &r.settings) {
            Some(other) if other != r.settings => {
                return Err(LabError::Invalid(format!(
                    "{} {} width {} N {}: records made with different settings ({other:?} and {:?}) are mixed here; report each results directory on its own",
                    r.env, r.algo, r.width, r.n_traj, r.settings
                )));
            }
            _ => {}
        }
    }
    Ok(())
}
