//! `ovi run | sweep | report` and the Gym reproductions (`size-scaling`, `gym-grid`).

use crate::limits::{usize_in, MAX_N_TRAJ};
use crate::output;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use ovi_il::{Algo, IlConfig, RunSpec};
use ovi_lab::expert::load_experts;
use ovi_lab::paper::presets::{keep_envs_with_experts, preset, PRESETS};
use ovi_lab::reference::Reference;
use ovi_lab::sweep::{
    default_jobs, parse_shard, read_config, run_single, run_sweep, write_slurm, SingleRun, SlurmRequest,
    SweepOptions, SweepSpec,
};
use std::path::PathBuf;

/// Where the paper's reference files are looked for by default (relative to the working
/// directory): the authors' SB3 experts in `experts/` (used for an env without a shipped
/// expert) and `paper-normalized-returns.csv` (the table `ovi reproduce` compares against).
/// Nothing is required to be there.
pub const DEFAULT_REFERENCE_DIR: &str = "../shared/reference";

pub fn reference() -> Reference {
    Reference::new(DEFAULT_REFERENCE_DIR)
}

#[derive(Args)]
pub struct RunArgs {
    /// Gymnasium id: CartPole-v1, Acrobot-v1, LunarLander-v3, Pendulum-v1.
    #[arg(long)]
    env: String,
    /// ovi, spoil, bc or dagger (any case).
    #[arg(long)]
    algo: Algo,
    /// Hidden units per layer of the learner (1..=4096).
    #[arg(long, default_value_t = 64, value_parser = usize_in::<1, { ovi_il::MAX_WIDTH }>)]
    width: usize,
    /// N: expert trajectories (bc, spoil) or labelled rounds (ovi, dagger); 1..=10,000.
    #[arg(long = "n-traj", default_value_t = 10, value_parser = usize_in::<1, MAX_N_TRAJ>)]
    n_traj: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Expert: an ovi expert file or an SB3 zip (ENV=FILE if the name does not tell the env).
    #[arg(long)]
    expert: Option<String>,
    /// Hyperparameters as TOML tables ([common], [ovi], [spoil], [bc], [dagger]).
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    offline: OfflineFlags,
    /// Print the record as one JSON line (default: a readable summary).
    #[arg(long)]
    json: bool,
}

/// The protocol and offline-data flags of `ovi run` and `ovi reproduce size-scaling|gym-grid`;
/// each overrides the config's `[common]` field of the same name.
#[derive(Args, Clone, Debug, Default)]
pub struct OfflineFlags {
    /// paper (default: the settings that produced the paper's figures) or released-code
    /// (the authors' released defaults); docs/protocol.md lists both.
    #[arg(long)]
    pub protocol: Option<ovi_il::ProtocolName>,
    /// per-seed (default: learner seed s trains on the dataset drawn with seed s) or a seed k
    /// (one draw shared by every learner seed; the authors': 0).
    #[arg(long = "offline-seed")]
    pub offline_seed: Option<ovi_il::OfflineSeed>,
    /// An offline dataset file (the authors' torch.save .pt or `ovi dataset collect`'s) used
    /// instead of collecting one; ENV=FILE (repeatable) for reproduce.
    #[arg(long = "offline-dataset")]
    pub offline_dataset: Vec<String>,
}

impl OfflineFlags {
    /// Applies the flags to `cfg` for env `env` and checks the result. Every
    /// `--offline-dataset` must name an env that is run (`envs`).
    pub fn apply(&self, cfg: &mut IlConfig, env: &str, envs: &[&str]) -> Result<()> {
        let c = &mut cfg.common;
        if let Some(p) = self.protocol {
            c.protocol = p;
        }
        if let Some(k) = self.offline_seed {
            c.offline_seed = Some(k);
        }
        for arg in &self.offline_dataset {
            let (e, path) = match arg.split_once('=') {
                Some((e, p)) if ovi_il::env_defaults(e).is_some() => {
                    (ovi_il::env_defaults(e).map(|d| d.id), PathBuf::from(p))
                }
                _ if envs.len() == 1 => (None, PathBuf::from(arg)),
                _ => bail!(
                    "--offline-dataset {arg}: give ENV=FILE (this runs {})",
                    envs.join(", ")
                ),
            };
            if let Some(e) = e {
                if !envs.contains(&e) {
                    bail!(
                        "--offline-dataset {arg}: {e} is not run here (runs {})",
                        envs.join(", ")
                    );
                }
                if e != env {
                    continue;
                }
            }
            c.offline_dataset = Some(path);
        }
        cfg.validate()?;
        Ok(())
    }
}

