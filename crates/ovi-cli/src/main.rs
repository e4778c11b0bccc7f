//! `ovi`: the command-line front end. Parses flags, calls the library crates, prints.
//! No logic lives here beyond turning flags into calls and results into output.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use limits::{finite, usize_in, MAX_INSTANCE_SIZE, MAX_ITERATIONS, MAX_JOBS, MAX_REPETITIONS, MAX_SEEDS};
use ovi_lab::paper::tabular::{self as synthetic, Synthetic};
use ovi_lab::tabular::{self as tabular_cmd, InstanceParams, RunFlags};
use ovi_tabular::Algorithm;
use std::io::IsTerminal;
use std::path::PathBuf;

mod dataset_cmd;
mod env_cmd;
mod expert_cmd;
mod il_cmd;
mod limits;
mod output;

#[derive(Parser)]
#[command(
    name = "ovi",
    version,
    about = "Value-based imitation learning: OVI, its variants and baselines"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce one of the paper's experiments (results, CSV/JSON and PNG/SVG figures).
    Reproduce(ReproduceArgs),
    /// Exact tabular algorithms on your own MDP files, and the paper's instances.
    #[command(subcommand)]
    Tabular(TabularCommand),
    /// Gymnasium-compatible environments: list, replay an action file, benchmark.
    #[command(subcommand)]
    Env(env_cmd::EnvCommand),
    /// Train one imitation learner (ovi, spoil, bc, dagger) on a Gym env and print its record.
    Run(il_cmd::RunArgs),
    /// Run a sweep spec (TOML) in parallel, resumable; `ovi sweep slurm SPEC` writes Slurm scripts.
    Sweep(il_cmd::SweepArgs),
    /// Aggregate a sweep directory: CSV/JSON, figures, markdown table (--compare CSV).
    Report(il_cmd::ReportArgs),
    /// Expert policies: train (PPO/DQN), evaluate, import from Stable-Baselines3.
    #[command(subcommand)]
    Expert(expert_cmd::ExpertCommand),
    /// Offline expert datasets: collect one into a file, or show what a file holds.
    #[command(subcommand)]
    Dataset(dataset_cmd::DatasetCommand),
}

#[derive(Args)]
struct ReproduceArgs {
    /// lower-bound (fig:exp1), dagger-vs-ovi (fig:section4_experiments), offline-scaling, or all;
    /// size-scaling (fig:size_scaling) or gym-grid (fig:gym).
    experiment: String,
    /// lower-bound / dagger-vs-ovi / offline-scaling / all: base seed (default 0); every
    /// repetition derives its own stream from it.
    #[arg(long)]
    seed: Option<u64>,
    /// lower-bound / dagger-vs-ovi / offline-scaling / all: repetitions per point (default:
    /// the paper's, 500; offline-scaling 200).
    #[arg(long, value_parser = usize_in::<1, MAX_REPETITIONS>)]
    repetitions: Option<usize>,
    /// Output directory (default: results/<experiment>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// size-scaling / gym-grid: seeds per cell (default: quick; --full: the paper's 50).
    #[arg(long, value_parser = usize_in::<1, MAX_SEEDS>)]
    seeds: Option<usize>,
    /// size-scaling / gym-grid: the paper's full settings (all four envs, 50 seeds).
    #[arg(long)]
    full: bool,
    /// size-scaling / gym-grid: parallel runs (default: all cores).
    #[arg(long, value_parser = usize_in::<1, MAX_JOBS>)]
    jobs: Option<usize>,
    /// size-scaling / gym-grid: expert files (repeatable; ovi expert or SB3 zip).
    #[arg(long)]
    expert: Vec<String>,
    /// No progress bar or progress lines.
    #[arg(long, short)]
    quiet: bool,
    /// size-scaling / gym-grid: remove the records already in --out first (they were made
    /// with other settings).
    #[arg(long)]
    force_new: bool,
    #[command(flatten)]
    offline: il_cmd::OfflineFlags,
}

