//! Running: [`run_one`] trains one learner and makes its record — the one run path of
//! `ovi run` ([`run_single`]) and of sweeps ([`run_sweep`]: plan, resume, one shared
//! [`EnvContext`] per env, parallel runs appending to `runs.jsonl` as they finish).

use crate::expert::{default_expert, load_expert, ExpertAdapter};
use crate::reference::Reference;
use crate::sweep::plan::{self, PlannedRun};
use crate::sweep::record::{Record, RecordWriter};
use crate::sweep::spec::SweepSpec;
use crate::LabError;
use indicatif::{ProgressBar, ProgressStyle};
use ovi_il::{CommonConfig, EnvContext, IlConfig, IlError, RunSpec};
use rayon::prelude::*;
use rayon::ThreadPool;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One run of `spec` on `env` and its record (`wall_s`: the run, not the context).
pub fn run_one(
    env: &str,
    ctx: &EnvContext,
    expert: &ExpertAdapter,
    spec: &RunSpec,
    cfg: &IlConfig,
) -> Result<Record, IlError> {
    let t = Instant::now();
    let o = ovi_il::run(ctx, expert, spec, cfg)?;
    Ok(Record::from_outcome(env, spec, ctx, o, t.elapsed().as_secs_f64()))
}

/// What `ovi run` runs: one spec on one env.
#[derive(Clone, Debug)]
pub struct SingleRun<'a> {
    /// Canonical env id.
    pub env: &'a str,
    pub spec: RunSpec,
    /// `FILE` or `ENV=FILE` (see [`load_expert`]); `None`: [`default_expert`].
    pub expert: Option<&'a str>,
    pub config: &'a IlConfig,
    /// Where the paper's reference experts are, for envs without a shipped expert.
    pub reference: Option<&'a Reference>,
}

/// The record of a single run and the time its set-up took (measuring the expert and
/// collecting the offline dataset, which a sweep does once per env and `wall_s` excludes).
#[derive(Clone, Debug)]
pub struct SingleRecord {
    pub record: Record,
    pub setup_s: f64,
}

/// `ovi run`: the expert, the env's context with the offline dataset sized for this run's
/// own N (`n_max = N`; a sweep sizes it for the largest N of its runs), then [`run_one`].
pub fn run_single(r: &SingleRun) -> Result<SingleRecord, LabError> {
    let expert = match r.expert {
        Some(f) => {
            let (env, e) = load_expert(f)?;
            if env != r.env {
                return Err(LabError::Invalid(format!("--expert is for {env}, not {}", r.env)));
            }
            e
        }
        None => default_expert(r.env, r.reference)?,
    };
    let oracle = ExpertAdapter(expert);
    let t = Instant::now();
    let ctx = EnvContext::build(r.env, &oracle, Some(r.spec.n_traj), &r.config.common)?;
    let setup_s = t.elapsed().as_secs_f64();
    let record = run_one(r.env, &ctx, &oracle, &r.spec, r.config)?;
    Ok(SingleRecord { record, setup_s })
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Worker threads (each run is single-threaded).
    pub jobs: usize,
    /// `(i, n)`: run only the runs whose index in the plan is ≡ i (mod n).
    pub shard: Option<(usize, usize)>,
    pub progress: bool,
    /// Experts by canonical env id (others: the spec's `[experts]`, then [`default_expert`]).
    pub experts: BTreeMap<String, ovi_expert::Expert>,
    /// Where the paper's reference experts are, for envs without a shipped expert.
    pub reference: Option<Reference>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            jobs: default_jobs(),
            shard: None,
            progress: false,
            experts: BTreeMap::new(),
            reference: None,
        }
    }
}

pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// What [`run_sweep`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSummary {
    pub planned: usize,
    pub skipped: usize,
    pub ran: usize,
    pub records_path: PathBuf,
}

type Pending = Vec<(PlannedRun, IlConfig)>;

