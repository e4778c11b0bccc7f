//! `ovi dataset collect | info`: offline expert datasets as files (logic in `ovi_lab::dataset`).

use crate::limits::{usize_in, MAX_N_TRAJ};
use crate::output;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use ovi_lab::dataset;
use ovi_lab::expert::{default_expert, load_expert, ExpertAdapter};
use ovi_lab::sweep::manifest::sha256_hex;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum DatasetCommand {
    /// Collect an offline expert dataset as a run does (τ_E(N) steps of the stochastic expert
    /// after reset(seed), every f-th state labelled) and write it in ovi's format.
    Collect(CollectArgs),
    /// Print what a dataset file holds (the authors' torch.save .pt or ovi's format).
    Info { file: PathBuf },
}

#[derive(Args)]
pub struct CollectArgs {
    /// CartPole-v1, Acrobot-v1, LunarLander-v3 or Pendulum-v1.
    #[arg(long)]
    env: String,
    /// N: trajectories' worth of steps (τ_E(N)); runs with N_max = N use it.
    #[arg(long = "n-traj", value_parser = usize_in::<1, MAX_N_TRAJ>)]
    n_traj: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Expert: an ovi expert file or an SB3 zip (default: the shipped one).
    #[arg(long)]
    expert: Option<String>,
    /// Label every f-th state (default: the env's, as in the paper).
    #[arg(long, value_parser = usize_in::<1, 1000000>)]
    subsample: Option<usize>,
    /// Output file (JSON, written atomically).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(c: DatasetCommand) -> Result<()> {
    match c {
        DatasetCommand::Info { file } => output::print(&dataset::info(&dataset::load(&file)?)),
        DatasetCommand::Collect(a) => collect(a),
    }
}

fn collect(a: CollectArgs) -> Result<()> {
    let d = ovi_il::env_defaults(&a.env).with_context(|| {
        format!(
            "--env {:?}: choose one of {}",
            a.env,
            ovi_il::PAPER_ENVS.join(", ")
        )
    })?;
    let reference = crate::il_cmd::reference();
    let expert = match &a.expert {
        Some(f) => {
            let (env, e) = load_expert(f)?;
            anyhow::ensure!(env == d.id, "--expert is for {env}, not {}", d.id);
            e
        }
        None => default_expert(d.id, Some(&reference))?,
    };
    let sha = sha256_hex(&expert.content_bytes());
    let common = ovi_il::CommonConfig {
        subsample: a.subsample,
        ..Default::default()
    };
    let (data, collection) = dataset::collect(d.id, &ExpertAdapter(expert), &sha, a.n_traj, a.seed, &common)?;
    dataset::save(&a.out, &data, Some(collection))?;
    eprintln!(
        "wrote {} ({} samples of {} values)",
        a.out.display(),
        data.len(),
        data.obs_dim
    );
    Ok(())
}
