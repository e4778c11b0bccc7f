//! The report's figures: normalized return against width at N = 10 (fig:size_scaling) and
//! against N per width (fig:gym panels), with a reference table's curves dashed.

use crate::out::plot::{self, Figure, LineStyle, Series};
use crate::report::cells::CellRow;
use crate::LabError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
