//! `ovi`: the command-line front end. Parses flags, calls the library crates, prints.
//! No logic lives here beyond turning flags into calls and results into output.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use ovi_lab::paper::tabular::{self as synthetic, Synthetic};
use ovi_lab::tabular::{self as tabular_cmd, InstanceParams, RunFlags};
use ovi_tabular::Algorithm;
use std::io::IsTerminal;
use std::path::PathBuf;

mod env_cmd;
mod expert_cmd;
mod il_cmd;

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
    /// Run a sweep spec (TOML) in parallel, resumable; `ovi sweep slurm SPEC` prints a Slurm script.
    Sweep(il_cmd::SweepArgs),
    /// Aggregate a sweep directory: CSV/JSON, figures, markdown table (--compare CSV).
    Report(il_cmd::ReportArgs),
    /// Expert policies: train (PPO/DQN), evaluate, import from Stable-Baselines3.
    #[command(subcommand)]
    Expert(expert_cmd::ExpertCommand),
}

#[derive(Args)]
struct ReproduceArgs {
    /// lower-bound (fig:exp1), dagger-vs-ovi (fig:section4_experiments), offline-scaling, or all;
    /// size-scaling (fig:size_scaling) or gym-grid (fig:gym).
    experiment: String,
    /// Base seed; every repetition derives its own stream from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Repetitions per point (default: the paper's, 500; offline-scaling 200).
    #[arg(long)]
    repetitions: Option<usize>,
    /// Output directory (default: results/<experiment>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// size-scaling / gym-grid: seeds per cell (default: quick; --full: the paper's 50).
    #[arg(long)]
    seeds: Option<usize>,
    /// size-scaling / gym-grid: the paper's full settings (all four envs, 50 seeds).
    #[arg(long)]
    full: bool,
    /// size-scaling / gym-grid: parallel runs (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// size-scaling / gym-grid: expert files (repeatable; ovi expert or SB3 zip).
    #[arg(long)]
    expert: Vec<String>,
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
        /// Iterations K per stage (dagger: rounds).
        #[arg(long)]
        k: Option<usize>,
        /// Step size η.
        #[arg(long)]
        eta: Option<f64>,
        /// τ_E: expert queries per stage (ovi, raovi), trajectories (spoil, bc, dagger), rounds (q-ovi).
        #[arg(long = "tau-e")]
        tau_e: Option<usize>,
        /// RAOVI's expert roll-in probability α.
        #[arg(long)]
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
        #[arg(long)]
        variant: Option<usize>,
        #[arg(long)]
        x: Option<usize>,
        #[arg(long)]
        epsilon: Option<f64>,
        #[arg(long)]
        n: Option<usize>,
        #[arg(long)]
        horizon: Option<usize>,
        #[arg(long)]
        states: Option<usize>,
        #[arg(long)]
        actions: Option<usize>,
        #[arg(long = "class-size")]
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
            ovi_lab::out::io::write_atomic(p, serde_json::to_string(value)?.as_bytes())?;
            eprintln!("wrote {}", p.display());
        }
        None => println!("{}", serde_json::to_string(value)?),
    }
    Ok(())
}

fn reproduce(a: ReproduceArgs) -> Result<()> {
    if il_cmd::is_gym_experiment(&a.experiment) {
        return il_cmd::reproduce(&a.experiment, a.seeds, a.full, a.out, a.jobs, &a.expert);
    }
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
    let progress = std::io::stderr().is_terminal();
    for w in which {
        let out = match (&a.out, a.experiment.as_str()) {
            (Some(o), "all") => o.join(w.name()),
            (Some(o), _) => o.clone(),
            (None, _) => PathBuf::from("results").join(w.name()),
        };
        let reps = a.repetitions.unwrap_or(w.default_repetitions());
        let t = std::time::Instant::now();
        let summary = synthetic::compute(w, a.seed, reps, progress)?;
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
                for (n, what) in tabular_cmd::INSTANCES {
                    println!("{n:<22} {what}");
                }
                return Ok(());
            };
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

fn main() {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Reproduce(a) => reproduce(a),
        Command::Tabular(c) => tabular(c),
        Command::Env(c) => env_cmd::run(c),
        Command::Run(a) => il_cmd::run(a),
        Command::Sweep(a) => il_cmd::sweep(a),
        Command::Report(a) => il_cmd::report(a),
        Command::Expert(c) => expert_cmd::run(c),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
