//! The report's markdown table: our cells alone, or beside a reference table's with the
//! difference in combined standard errors (flagged beyond two).

use crate::report::cells::CellRow;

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
