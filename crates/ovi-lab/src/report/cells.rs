//! `ovi report DIR [--compare CSV]`: aggregates every `runs.jsonl` below DIR (shards
//! included) into mean ± standard error per (env, algorithm, width, N), writes `report.csv`
//! (the schema of the authors' `paper-normalized-returns.csv`) and `report.json`, draws the
//! figures (PNG + SVG), and returns a markdown table — beside a reference table if given —
//! followed by the paper's qualitative claims checked on the cells ([`crate::il_claims`],
//! also written to `claims.csv`).

use crate::il_sweep::{read_records, Key, Record};
use crate::plot::{self, Figure, LineStyle, Series};
use crate::stats::mean_sem;
use crate::LabError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One aggregated cell, in the reference CSV's schema.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    pub env: String,
    /// Paper label: OVI, SPOIL, BC, DAgger.
    pub algorithm: String,
    pub width: usize,
    pub n_trajectories: usize,
    pub seeds: usize,
    pub mean_return: f64,
    pub normalized_mean: f64,
    pub normalized_sem: f64,
}

const HEADER: &str = "env,algorithm,width,n_trajectories,seeds,mean_return,normalized_mean,normalized_sem";

fn paper_algo(a: &str) -> String {
    ovi_il::Algo::parse(a)
        .map(|a| a.paper_name().to_string())
        .unwrap_or_else(|| a.to_string())
}

fn find_runs(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), LabError> {
    let rd = std::fs::read_dir(dir).map_err(|e| LabError::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            find_runs(&p, out)?;
        } else if p.file_name().is_some_and(|n| n == "runs.jsonl") {
            out.push(p);
        }
    }
    Ok(())
}

/// Every record below `dir`, one per key (a duplicate from overlapping shards is ignored).
pub fn load_records(dir: &Path) -> Result<Vec<Record>, LabError> {
    let mut files = Vec::new();
    find_runs(dir, &mut files)?;
    let mut by_key: BTreeMap<Key, Record> = BTreeMap::new();
    for f in files {
        for r in read_records(&f)? {
            by_key.entry(r.key()).or_insert(r);
        }
    }
    Ok(by_key.into_values().collect())
}

/// Mean ± SEM per (env, algorithm, width, N).
pub fn aggregate(records: &[Record]) -> Vec<CellRow> {
    let mut cells: BTreeMap<(String, String, usize, usize), Vec<&Record>> = BTreeMap::new();
    for r in records {
        cells
            .entry((r.env.clone(), paper_algo(&r.algo), r.width, r.n_traj))
            .or_default()
            .push(r);
    }
    cells
        .into_iter()
        .map(|((env, algorithm, width, n), rs)| {
            let norm: Vec<f64> = rs.iter().map(|r| r.normalized).collect();
            let (m, s) = mean_sem(&norm);
            CellRow {
                env,
                algorithm,
                width,
                n_trajectories: n,
                seeds: rs.len(),
                mean_return: rs.iter().map(|r| r.ret).sum::<f64>() / rs.len() as f64,
                normalized_mean: m,
                normalized_sem: s,
            }
        })
        .collect()
}

pub fn to_csv(rows: &[CellRow]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{},{},{}\n",
            r.env,
            r.algorithm,
            r.width,
            r.n_trajectories,
            r.seeds,
            r.mean_return,
            r.normalized_mean,
            r.normalized_sem
        );
    }
    s
}