/// `ovi sweep SPEC --out DIR` runs a sweep; `ovi sweep slurm SPEC --out DIR` writes its Slurm
/// scripts instead.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    command: Option<SweepCommand>,
    /// The sweep spec (TOML).
    #[arg(required = true)]
    spec: Option<PathBuf>,
    /// Results directory (runs.jsonl; resumed if it has records).
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Parallel runs (default: all cores; each run is single-threaded).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only shard i of n (0 ≤ i < n).
    #[arg(long)]
    shard: Option<String>,
    /// Experts (repeatable): ovi expert files or SB3 zips, each for the env it was made for.
    #[arg(long)]
    expert: Vec<String>,
    /// No progress bar or progress lines.
    #[arg(long, short)]
    quiet: bool,
    /// Remove the records and manifests already below --out first (e.g. made with other
    /// settings, which a resume refuses).
    #[arg(long)]
    force_new: bool,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Write a Slurm array script (task i runs shard i into DIR/shard-i) and a report job
    /// script into DIR/slurm/, and print the commands that submit them.
    Slurm(SlurmArgs),
}

#[derive(Args)]
pub struct SlurmArgs {
    /// The sweep spec (TOML); copied to DIR/slurm/spec.toml, which the tasks read.
    spec: PathBuf,
    /// Results directory (created now, with DIR/slurm/logs).
    #[arg(long)]
    out: PathBuf,
    /// Array tasks (default: 10, at most one per planned run).
    #[arg(long)]
    shards: Option<usize>,
    /// CPUs per task (the task runs that many runs in parallel).
    #[arg(long, default_value_t = 2)]
    cpus: usize,
    /// Time limit per task, in Slurm's formats (M, M:S, H:M:S, D-H, D-H:M, D-H:M:S, UNLIMITED).
    #[arg(long, default_value = "02:00:00")]
    time: String,
    /// The ovi binary the tasks run (default: this one), as seen from the compute nodes.
    #[arg(long)]
    bin: Option<PathBuf>,
    /// Experts (repeatable), passed to every task as absolute paths.
    #[arg(long)]
    expert: Vec<String>,
    /// At most K tasks running at once (--array=0-N%K).
    #[arg(long)]
    throttle: Option<usize>,
    #[arg(long)]
    partition: Option<String>,
    #[arg(long)]
    account: Option<String>,
    /// Memory per node (Slurm's --mem: 4000, 4G, …).
    #[arg(long)]
    mem: Option<String>,
    /// The cluster's largest array (Slurm's MaxArraySize − 1).
    #[arg(long, default_value_t = ovi_lab::sweep::slurm::DEFAULT_MAX_ARRAY_SIZE)]
    max_array_size: usize,
    /// Job name (default: the spec's name).
    #[arg(long)]
    job_name: Option<String>,
}

#[derive(Args)]
pub struct ReportArgs {
    dir: PathBuf,
    /// A reference table in the schema of paper-normalized-returns.csv.
    #[arg(long)]
    compare: Option<PathBuf>,
    /// Where to write report.md/csv/json, claims.csv and the figures (default: DIR; the
    /// records are only read, so DIR may be read-only).
    #[arg(long)]
    out: Option<PathBuf>,
    /// R_E of the normalized returns: measured (default: the expert's measured return, as
    /// each record states it) or paper (the paper's constants, as paper-normalized-returns.csv).
    #[arg(long, default_value = "measured")]
    normalize: ovi_lab::report::Normalize,
}