/// Runs every planned run of `specs` (this shard) not yet in `out/runs.jsonl`.
pub fn run_sweep(specs: &[SweepSpec], out: &Path, opts: &SweepOptions) -> Result<SweepSummary, LabError> {
    for s in specs {
        s.validate()?;
    }
    std::fs::create_dir_all(out).map_err(|e| LabError::Io {
        path: out.display().to_string(),
        source: e,
    })?;
    let records_path = out.join("runs.jsonl");
    let (pending, skipped) = plan::pending(plan::plan(specs, opts.shard), &records_path)?;
    let summary = SweepSummary {
        planned: pending.len() + skipped,
        skipped,
        ran: pending.len(),
        records_path,
    };
    if pending.is_empty() {
        return Ok(summary);
    }
    let setups = env_setups(&pending);
    let experts = sweep_experts(specs, setups.keys(), opts)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| LabError::Invalid(format!("thread pool: {e}")))?;
    let contexts = build_contexts(&pool, &setups, &experts)?;
    let writer = RecordWriter::append(&summary.records_path)?;
    let pb = progress_bar(opts.progress, pending.len(), specs);
    let result = run_pending(&pool, &pending, &contexts, &experts, &writer, &pb);
    pb.finish_and_clear();
    result?;
    Ok(summary)
}

/// Per env: the largest N of its pending runs (the offline dataset is collected for it and
/// budget N uses its first N/N_max) and how the offline data is collected (the `[common]`
/// table of the env's last pending run: subsampling f, trajectories' worth, seed).
fn env_setups(pending: &Pending) -> BTreeMap<String, (usize, CommonConfig)> {
    let mut setups: BTreeMap<String, (usize, CommonConfig)> = BTreeMap::new();
    for (p, cfg) in pending {
        let s = setups
            .entry(p.env.clone())
            .or_insert_with(|| (0, cfg.common.clone()));
        s.0 = s.0.max(p.spec.n_traj);
        s.1 = cfg.common.clone();
    }
    setups
}

/// The expert of each env: from the options, then the specs' `[experts]`, then the default.
fn sweep_experts<'a>(
    specs: &[SweepSpec],
    envs: impl Iterator<Item = &'a String>,
    opts: &SweepOptions,
) -> Result<BTreeMap<String, ExpertAdapter>, LabError> {
    let mut experts = BTreeMap::new();
    for env in envs {
        let e = if let Some(e) = opts.experts.get(env) {
            e.clone()
        } else if let Some(p) = specs.iter().find_map(|s| s.expert_file(env)) {
            load_expert(&format!("{env}={}", p.display()))?.1
        } else {
            default_expert(env, opts.reference.as_ref())?
        };
        experts.insert(env.clone(), ExpertAdapter(e));
    }
    Ok(experts)
}

/// One [`EnvContext`] per env, built in parallel, shared read-only by the env's runs.
fn build_contexts(
    pool: &ThreadPool,
    setups: &BTreeMap<String, (usize, CommonConfig)>,
    experts: &BTreeMap<String, ExpertAdapter>,
) -> Result<BTreeMap<String, EnvContext>, LabError> {
    let envs: Vec<(&String, &(usize, CommonConfig))> = setups.iter().collect();
    let contexts: Vec<Result<EnvContext, LabError>> = pool.install(|| {
        envs.par_iter()
            .map(|(env, (n_max, common))| {
                EnvContext::build(env, &experts[*env], Some(*n_max), common)
                    .map_err(|e| LabError::Invalid(format!("{env}: {e}")))
            })
            .collect()
    });
    envs.into_iter()
        .zip(contexts)
        .map(|((env, _), c)| Ok((env.clone(), c?)))
        .collect()
}

fn progress_bar(show: bool, len: usize, specs: &[SweepSpec]) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
    {
        pb.set_style(style);
    }
    pb.set_prefix(specs.first().map(|s| s.name.clone()).unwrap_or_default());
    pb
}

/// Runs every pending run on the pool, writing each record as soon as it is made.
fn run_pending(
    pool: &ThreadPool,
    pending: &Pending,
    contexts: &BTreeMap<String, EnvContext>,
    experts: &BTreeMap<String, ExpertAdapter>,
    writer: &RecordWriter,
    pb: &ProgressBar,
) -> Result<(), LabError> {
    pool.install(|| {
        // One run per rayon job (`with_max_len(1)`): by default rayon runs a chunk of
        // consecutive runs as one sequential job, which a thief cannot split, so the last
        // chunk kept one core busy while the other idled.
        pending.par_iter().with_max_len(1).try_for_each(|(p, cfg)| {
            let rec = run_one(&p.env, &contexts[&p.env], &experts[&p.env], &p.spec, cfg)
                .map_err(|e| LabError::Invalid(format!("{} {:?}: {e}", p.env, p.spec)))?;
            writer.write(&rec)?;
            pb.inc(1);
            Ok(())
        })
    })
}
