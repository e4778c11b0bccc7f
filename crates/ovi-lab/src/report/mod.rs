//! `ovi report DIR [--compare CSV]`: aggregates every `runs.jsonl` below DIR (shards
//! included) into [`cells`], writes `report.csv` and `report.json`, draws the [`figures`]
//! (PNG + SVG), and returns the [`markdown`] table — beside a reference table if given —
//! followed by the paper's qualitative [`claims`] checked on the cells (also `claims.csv`).
//! Claims depend on cells only; this module puts the pieces together.

pub mod cells;
pub mod claims;
pub mod figures;
pub mod markdown;

use crate::out::io::write_atomic;
use crate::sweep::record::load_records;
use crate::LabError;
use std::path::{Path, PathBuf};

/// Everything `ovi report` does; returns the markdown table and the files written.
pub fn report(dir: &Path, compare: Option<&Path>) -> Result<(String, Vec<PathBuf>), LabError> {
    let records = load_records(dir)?;
    if records.is_empty() {
        return Err(LabError::Invalid(format!(
            "{}: no run records (runs.jsonl) found",
            dir.display()
        )));
    }
    let rows = cells::aggregate(&records);
    let reference = compare.map(cells::read_csv).transpose()?;
    let mut files = Vec::new();
    let csv = dir.join("report.csv");
    write_atomic(&csv, cells::to_csv(&rows).as_bytes())?;
    files.push(csv);
    let json = dir.join("report.json");
    write_atomic(
        &json,
        serde_json::to_string_pretty(&rows).unwrap_or_default().as_bytes(),
    )?;
    files.push(json);
    let checks = claims::check(&rows);
    if !checks.is_empty() {
        let claims = dir.join("claims.csv");
        write_atomic(&claims, claims::to_csv(&checks).as_bytes())?;
        files.push(claims);
    }
    let reference_checks = reference.as_deref().map(claims::check);
    let md = markdown::markdown(&rows, reference.as_deref())
        + &claims::markdown(&checks, reference_checks.as_deref());
    let mdp = dir.join("report.md");
    write_atomic(&mdp, md.as_bytes())?;
    files.push(mdp);
    files.extend(figures::figures(&rows, reference.as_deref(), dir)?);
    Ok((md, files))
}
