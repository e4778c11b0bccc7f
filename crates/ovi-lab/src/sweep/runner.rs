//! Running: [`run_one`] trains one learner and makes its record — the one run path of
//! `ovi run` ([`run_single`]) and of sweeps ([`run_sweep`]: plan, resume, one shared
//! [`EnvContext`] per env, parallel runs appending to `runs.jsonl` as they finish).

use crate::dataset::build_context;
use crate::expert::{default_expert, load_expert, ExpertAdapter};
use crate::reference::Reference;
use crate::sweep::lock::DirLock;
use crate::sweep::manifest::{self, sha256_hex, Manifest, PlannedCell, Settings};
use crate::sweep::plan::{self, Plan, PlannedRun};
use crate::sweep::progress::Progress;
use crate::sweep::record::{load_records, record_files, Record, RecordWriter};
use crate::sweep::spec::SweepSpec;
use crate::LabError;
use ovi_il::{EnvContext, IlConfig, IlError, RunSpec};
use rayon::prelude::*;
use rayon::ThreadPool;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One run of `spec` on `env` and its record (`wall_s`: the run, not the context).
pub fn run_one(
    env: &str,
    settings: &str,
    ctx: &EnvContext,
    expert: &ExpertAdapter,
    spec: &RunSpec,
    cfg: &IlConfig,
) -> Result<Record, IlError> {
    let t = Instant::now();
    let o = ovi_il::run(ctx, expert, spec, cfg)?;
    Ok(Record::from_outcome(
        env,
        settings,
        spec,
        ctx,
        o,
        t.elapsed().as_secs_f64(),
    ))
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
/// own N (`n_max = N`, raised to the env's paper N_max; a sweep sizes it for the largest N
/// its plan has for the env), then [`run_one`].
pub fn run_single(r: &SingleRun) -> Result<SingleRecord, LabError> {
    let (expert, source) = match r.expert {
        Some(f) => {
            let (env, e) = load_expert(f)?;
            if env != r.env {
                return Err(LabError::Invalid(format!("--expert is for {env}, not {}", r.env)));
            }
            (e, f.to_string())
        }
        None => (default_expert(r.env, r.reference)?, default_source(r.env)),
    };
    let settings = Settings {
        env: r.env.to_string(),
        n_max: 0,
        config: r.config.clone(),
        expert_sha256: expert_sha256(&expert)?,
        offline_dataset_sha256: dataset_sha256(&r.config.common)?,
        expert_source: source,
        expert_return: None,
    };
    let oracle = ExpertAdapter(expert);
    let t = Instant::now();
    let ctx = build_context(r.env, &oracle, Some(r.spec.n_traj), &r.config.common)?;
    let setup_s = t.elapsed().as_secs_f64();
    let settings = Settings {
        n_max: ctx.n_max,
        ..settings
    };
    let record = run_one(r.env, &settings.hash(), &ctx, &oracle, &r.spec, r.config)?;
    Ok(SingleRecord { record, setup_s })
}

fn expert_sha256(e: &ovi_expert::Expert) -> Result<String, LabError> {
    Ok(sha256_hex(&e.content_bytes()))
}

/// The hash of `common.offline_dataset`'s bytes, if set.
fn dataset_sha256(common: &ovi_il::CommonConfig) -> Result<Option<String>, LabError> {
    common
        .offline_dataset
        .as_deref()
        .map(|p| Ok(sha256_hex(&crate::out::io::read_bytes(p)?)))
        .transpose()
}

fn default_source(env: &str) -> String {
    if ovi_expert::Expert::shipped(env).is_ok() {
        "shipped".into()
    } else {
        "the paper's reference expert".into()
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
    /// Experts by canonical env id (others: the spec's `[experts]`, then [`default_expert`]).
    pub experts: BTreeMap<String, ovi_expert::Expert>,
    /// Where the paper's reference experts are, for envs without a shipped expert.
    pub reference: Option<Reference>,
    /// Remove the records and manifests below the output directory first.
    pub force_new: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            jobs: default_jobs(),
            shard: None,
            progress: false,
            experts: BTreeMap::new(),
            reference: None,
            force_new: false,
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

/// Runs every planned run of `specs` (this shard) not yet recorded below `out`, after
/// checking that the records there were made with the same settings.
pub fn run_sweep(specs: &[SweepSpec], out: &Path, opts: &SweepOptions) -> Result<SweepSummary, LabError> {
    for s in specs {
        s.validate()?;
    }
    create_results_dir(out)?;
    let _lock = DirLock::acquire(out)?;
    let plan = plan::plan(specs)?;
    let experts = sweep_experts(specs, &plan, opts)?;
    let mut settings = group_settings(&plan, &experts)?;
    let hashes: Vec<String> = settings.iter().map(Settings::hash).collect();
    if opts.force_new {
        clear_results(out)?;
    }
    let (records, notes) = load_records(out)?;
    for n in notes {
        eprintln!("note: {n}");
    }
    let (pending, skipped, conflicts) = plan::split_done(plan.shard(opts.shard), &records, &hashes);
    if !conflicts.is_empty() {
        return Err(conflict_error(out, &conflicts, &settings)?);
    }
    let summary = SweepSummary {
        planned: pending.len() + skipped,
        skipped,
        ran: pending.len(),
        records_path: out.join("runs.jsonl"),
    };
    write_manifest(out, specs, &plan, &settings, opts.shard)?;
    if pending.is_empty() {
        return Ok(summary);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| LabError::Invalid(format!("thread pool: {e}")))?;
    let contexts = build_contexts(&pool, &plan, &pending, &experts)?;
    for (g, s) in plan.groups.iter().zip(settings.iter_mut()) {
        s.expert_return = contexts.get(&g.context).map(|c| c.expert_return);
    }
    write_manifest(out, specs, &plan, &settings, opts.shard)?;
    let writer = RecordWriter::append(&summary.records_path)?;
    let pb = Progress::new(
        opts.progress,
        pending.len(),
        specs.first().map_or("", |s| &s.name),
    );
    let job = SweepJob {
        plan: &plan,
        hashes: &hashes,
        contexts: &contexts,
        experts: &experts,
        writer: &writer,
        pb: &pb,
    };
    let result = job.run(&pool, &pending);
    pb.finish_and_clear();
    result?;
    Ok(summary)
}

fn create_results_dir(out: &Path) -> Result<(), LabError> {
    if out.exists() && !out.is_dir() {
        return Err(LabError::Invalid(format!(
            "--out {}: is a file, not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| LabError::Io {
        path: out.display().to_string(),
        source: e,
    })
}

/// `--force-new`: removes the records and manifests below `out` (saying which).
fn clear_results(out: &Path) -> Result<(), LabError> {
    let manifests: Vec<_> = manifest::read_all(out)?
        .into_iter()
        .map(|(d, _)| d.join(manifest::MANIFEST))
        .collect();
    for f in record_files(out)?.into_iter().chain(manifests) {
        std::fs::remove_file(&f).map_err(|e| LabError::Io {
            path: f.display().to_string(),
            source: e,
        })?;
        eprintln!("--force-new: removed {}", f.display());
    }
    Ok(())
}

/// The settings of each group: its config, its context's N_max, its env's expert.
fn group_settings(plan: &Plan, experts: &BTreeMap<String, SweepExpert>) -> Result<Vec<Settings>, LabError> {
    plan.groups
        .iter()
        .map(|g| {
            Ok(Settings {
                env: g.env.clone(),
                n_max: plan.contexts[g.context].n_max,
                config: g.config.clone(),
                expert_source: experts[&g.env].source.clone(),
                expert_sha256: experts[&g.env].sha256.clone(),
                offline_dataset_sha256: dataset_sha256(&g.config.common)?,
                expert_return: None,
            })
        })
        .collect()
}

/// The error for records below `out` that have a planned run's key but other settings,
/// naming the fields that differ (from the manifests below `out`).
fn conflict_error(
    out: &Path,
    conflicts: &[(&PlannedRun, String)],
    settings: &[Settings],
) -> Result<LabError, LabError> {
    let old: BTreeMap<String, Settings> = manifest::read_all(out)?
        .into_iter()
        .flat_map(|(_, m)| m.settings)
        .collect();
    let (run, hash) = &conflicts[0];
    let new = &settings[run.group];
    let why = match old.get(hash) {
        Some(o) => format!("they differ in {}", manifest::differing_fields(o, new).join("; ")),
        None if hash.is_empty() => "they were made by an older ovi, which did not record settings".into(),
        None => format!("their settings ({hash}) are not in any manifest there"),
    };
    Ok(LabError::Invalid(format!(
        "{} already holds records made with other settings than this sweep's ({} of the planned runs, e.g. {} {} width {} N {} seed {}): {why}. Pass --force-new to start over (removing them) or another --out",
        out.display(),
        conflicts.len(),
        run.env,
        run.spec.algo,
        run.spec.width,
        run.spec.n_traj,
        run.spec.seed
    )))
}

/// Writes `out/manifest.json`, keeping the settings of an earlier manifest there (so the
/// records they made stay explained).
fn write_manifest(
    out: &Path,
    specs: &[SweepSpec],
    plan: &Plan,
    settings: &[Settings],
    shard: Option<(usize, usize)>,
) -> Result<(), LabError> {
    let mut by_hash: BTreeMap<String, Settings> =
        Manifest::read(out)?.map(|m| m.settings).unwrap_or_default();
    for s in settings {
        by_hash.insert(s.hash(), s.clone());
    }
    let cells = plan
        .cells()
        .into_iter()
        .map(|((env, algo, width, n_traj), (seeds, group))| PlannedCell {
            env,
            algo: algo.name().to_string(),
            width,
            n_traj,
            seeds,
            settings: settings[group].hash(),
        })
        .collect();
    let names = specs.iter().map(|s| s.name.clone()).collect();
    Manifest::new(names, plan.runs.len(), shard, by_hash, cells).write(out)
}

/// An env's expert, where it came from, and its content hash.
struct SweepExpert {
    oracle: ExpertAdapter,
    source: String,
    sha256: String,
}

/// The expert of each env: from the options, then the specs' `[experts]`, then the default.
fn sweep_experts(
    specs: &[SweepSpec],
    plan: &Plan,
    opts: &SweepOptions,
) -> Result<BTreeMap<String, SweepExpert>, LabError> {
    let mut experts = BTreeMap::new();
    for env in plan.groups.iter().map(|g| &g.env) {
        if experts.contains_key(env) {
            continue;
        }
        let (e, source) = if let Some(e) = opts.experts.get(env) {
            (e.clone(), "--expert".to_string())
        } else if let Some(p) = specs.iter().find_map(|s| s.expert_file(env)) {
            let e = load_expert(&format!("{env}={}", p.display()))?.1;
            (e, p.display().to_string())
        } else {
            (default_expert(env, opts.reference.as_ref())?, default_source(env))
        };
        let sha256 = expert_sha256(&e)?;
        let oracle = ExpertAdapter(e);
        experts.insert(
            env.clone(),
            SweepExpert {
                oracle,
                source,
                sha256,
            },
        );
    }
    Ok(experts)
}

/// The env contexts the pending runs use (each sized by the whole plan's N_max), built in
/// parallel and shared read-only by their runs.
fn build_contexts(
    pool: &ThreadPool,
    plan: &Plan,
    pending: &[&PlannedRun],
    experts: &BTreeMap<String, SweepExpert>,
) -> Result<BTreeMap<usize, EnvContext>, LabError> {
    let used: BTreeSet<usize> = pending.iter().map(|r| plan.groups[r.group].context).collect();
    let used: Vec<usize> = used.into_iter().collect();
    let contexts: Vec<Result<EnvContext, LabError>> = pool.install(|| {
        used.par_iter()
            .map(|&i| {
                let c = &plan.contexts[i];
                build_context(&c.env, &experts[&c.env].oracle, Some(c.n_max), &c.common)
                    .map_err(|e| LabError::Invalid(format!("{}: {e}", c.env)))
            })
            .collect()
    });
    used.into_iter().zip(contexts).map(|(i, c)| Ok((i, c?))).collect()
}

/// What the parallel run loop shares.
struct SweepJob<'a> {
    plan: &'a Plan,
    hashes: &'a [String],
    contexts: &'a BTreeMap<usize, EnvContext>,
    experts: &'a BTreeMap<String, SweepExpert>,
    writer: &'a RecordWriter,
    pb: &'a Progress,
}

impl SweepJob<'_> {
    /// Runs every pending run on the pool, writing each record as soon as it is made.
    fn run(&self, pool: &ThreadPool, pending: &[&PlannedRun]) -> Result<(), LabError> {
        pool.install(|| {
            // One run per rayon job (`with_max_len(1)`): by default rayon runs a chunk of
            // consecutive runs as one sequential job, which a thief cannot split, so the last
            // chunk kept one core busy while the other idled.
            pending.par_iter().with_max_len(1).try_for_each(|p| {
                let group = &self.plan.groups[p.group];
                let ctx = &self.contexts[&group.context];
                let expert = &self.experts[&p.env].oracle;
                let rec = run_one(&p.env, &self.hashes[p.group], ctx, expert, &p.spec, &group.config)
                    .map_err(|e| LabError::Invalid(format!("{} {:?}: {e}", p.env, p.spec)))?;
                self.writer.write(&rec)?;
                self.pb.inc(1);
                Ok(())
            })
        })
    }
}
