//! Running imitation-learning sweeps: parallel runs, one JSON line per finished run in
//! `runs.jsonl` (appended and flushed at once), resume that skips finished keys and drops a
//! torn last line, `--shard i/n`, and a Slurm array script.

use crate::il_expert::{default_expert, ExpertAdapter};
use crate::il_spec::{PlannedRun, SweepSpec};
use crate::LabError;
use indicatif::{ProgressBar, ProgressStyle};
use ovi_il::{run, EnvContext, IlConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// One finished run: the JSON line of `runs.jsonl`. Everything but `wall_s` is a pure
/// function of (spec, seed, expert), so records are byte-identical across `--jobs`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub env: String,
    pub algo: String,
    pub width: usize,
    pub n_traj: usize,
    pub seed: u64,
    #[serde(rename = "return")]
    pub ret: f64,
    pub normalized: f64,
    /// R_E used for `normalized` (the expert's measured deterministic return).
    pub expert_return: f64,
    /// τ_E = ⌊N × mean expert episode length⌋.
    pub tau_e: usize,
    /// Expert labels obtained by interaction.
    pub expert_queries: usize,
    /// Offline expert samples used.
    pub offline_samples: usize,
    /// Learner env steps during data collection (evaluation excluded).
    pub env_steps: usize,
    pub dataset_size: usize,
    pub eval_returns: Vec<f64>,
    pub wall_s: f64,
}

pub type Key = (String, String, usize, usize, u64);

impl Record {
    /// The record of one finished run of `spec` on `env` (wall time of the run itself,
    /// not of building the env's context, which sweeps share between runs).
    pub fn from_outcome(
        env: &str,
        spec: &ovi_il::RunSpec,
        ctx: &EnvContext,
        o: ovi_il::RunOutcome,
        wall_s: f64,
    ) -> Record {
        Record {
            env: env.to_string(),
            algo: spec.algo.name().to_string(),
            width: spec.width,
            n_traj: spec.n_traj,
            seed: spec.seed,
            ret: o.ret,
            normalized: o.normalized,
            expert_return: ctx.expert_return,
            tau_e: ctx.tau_e(spec.n_traj),
            expert_queries: o.expert_queries,
            offline_samples: o.offline_samples,
            env_steps: o.env_steps,
            dataset_size: o.dataset_size,
            eval_returns: o.eval_returns,
            wall_s,
        }
    }

    pub fn key(&self) -> Key {
        (
            self.env.clone(),
            self.algo.clone(),
            self.width,
            self.n_traj,
            self.seed,
        )
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Worker threads (each run is single-threaded).
    pub jobs: usize,
    /// `(i, n)`: run only the runs whose index in the plan is ≡ i (mod n).
    pub shard: Option<(usize, usize)>,
    pub progress: bool,
    /// Experts by canonical env id (others: [`default_expert`]).
    pub experts: BTreeMap<String, ovi_expert::Expert>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            jobs: default_jobs(),
            shard: None,
            progress: false,
            experts: BTreeMap::new(),
        }
    }
}

pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Parses `i/n` (0 ≤ i < n).
pub fn parse_shard(s: &str) -> Result<(usize, usize), LabError> {
    let bad = || LabError::Invalid(format!("--shard {s:?}: expected i/n with 0 ≤ i < n"));
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Reads `runs.jsonl`, dropping (and truncating away) a torn last line: one without its
/// newline or that does not parse. A bad line elsewhere is an error naming its number.
pub fn read_records(path: &Path) -> Result<Vec<Record>, LabError> {
    let io = |e: std::io::Error| LabError::Io {
        path: path.display().to_string(),
        source: e,
    };
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(e)),
    };
    let mut records = Vec::new();
    let mut pos = 0usize;
    let mut lineno = 0usize;
    while pos < text.len() {
        lineno += 1;
        let end = text[pos..].iter().position(|&b| b == b'\n').map(|i| pos + i);
        let line = &text[pos..end.unwrap_or(text.len())];
        let parsed = std::str::from_utf8(line)
            .ok()
            .and_then(|l| serde_json::from_str::<Record>(l).ok());
        let last = end.is_none_or(|e| e + 1 == text.len());
        match (parsed, end) {
            (Some(r), Some(e)) => {
                records.push(r);
                pos = e + 1;
            }
            _ if last => {
                // Torn last line (killed mid-write): drop it so that run is redone.
                let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io)?;
                f.set_len(pos as u64).map_err(io)?;
                eprintln!("{}: dropped a torn last line (line {lineno})", path.display());
                break;
            }
            _ => {
                return Err(LabError::Invalid(format!(
                    "{}: line {lineno} is not a run record",
                    path.display()
                )));
            }
        }
    }
    Ok(records)
}