pub fn run(a: RunArgs) -> Result<()> {
    let algo = a.algo;
    let d = ovi_il::env_defaults(&a.env).with_context(|| {
        format!(
            "--env {:?}: choose one of {}",
            a.env,
            ovi_il::PAPER_ENVS.join(", ")
        )
    })?;
    if a.width == 0 {
        bail!("--width: must be ≥ 1");
    }
    if a.n_traj == 0 {
        bail!("--n-traj: must be ≥ 1");
    }
    let mut cfg = match &a.config {
        Some(p) => read_config(p)?,
        None => IlConfig::default(),
    };
    a.offline.apply(&mut cfg, d.id, &[d.id])?;
    let reference = reference();
    let run = SingleRun {
        env: d.id,
        spec: RunSpec {
            algo,
            width: a.width,
            n_traj: a.n_traj,
            seed: a.seed,
        },
        expert: a.expert.as_deref(),
        config: &cfg,
        reference: Some(&reference),
    };
    let single = run_single(&run)?;
    let (rec, setup_s) = (&single.record, single.setup_s);
    if a.json {
        // The sweep record plus `setup_s`: measuring the expert and collecting the offline
        // dataset, which a sweep does once per env and `wall_s` therefore excludes.
        let mut v = serde_json::to_value(rec)?;
        v["setup_s"] = serde_json::json!(setup_s);
        output::println(&v.to_string())?;
    } else {
        output::println(&format!(
            "{} {} width {} N {} seed {}: return {:.1} (normalized {:.3}; expert {:.1}), {} expert queries, {} offline samples (draw: {}; protocol {}), {} env steps, {:.2} s (+ {:.2} s measuring the expert and collecting the offline data)",
            algo.paper_name(), d.id, a.width, a.n_traj, a.seed, rec.ret, rec.normalized, rec.expert_return,
            rec.expert_queries, rec.offline_samples, rec.offline_draw, cfg.common.protocol.name(), rec.env_steps, rec.wall_s, setup_s
        ))?;
    }
    Ok(())
}

pub fn sweep(a: SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Slurm(s)) = a.command {
        return slurm(s);
    }
    let (Some(spec_path), Some(out)) = (a.spec, a.out) else {
        bail!("usage: ovi sweep SPEC.toml --out DIR");
    };
    let spec = SweepSpec::load(&spec_path)?;
    let opts = SweepOptions {
        jobs: a.jobs.unwrap_or_else(default_jobs),
        shard: a.shard.as_deref().map(parse_shard).transpose()?,
        progress: !a.quiet,
        experts: load_experts(&a.expert)?,
        reference: Some(reference()),
        force_new: a.force_new,
    };
    let t = std::time::Instant::now();
    let s = run_sweep(&[spec], &out, &opts)?;
    eprintln!(
        "{}: {} planned, {} already done, {} ran in {:.1} s → {}",
        spec_path.display(),
        s.planned,
        s.skipped,
        s.ran,
        t.elapsed().as_secs_f64(),
        s.records_path.display()
    );
    Ok(())
}

fn slurm(a: SlurmArgs) -> Result<()> {
    let f = write_slurm(&SlurmRequest {
        spec: a.spec,
        out: a.out,
        shards: a.shards,
        cpus: a.cpus,
        time: a.time,
        bin: a.bin,
        experts: a.expert,
        throttle: a.throttle,
        partition: a.partition,
        account: a.account,
        mem: a.mem,
        max_array_size: a.max_array_size,
        job_name: a.job_name,
    })?;
    eprintln!(
        "{} runs in {} array tasks of {} CPUs; wrote {}, {} and {} (logs in {})",
        f.planned,
        f.job.shards,
        f.job.cpus,
        f.sweep_script.display(),
        f.report_script.display(),
        f.job.spec.display(),
        f.logs.display()
    );
    eprintln!("submit the array, then the report after it:");
    output::print(&f.submit_commands())?;
    Ok(())
}