/// Reads a table in the `paper-normalized-returns.csv` schema (columns found by name).
pub fn read_reference(path: &Path) -> Result<Vec<CellRow>, LabError> {
    let text = crate::io::read_text(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| LabError::Invalid(format!("{}: line 1: no column `{name}`", path.display())))
    };
    let (ce, ca, cw, cn, cs, cr, cm, cse) = (
        col("env")?,
        col("algorithm")?,
        col("width")?,
        col("n_trajectories")?,
        col("seeds")?,
        col("mean_return")?,
        col("normalized_mean")?,
        col("normalized_sem")?,
    );
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |c: usize| {
            LabError::Invalid(format!(
                "{}: line {}: bad value in column `{}`",
                path.display(),
                i + 2,
                header[c]
            ))
        };
        let get = |c: usize| f.get(c).copied().ok_or_else(|| bad(c));
        let num = |c: usize| get(c)?.parse::<f64>().map_err(|_| bad(c));
        let int = |c: usize| get(c)?.parse::<usize>().map_err(|_| bad(c));
        // "Pendulum-v1 (11 bins)" → "Pendulum-v1"; LunarLander-v2 → v3 below.
        let env = get(ce)?.split(" (").next().unwrap_or("").to_string();
        rows.push(CellRow {
            env: ovi_il::env_defaults(&env)
                .map(|d| d.id.to_string())
                .unwrap_or(env),
            algorithm: paper_algo(get(ca)?),
            width: int(cw)?,
            n_trajectories: int(cn)?,
            seeds: int(cs)?,
            mean_return: num(cr)?,
            normalized_mean: num(cm)?,
            normalized_sem: num(cse)?,
        });
    }
    Ok(rows)
}

/// The markdown table; with a reference, adds its columns and flags cells that differ by
/// more than two combined standard errors.
pub fn markdown(rows: &[CellRow], reference: Option<&[CellRow]>) -> String {
    let mut s = String::new();
    match reference {
        None => {
            s += "| env | algorithm | width | N | seeds | normalized (mean ± SEM) | mean return |\n|---|---|---|---|---|---|---|\n";
            for r in rows {
                s += &format!(
                    "| {} | {} | {} | {} | {} | {:.3} ± {:.3} | {:.1} |\n",
                    r.env,
                    r.algorithm,
                    r.width,
                    r.n_trajectories,
                    r.seeds,
                    r.normalized_mean,
                    r.normalized_sem,
                    r.mean_return
                );
            }
        }
        Some(refs) => {
            s += "| env | algorithm | width | N | seeds | ours (mean ± SEM) | reference (mean ± SEM) | diff / combined SE |\n|---|---|---|---|---|---|---|---|\n";
            for r in rows {
                let p = refs.iter().find(|p| {
                    p.env == r.env
                        && p.algorithm == r.algorithm
                        && p.width == r.width
                        && p.n_trajectories == r.n_trajectories
                });
                let (pc, dc) = match p {
                    Some(p) => {
                        let se = (r.normalized_sem.powi(2) + p.normalized_sem.powi(2)).sqrt();
                        let z = if se > 0.0 {
                            (r.normalized_mean - p.normalized_mean) / se
                        } else {
                            0.0
                        };
                        let flag = if z.abs() > 2.0 { " **>2σ**" } else { "" };
                        (
                            format!(
                                "{:.3} ± {:.3} (n={})",
                                p.normalized_mean, p.normalized_sem, p.seeds
                            ),
                            format!("{z:+.1}{flag}"),
                        )
                    }
                    None => ("—".to_string(), "—".to_string()),
                };
                s += &format!(
                    "| {} | {} | {} | {} | {} | {:.3} ± {:.3} | {} | {} |\n",
                    r.env,
                    r.algorithm,
                    r.width,
                    r.n_trajectories,
                    r.seeds,
                    r.normalized_mean,
                    r.normalized_sem,
                    pc,
                    dc
                );
            }
        }
    }
    s
}

fn algo_color(a: &str) -> usize {
    match a {
        "OVI" => 0,
        "SPOIL" => 2,
        "BC" => 1,
        "DAgger" => 3,
        _ => 7,
    }
}