/// What [`run_sweep`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSummary {
    pub planned: usize,
    pub skipped: usize,
    pub ran: usize,
    pub records_path: PathBuf,
}

/// Runs every planned run of `specs` (this shard) not yet in `out/runs.jsonl`.
pub fn run_sweep(specs: &[SweepSpec], out: &Path, opts: &SweepOptions) -> Result<SweepSummary, LabError> {
    for s in specs {
        s.validate()?;
    }
    std::fs::create_dir_all(out).map_err(|e| LabError::Io {
        path: out.display().to_string(),
        source: e,
    })?;
    let mut plan: Vec<(PlannedRun, IlConfig)> = Vec::new();
    for s in specs {
        let cfg = s.config();
        plan.extend(s.plan().into_iter().map(|p| (p, cfg.clone())));
    }
    let planned_total = plan.len();
    if let Some((i, n)) = opts.shard {
        plan = plan
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % n == i)
            .map(|(_, p)| p)
            .collect();
    }
    let path = out.join("runs.jsonl");
    let done: BTreeSet<Key> = read_records(&path)?.iter().map(Record::key).collect();
    let planned = plan.len();
    let pending: Vec<(PlannedRun, IlConfig)> = plan
        .into_iter()
        .filter(|(p, _)| !done.contains(&p.key()))
        .collect();
    let skipped = planned - pending.len();
    let summary = SweepSummary {
        planned,
        skipped,
        ran: pending.len(),
        records_path: path.clone(),
    };
    if pending.is_empty() {
        return Ok(summary);
    }
    let _ = planned_total;
    // Experts: spec tables, then options, then the defaults.
    let mut experts: BTreeMap<String, ExpertAdapter> = BTreeMap::new();
    let mut n_max: BTreeMap<String, usize> = BTreeMap::new();
    // Per env: how its offline data is collected (the `[common]` table: subsampling f,
    // trajectories' worth of steps, collection seed).
    let mut collection: BTreeMap<String, ovi_il::CommonConfig> = BTreeMap::new();
    for (p, cfg) in &pending {
        let m = n_max.entry(p.env.clone()).or_insert(0);
        *m = (*m).max(p.spec.n_traj);
        collection.insert(p.env.clone(), cfg.common.clone());
    }
    for env in n_max.keys() {
        let from_spec = specs.iter().find_map(|s| {
            s.experts.get(env).or_else(|| {
                s.experts
                    .iter()
                    .find(|(k, _)| ovi_il::env_defaults(k).map(|d| d.id) == Some(env.as_str()))
                    .map(|(_, v)| v)
            })
        });
        let e = if let Some(e) = opts.experts.get(env) {
            e.clone()
        } else if let Some(p) = from_spec {
            crate::il_expert::load_expert(&format!("{env}={}", p.display()))?.1
        } else {
            default_expert(env)?
        };
        experts.insert(env.clone(), ExpertAdapter(e));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| LabError::Invalid(format!("thread pool: {e}")))?;
    let envs: Vec<String> = n_max.keys().cloned().collect();
    let contexts: Vec<Result<EnvContext, LabError>> = pool.install(|| {
        envs.par_iter()
            .map(|env| {
                EnvContext::build(env, &experts[env], Some(n_max[env]), &collection[env])
                    .map_err(|e| LabError::Invalid(format!("{env}: {e}")))
            })
            .collect()
    });
    let mut ctx: BTreeMap<String, EnvContext> = BTreeMap::new();
    for (env, c) in envs.into_iter().zip(contexts) {
        ctx.insert(env, c?);
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| LabError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
    let file = Mutex::new(file);
    let pb = if opts.progress {
        let pb = ProgressBar::new(pending.len() as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
            )
            .expect("static template"),
        );
        pb.set_prefix(specs.first().map(|s| s.name.clone()).unwrap_or_default());
        pb
    } else {
        ProgressBar::hidden()
    };
    let result: Result<(), LabError> = pool.install(|| {
        // One run per rayon job (`with_max_len(1)`): by default rayon runs a chunk of
        // consecutive runs as one sequential job, which a thief cannot split, so the last
        // chunk kept one core busy while the other idled — the 50-seed gym grid ended with
        // ≈ 20 min on one core (its last chunk: Pendulum width-64 N = 15 runs, ~21 s each).
        pending.par_iter().with_max_len(1).try_for_each(|(p, cfg)| {
            let t = Instant::now();
            let c = &ctx[&p.env];
            let o = run(c, &experts[&p.env], &p.spec, cfg)
                .map_err(|e| LabError::Invalid(format!("{} {:?}: {e}", p.env, p.spec)))?;
            let rec = Record::from_outcome(&p.env, &p.spec, c, o, t.elapsed().as_secs_f64());
            let mut line = serde_json::to_string(&rec).map_err(|e| LabError::Invalid(e.to_string()))?;
            line.push('\n');
            {
                let mut f = file.lock().unwrap_or_else(|e| e.into_inner());
                // One write call per line, then flush: a kill leaves at most one torn line.
                f.write_all(line.as_bytes())
                    .and_then(|_| f.flush())
                    .map_err(|e| LabError::Io {
                        path: path.display().to_string(),
                        source: e,
                    })?;
            }
            pb.inc(1);
            Ok(())
        })
    });
    pb.finish_and_clear();
    result?;
    Ok(summary)
}