pub fn report(a: ReportArgs) -> Result<()> {
    let (md, files) =
        ovi_lab::report::report_with(&a.dir, a.out.as_deref(), a.compare.as_deref(), a.normalize)?;
    output::print(&md)?;
    for f in files {
        eprintln!("  wrote {}", f.display());
    }
    Ok(())
}

/// `ovi reproduce size-scaling|gym-grid`.
pub fn is_gym_experiment(name: &str) -> bool {
    PRESETS.contains(&name)
}

/// The options of `ovi reproduce size-scaling|gym-grid`.
pub struct ReproduceOptions {
    pub seeds: Option<usize>,
    pub full: bool,
    pub out: Option<PathBuf>,
    pub jobs: Option<usize>,
    pub experts: Vec<String>,
    pub force_new: bool,
    /// No progress bar or progress lines.
    pub quiet: bool,
    pub offline: OfflineFlags,
}

pub fn reproduce(name: &str, o: ReproduceOptions) -> Result<()> {
    let ReproduceOptions {
        seeds,
        full,
        out,
        jobs,
        experts,
        force_new,
        quiet,
        offline,
    } = o;
    let mut specs = preset(name, seeds, full)?;
    let experts = load_experts(&experts).context("--expert")?;
    // An expert for an env the preset does not run would be silently unused.
    let envs: Vec<&str> = specs
        .iter()
        .flat_map(|s| s.envs.iter().map(String::as_str))
        .collect();
    if let Some(env) = experts.keys().find(|e| !envs.contains(&e.as_str())) {
        bail!(
            "--expert: {name} does not run {env} (its envs: {})",
            envs.join(", ")
        );
    }
    let reference = reference();
    // Quick runs skip envs without an available expert (with a note); --full insists.
    for note in keep_envs_with_experts(&mut specs, &experts, Some(&reference), full)? {
        eprintln!("note: {note}");
    }
    let run_envs: Vec<String> = specs.iter().flat_map(|s| s.envs.clone()).collect();
    let run_envs: Vec<&str> = run_envs.iter().map(String::as_str).collect();
    for s in &mut specs {
        // gym-grid has one spec per env; size-scaling one spec of all four (one dataset
        // file cannot serve four envs, so there --offline-dataset is refused).
        let env = if s.envs.len() == 1 {
            s.envs[0].clone()
        } else {
            String::new()
        };
        if env.is_empty() && !offline.offline_dataset.is_empty() {
            bail!(
                "--offline-dataset: {name} runs its envs in one sweep; use gym-grid or a sweep spec per env"
            );
        }
        offline.apply(&mut s.config, &env, &run_envs)?;
    }
    let common = &specs[0].config.common;
    eprintln!(
        "{name}: protocol {}, offline data {} (docs/protocol.md; --protocol, --offline-seed and --offline-dataset change them)",
        common.protocol.name(),
        match (&common.offline_dataset, common.offline_seed) {
            (Some(_), _) => "from the given files".to_string(),
            (None, None | Some(ovi_il::OfflineSeed::PerSeed)) => "drawn per learner seed".to_string(),
            (None, Some(k)) => format!("one draw (seed {k}) shared by every learner seed"),
        }
    );
    let out = out.unwrap_or_else(|| PathBuf::from("results").join(name));
    let opts = SweepOptions {
        jobs: jobs.unwrap_or_else(default_jobs),
        shard: None,
        progress: !quiet,
        experts,
        reference: Some(reference.clone()),
        force_new,
    };
    let t = std::time::Instant::now();
    let s = run_sweep(&specs, &out, &opts)?;
    eprintln!(
        "{name}: {} runs ({} already done) in {:.1} s",
        s.planned,
        s.skipped,
        t.elapsed().as_secs_f64()
    );
    let compare = reference.normalized_returns();
    let (md, files) = ovi_lab::report::report(&out, None, compare.as_deref())?;
    for f in files {
        eprintln!("  wrote {}", f.display());
    }
    output::print(&md)
}