#[derive(Subcommand)]
enum TabularCommand {
    /// Run an algorithm on an MDP file and write its result record.
    Run {
        #[arg(long)]
        mdp: PathBuf,
        /// ovi, q-ovi, raovi, spoil, bc or dagger (any case).
        #[arg(long)]
        algo: Algorithm,
        /// Iterations K per stage (ovi, raovi, spoil; dagger: rounds; q-ovi: rounds, default τ_E).
        #[arg(long, value_parser = usize_in::<1, MAX_ITERATIONS>)]
        k: Option<usize>,
        /// Step size η (ovi, q-ovi, spoil).
        #[arg(long, value_parser = finite)]
        eta: Option<f64>,
        /// τ_E: expert queries per stage (ovi, raovi), trajectories (spoil, bc, dagger), rounds (q-ovi).
        #[arg(long = "tau-e", value_parser = usize_in::<1, MAX_ITERATIONS>)]
        tau_e: Option<usize>,
        /// RAOVI's expert roll-in probability α (raovi only).
        #[arg(long, value_parser = finite)]
        alpha: Option<f64>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write the record here (default: print it).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print {"j": J^π} for a policy file.
    Evaluate {
        #[arg(long)]
        mdp: PathBuf,
        #[arg(long)]
        policy: PathBuf,
    },
    /// Write a built-in instance as an MDP file (`--list` shows them).
    Instance {
        name: Option<String>,
        #[arg(long)]
        list: bool,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        variant: Option<usize>,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        x: Option<usize>,
        #[arg(long, value_parser = finite)]
        epsilon: Option<f64>,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        n: Option<usize>,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        horizon: Option<usize>,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        states: Option<usize>,
        #[arg(long, value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        actions: Option<usize>,
        #[arg(long = "class-size", value_parser = usize_in::<0, MAX_INSTANCE_SIZE>)]
        class_size: Option<usize>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn emit(value: &serde_json::Value, out: Option<&PathBuf>) -> Result<()> {
    match out {
        Some(p) => {
            if p.is_dir() {
                bail!("--out {}: is a directory; give a file name", p.display());
            }
            ovi_lab::out::io::write_atomic(p, serde_json::to_string(value)?.as_bytes())?;
            eprintln!("wrote {}", p.display());
        }
        None => output::println(&serde_json::to_string(value)?)?,
    }
    Ok(())
}

/// Flags given that the chosen reproduction does not take, as `--name`s.
fn given(flags: &[(&'static str, bool)]) -> Vec<&'static str> {
    flags.iter().filter(|(_, g)| *g).map(|(n, _)| *n).collect()
}

fn reproduce(a: ReproduceArgs) -> Result<()> {
    if let Some(out) = &a.out {
        if out.exists() && !out.is_dir() {
            bail!(
                "--out {}: is a file; give a directory (it is created if missing)",
                out.display()
            );
        }
    }
    if il_cmd::is_gym_experiment(&a.experiment) {
        let wrong = given(&[
            ("--seed", a.seed.is_some()),
            ("--repetitions", a.repetitions.is_some()),
        ]);
        if !wrong.is_empty() {
            bail!(
                "{} does not take {}; it takes --seeds, --full, --jobs, --expert, --force-new, --protocol, --offline-seed, --offline-dataset and --out",
                a.experiment,
                wrong.join(", ")
            );
        }
        let opts = il_cmd::ReproduceOptions {
            seeds: a.seeds,
            full: a.full,
            out: a.out,
            jobs: a.jobs,
            experts: a.expert,
            force_new: a.force_new,
            quiet: a.quiet,
            offline: a.offline,
        };
        return il_cmd::reproduce(&a.experiment, opts);
    }
    let wrong = given(&[
        ("--seeds", a.seeds.is_some()),
        ("--full", a.full),
        ("--jobs", a.jobs.is_some()),
        ("--expert", !a.expert.is_empty()),
        ("--force-new", a.force_new),
        ("--protocol", a.offline.protocol.is_some()),
        ("--offline-seed", a.offline.offline_seed.is_some()),
        ("--offline-dataset", !a.offline.offline_dataset.is_empty()),
    ]);
    if !wrong.is_empty() && (a.experiment == "all" || Synthetic::from_name(&a.experiment).is_some()) {
        bail!(
            "{} does not take {}; it takes --seed, --repetitions and --out",
            a.experiment,
            wrong.join(", ")
        );
    }
    let seed = a.seed.unwrap_or(0);
    let which: Vec<Synthetic> = if a.experiment == "all" {
        Synthetic::ALL.to_vec()
    } else {
        vec![Synthetic::from_name(&a.experiment).with_context(|| {
            let names: Vec<&str> = Synthetic::ALL.iter().map(|e| e.name()).collect();
            format!(
                "unknown experiment {:?}; choose one of {}, all",
                a.experiment,
                names.join(", ")
            )
        })?]
    };
    let progress = !a.quiet && std::io::stderr().is_terminal();
    for w in which {
        let out = match (&a.out, a.experiment.as_str()) {
            (Some(o), "all") => o.join(w.name()),
            (Some(o), _) => o.clone(),
            (None, _) => PathBuf::from("results").join(w.name()),
        };
        let reps = a.repetitions.unwrap_or(w.default_repetitions());
        let t = std::time::Instant::now();
        let summary = synthetic::compute(w, seed, reps, progress)?;
        let secs = t.elapsed().as_secs_f64();
        let files = synthetic::write_outputs(&summary, &out)?;
        eprintln!("{}: {} repetitions per point in {secs:.2} s", w.name(), reps);
        for f in files {
            eprintln!("  wrote {}", f.display());
        }
    }
    Ok(())
}

fn tabular(c: TabularCommand) -> Result<()> {
    match c {
        TabularCommand::Run {
            mdp,
            algo,
            k,
            eta,
            tau_e,
            alpha,
            seed,
            out,
        } => {
            check_tabular_flags(algo, k.is_some(), eta.is_some(), tau_e.is_some(), alpha.is_some())?;
            let flags = RunFlags {
                k,
                eta,
                tau_e,
                alpha,
                seed,
            };
            emit(&tabular_cmd::run(&mdp, algo, &flags)?, out.as_ref())
        }
        TabularCommand::Evaluate { mdp, policy } => emit(&tabular_cmd::evaluate(&mdp, &policy)?, None),
        TabularCommand::Instance {
            name,
            list,
            variant,
            x,
            epsilon,
            n,
            horizon,
            states,
            actions,
            class_size,
            seed,
            out,
        } => {
            let Some(name) = name.filter(|_| !list) else {
                let mut text = String::new();
                for (n, what) in tabular_cmd::INSTANCES {
                    text.push_str(&format!("{n:<22} {what}\n"));
                }
                return output::print(&text);
            };
            check_instance_flags(
                &name,
                &[
                    ("--variant", variant.is_some()),
                    ("--x", x.is_some()),
                    ("--epsilon", epsilon.is_some()),
                    ("--n", n.is_some()),
                    ("--horizon", horizon.is_some()),
                    ("--states", states.is_some()),
                    ("--actions", actions.is_some()),
                    ("--class-size", class_size.is_some()),
                ],
            )?;
            if name == "random" {
                let (h, s, a, c) = (
                    horizon.unwrap_or(3),
                    states.unwrap_or(5),
                    actions.unwrap_or(2),
                    class_size.unwrap_or(4),
                );
                let cells = [h, s, a, s.max(c)]
                    .iter()
                    .try_fold(1usize, |p, &v| p.checked_mul(v));
                if cells.is_none_or(|c| c > limits::MAX_INSTANCE_CELLS) {
                    bail!(
                        "--horizon × --states × --actions × max(--states, --class-size) = {h} × {s} × {a} × {}: at most {} (the instance is dense)",
                        s.max(c),
                        limits::MAX_INSTANCE_CELLS
                    );
                }
            }
            let params = InstanceParams {
                variant,
                x,
                epsilon,
                n,
                horizon,
                states,
                actions,
                class_size,
                seed,
            };
            emit(&tabular_cmd::instance(&name, &params)?, out.as_ref())
        }
    }
}

/// Refuses an instance flag the named instance does not use (see `ovi_lab::tabular::instance`).
fn check_instance_flags(name: &str, flags: &[(&'static str, bool)]) -> Result<()> {
    let takes: &[&str] = match name {
        "lower-bound" => &["--variant"],
        "lower-bound-any-algo" | "reward-realizability" => &["--x", "--epsilon"],
        "exbmdp" => &["--n"],
        "suboptimal-expert" => &["--horizon", "--variant"],
        "random" => &["--horizon", "--states", "--actions", "--class-size"],
        _ => return Ok(()), // unknown: the library names the choices
    };
    let wrong: Vec<&str> = given(flags).into_iter().filter(|f| !takes.contains(f)).collect();
    if !wrong.is_empty() {
        bail!(
            "instance {name} does not take {}; it takes {} (and --seed, --out)",
            wrong.join(", "),
            takes.join(", ")
        );
    }
    Ok(())
}

/// Refuses a tabular parameter flag the algorithm does not use (see `Algorithm::run`), naming
/// it and the ones the algorithm takes.
fn check_tabular_flags(algo: Algorithm, k: bool, eta: bool, tau_e: bool, alpha: bool) -> Result<()> {
    let takes: &[&str] = match algo {
        Algorithm::Ovi | Algorithm::Spoil | Algorithm::QOvi => &["--k", "--eta", "--tau-e"],
        Algorithm::Raovi => &["--k", "--tau-e", "--alpha"],
        Algorithm::Bc => &["--tau-e"],
        Algorithm::Dagger => &["--k", "--tau-e"],
    };
    let wrong: Vec<&str> = given(&[("--k", k), ("--eta", eta), ("--tau-e", tau_e), ("--alpha", alpha)])
        .into_iter()
        .filter(|f| !takes.contains(f))
        .collect();
    if !wrong.is_empty() {
        bail!(
            "--algo {} does not take {}; it takes {}",
            algo.name(),
            wrong.join(", "),
            takes.join(", ")
        );
    }
    if algo == Algorithm::QOvi && k && tau_e {
        bail!("--algo q-ovi: --k and --tau-e both set its number of rounds; give one");
    }
    Ok(())
}

/// A backstop for a `print!` that bypasses [`output::print`] (in code this crate does not own):
/// std's "failed printing to stdout: Broken pipe" panic ends the command quietly with status 0,
/// like [`output::StdoutClosed`]; every other panic goes to the default hook.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

fn main() {
    quiet_on_broken_pipe();
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Reproduce(a) => reproduce(a),
        Command::Tabular(c) => tabular(c),
        Command::Env(c) => env_cmd::run(c),
        Command::Run(a) => il_cmd::run(a),
        Command::Sweep(a) => il_cmd::sweep(a),
        Command::Report(a) => il_cmd::report(a),
        Command::Expert(c) => expert_cmd::run(c),
        Command::Dataset(c) => dataset_cmd::run(c),
    };
    if let Err(e) = r {
        if e.downcast_ref::<output::StdoutClosed>().is_some() {
            return;
        }
        eprintln!("error: {}", output::one_line(&e));
        std::process::exit(1);
    }
}