/// A Slurm array script running shard `$SLURM_ARRAY_TASK_ID` of `shards` per task, each
/// into its own directory `out/shard-<i>` (merge with `ovi report out`, which reads every
/// `runs.jsonl` below it).
pub fn slurm_script(
    spec_path: &Path,
    out: &Path,
    shards: usize,
    cpus: usize,
    time: &str,
    ovi_bin: &str,
) -> String {
    format!(
        "#!/bin/bash\n\
#SBATCH --job-name=ovi-sweep\n\
#SBATCH --array=0-{last}\n\
#SBATCH --cpus-per-task={cpus}\n\
#SBATCH --time={time}\n\
#SBATCH --output={out}/slurm-%A_%a.log\n\
# Generated by `ovi sweep slurm`. Each array task runs one shard of the grid; a task that\n\
# is killed and resubmitted resumes where it stopped.\n\
set -euo pipefail\n\
{ovi_bin} sweep {spec} --out {out}/shard-$SLURM_ARRAY_TASK_ID --jobs {cpus} --shard $SLURM_ARRAY_TASK_ID/{shards}\n\
# After all tasks: {ovi_bin} report {out}\n",
        last = shards.saturating_sub(1),
        spec = spec_path.display(),
        out = out.display(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(seed: u64) -> Record {
        Record {
            env: "CartPole-v1".into(),
            algo: "bc".into(),
            width: 4,
            n_traj: 1,
            seed,
            ret: 10.0,
            normalized: 0.1,
            expert_return: 500.0,
            tau_e: 500,
            expert_queries: 0,
            offline_samples: 20,
            env_steps: 0,
            dataset_size: 20,
            eval_returns: vec![10.0],
            wall_s: 0.5,
        }
    }

    #[test]
    fn torn_last_line_is_dropped_and_truncated() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("runs.jsonl");
        let good: String = [rec(0), rec(1)]
            .iter()
            .map(|r| serde_json::to_string(r).unwrap() + "\n")
            .collect();
        let torn = serde_json::to_string(&rec(2)).unwrap();
        std::fs::write(&p, format!("{good}{}", &torn[..torn.len() / 2])).unwrap();
        let rs = read_records(&p).unwrap();
        assert_eq!(rs, vec![rec(0), rec(1)]);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), good);
        // A clean file reads back unchanged.
        assert_eq!(read_records(&p).unwrap().len(), 2);
    }

    #[test]
    fn a_bad_middle_line_is_an_error_naming_it() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("runs.jsonl");
        let line = serde_json::to_string(&rec(0)).unwrap();
        std::fs::write(&p, format!("{line}\ngarbage\n{line}\n")).unwrap();
        let e = read_records(&p).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("1/4").unwrap(), (1, 4));
        assert!(parse_shard("4/4").is_err());
        assert!(parse_shard("0/0").is_err());
        assert!(parse_shard("x").is_err());
    }

    #[test]
    fn slurm_script_uses_shards() {
        let s = slurm_script(Path::new("spec.toml"), Path::new("out"), 8, 2, "01:00:00", "ovi");
        assert!(s.contains("--array=0-7"));
        assert!(s.contains("--shard $SLURM_ARRAY_TASK_ID/8"));
    }
}