/// Figures: per env, normalized return vs width at N = 10 (fig:size_scaling) when present;
/// per (env, width) with several N, normalized return vs N (a fig:gym panel). Reference
/// curves, when given, are dashed.
pub fn figures(
    rows: &[CellRow],
    reference: Option<&[CellRow]>,
    dir: &Path,
) -> Result<Vec<PathBuf>, LabError> {
    let mut written = Vec::new();
    let envs: Vec<String> = rows.iter().map(|r| r.env.clone()).fold(Vec::new(), |mut v, e| {
        if !v.contains(&e) {
            v.push(e);
        }
        v
    });
    let algos = ["OVI", "SPOIL", "BC", "DAgger"];
    let series_of = |src: &[CellRow], env: &str, algo: &str, by_width: bool, fixed: usize, dashed: bool| {
        let mut pts: Vec<(f64, f64, f64)> = src
            .iter()
            .filter(|r| {
                r.env == env
                    && r.algorithm == algo
                    && if by_width {
                        r.n_trajectories == fixed
                    } else {
                        r.width == fixed
                    }
            })
            .map(|r| {
                (
                    (if by_width { r.width } else { r.n_trajectories }) as f64,
                    r.normalized_mean,
                    r.normalized_sem,
                )
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Series {
            name: if dashed {
                format!("{algo} (paper)")
            } else {
                algo.to_string()
            },
            points: pts,
            style: if dashed {
                LineStyle::Dashed
            } else {
                LineStyle::Solid
            },
            color: algo_color(algo),
        }
    };
    for env in &envs {
        let tag = env.replace('-', "_");
        // Our curve and, when given, the reference's, per algorithm; empty curves dropped.
        let collect = |by_width: bool, fixed: usize| -> Vec<Series> {
            let mut series = Vec::new();
            for a in algos {
                series.push(series_of(rows, env, a, by_width, fixed, false));
                if let Some(p) = reference {
                    series.push(series_of(p, env, a, by_width, fixed, true));
                }
            }
            series.retain(|s| !s.points.is_empty());
            series
        };
        if rows.iter().any(|r| &r.env == env && r.n_trajectories == 10) {
            let series = collect(true, 10);
            let fig = Figure {
                title: format!("{env}: N = 10"),
                x_label: "learner width (units per layer)".into(),
                y_label: "normalized return".into(),
                log_x: true,
                series,
            };
            let stem = dir.join(format!("size_scaling_{tag}"));
            plot::save(&fig, &stem)?;
            written.push(stem.with_extension("png"));
        }
        let mut widths: Vec<usize> = rows.iter().filter(|r| &r.env == env).map(|r| r.width).collect();
        widths.sort();
        widths.dedup();
        for w in widths {
            let ns: BTreeMap<usize, ()> = rows
                .iter()
                .filter(|r| &r.env == env && r.width == w)
                .map(|r| (r.n_trajectories, ()))
                .collect();
            if ns.len() < 2 {
                continue;
            }
            let series = collect(false, w);
            let fig = Figure {
                title: format!("{env}: width {w}"),
                x_label: "N (expert trajectories / labelled rounds)".into(),
                y_label: "normalized return".into(),
                log_x: false,
                series,
            };
            let stem = dir.join(format!("gym_{tag}_w{w}"));
            plot::save(&fig, &stem)?;
            written.push(stem.with_extension("png"));
        }
    }
    Ok(written)
}

/// Everything `ovi report` does; returns the markdown table and the files written.
pub fn report(dir: &Path, compare: Option<&Path>) -> Result<(String, Vec<PathBuf>), LabError> {
    let records = load_records(dir)?;
    if records.is_empty() {
        return Err(LabError::Invalid(format!(
            "{}: no run records (runs.jsonl) found",
            dir.display()
        )));
    }
    let rows = aggregate(&records);
    let reference = compare.map(read_reference).transpose()?;
    let mut files = Vec::new();
    let csv = dir.join("report.csv");
    crate::io::write_atomic(&csv, to_csv(&rows).as_bytes())?;
    files.push(csv);
    let json = dir.join("report.json");
    crate::io::write_atomic(
        &json,
        serde_json::to_string_pretty(&rows).unwrap_or_default().as_bytes(),
    )?;
    files.push(json);
    let checks = crate::il_claims::check(&rows);
    if !checks.is_empty() {
        let claims = dir.join("claims.csv");
        crate::io::write_atomic(&claims, crate::il_claims::to_csv(&checks).as_bytes())?;
        files.push(claims);
    }
    let reference_checks = reference.as_deref().map(crate::il_claims::check);
    let md = markdown(&rows, reference.as_deref())
        + &crate::il_claims::markdown(&checks, reference_checks.as_deref());
    let mdp = dir.join("report.md");
    crate::io::write_atomic(&mdp, md.as_bytes())?;
    files.push(mdp);
    files.extend(figures(&rows, reference.as_deref(), dir)?);
    Ok((md, files))
}
