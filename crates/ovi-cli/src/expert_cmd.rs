//! `ovi expert train | eval | import-sb3` (logic in `ovi-rl` and `ovi-expert`).

use crate::limits::{
    finite, finite_f32, u64_in, usize_in, MAX_BATCH, MAX_BINS, MAX_EPISODES, MAX_NUM_ENVS, MAX_ROLLOUT,
    MAX_TRAIN_STEPS,
};
use crate::output;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use ovi_expert::Expert;
use ovi_rl::{AlgoConfig, DqnConfig, PpoConfig};
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum ExpertCommand {
    /// Train an expert with PPO or DQN (Stable-Baselines3's algorithms and defaults).
    Train(TrainArgs),
    /// Evaluate an expert: {"mean_return","std_return","episodes"}.
    Eval(EvalArgs),
    /// Convert a Stable-Baselines3 zip (PPO/A2C/DQN MlpPolicy) into an ovi expert file.
    #[command(name = "import-sb3")]
    ImportSb3(ImportSb3Args),
}

#[derive(Args)]
pub struct TrainArgs {
    #[arg(long)]
    env: String,
    /// ppo (default) or dqn.
    #[arg(long, default_value = "ppo")]
    algo: String,
    /// Total environment steps (default: PPO 1,000,000; DQN 300,000; at most 10^10).
    #[arg(long, value_parser = u64_in::<1, MAX_TRAIN_STEPS>)]
    steps: Option<u64>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Discretize a continuous action space into N bins.
    #[arg(long, value_parser = usize_in::<1, MAX_BINS>)]
    discretize: Option<usize>,
    #[arg(long)]
    out: PathBuf,
    /// Deterministic evaluation episodes recorded in the file's metadata (0: none).
    #[arg(long = "eval-episodes", default_value_t = 100, value_parser = usize_in::<0, MAX_EPISODES>)]
    eval_episodes: usize,
    /// PPO: parallel environments (default 8).
    #[arg(long = "n-envs", value_parser = usize_in::<1, MAX_NUM_ENVS>)]
    n_envs: Option<usize>,
    /// PPO: steps per env per rollout (default 2048).
    #[arg(long = "n-steps", value_parser = usize_in::<1, MAX_BATCH>)]
    n_steps: Option<usize>,
    /// PPO: epochs per rollout (default 10).
    #[arg(long = "n-epochs", value_parser = usize_in::<1, MAX_BATCH>)]
    n_epochs: Option<usize>,
    /// Minibatch size (default 64).
    #[arg(long = "batch-size", value_parser = usize_in::<1, MAX_BATCH>)]
    batch_size: Option<usize>,
    /// Learning rate (default PPO 3e-4, DQN 1e-3).
    #[arg(long, value_parser = finite)]
    lr: Option<f64>,
    /// Discount (default 0.99).
    #[arg(long, value_parser = finite_f32)]
    gamma: Option<f32>,
    /// PPO: GAE λ (default 0.95).
    #[arg(long = "gae-lambda", value_parser = finite_f32)]
    gae_lambda: Option<f32>,
    /// PPO: entropy coefficient (default 0.01).
    #[arg(long = "ent-coef", value_parser = finite_f32)]
    ent_coef: Option<f32>,
}

#[derive(Args)]
pub struct EvalArgs {
    /// Expert file (default: the shipped expert for --env).
    #[arg(long)]
    expert: Option<PathBuf>,
    #[arg(long)]
    env: String,
    #[arg(long, value_parser = usize_in::<1, MAX_BINS>)]
    discretize: Option<usize>,
    /// Episodes (1..=1,000,000).
    #[arg(long, default_value_t = 100, value_parser = usize_in::<1, MAX_EPISODES>)]
    episodes: usize,
    /// Sample actions from the expert's query law instead of taking the argmax.
    #[arg(long)]
    stochastic: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct ImportSb3Args {
    zip: PathBuf,
    #[arg(long)]
    env: String,
    #[arg(long, value_parser = usize_in::<1, MAX_BINS>)]
    discretize: Option<usize>,
    #[arg(long)]
    out: PathBuf,
    /// Deterministic evaluation episodes recorded in the metadata (0: none).
    #[arg(long = "eval-episodes", default_value_t = 100, value_parser = usize_in::<0, MAX_EPISODES>)]
    eval_episodes: usize,
}

fn command_line() -> String {
    let mut parts = vec!["ovi".to_string()];
    parts.extend(std::env::args().skip(1));
    parts.join(" ")
}

pub fn run(c: ExpertCommand) -> Result<()> {
    match c {
        ExpertCommand::Train(a) => train(a),
        ExpertCommand::Eval(a) => eval(a),
        ExpertCommand::ImportSb3(a) => import_sb3(a),
    }
}

/// `--algo ppo|dqn` with the flags given, over SB3's defaults.
fn algo_config(a: &TrainArgs) -> Result<AlgoConfig> {
    let (steps, seed, batch_size, lr, gamma) = (a.steps, a.seed, a.batch_size, a.lr, a.gamma);
    Ok(match a.algo.as_str() {
        "ppo" => {
            let d = PpoConfig::default();
            let (envs, n) = (a.n_envs.unwrap_or(d.n_envs), a.n_steps.unwrap_or(d.n_steps));
            if envs.saturating_mul(n) > MAX_ROLLOUT {
                bail!(
                    "--n-envs × --n-steps = {envs} × {n}: the rollout buffer must hold at most {MAX_ROLLOUT} transitions"
                );
            }
            AlgoConfig::Ppo(PpoConfig {
                total_timesteps: steps.unwrap_or(d.total_timesteps),
                seed,
                n_envs: a.n_envs.unwrap_or(d.n_envs),
                n_steps: a.n_steps.unwrap_or(d.n_steps),
                n_epochs: a.n_epochs.unwrap_or(d.n_epochs),
                batch_size: batch_size.unwrap_or(d.batch_size),
                learning_rate: lr.unwrap_or(d.learning_rate),
                gamma: gamma.unwrap_or(d.gamma),
                gae_lambda: a.gae_lambda.unwrap_or(d.gae_lambda),
                ent_coef: a.ent_coef.unwrap_or(d.ent_coef),
                ..d
            })
        }
        "dqn" => {
            let ppo_only: Vec<&str> = [
                ("--n-envs", a.n_envs.is_some()),
                ("--n-steps", a.n_steps.is_some()),
                ("--n-epochs", a.n_epochs.is_some()),
                ("--gae-lambda", a.gae_lambda.is_some()),
                ("--ent-coef", a.ent_coef.is_some()),
            ]
            .iter()
            .filter(|(_, g)| *g)
            .map(|(n, _)| *n)
            .collect();
            if !ppo_only.is_empty() {
                bail!(
                    "--algo dqn does not take {} (PPO only); it takes --steps, --batch-size, --lr and --gamma",
                    ppo_only.join(", ")
                );
            }
            let d = DqnConfig::default();
            AlgoConfig::Dqn(DqnConfig {
                total_timesteps: steps.unwrap_or(d.total_timesteps),
                seed,
                batch_size: batch_size.unwrap_or(d.batch_size),
                learning_rate: lr.unwrap_or(d.learning_rate),
                gamma: gamma.unwrap_or(d.gamma),
                ..d
            })
        }
        other => bail!("unknown --algo {other:?}; choose ppo or dqn"),
    })
}

/// `--out FILE` must name a file to write, not a directory.
fn check_out_file(out: &Path) -> Result<()> {
    if out.is_dir() {
        bail!("--out {}: is a directory; give a file name", out.display());
    }
    Ok(())
}

fn train(a: TrainArgs) -> Result<()> {
    let cfg = algo_config(&a)?;
    check_out_file(&a.out)?;
    let TrainArgs {
        env,
        discretize,
        out,
        eval_episodes,
        ..
    } = a;
    let (expert, stats) =
        ovi_rl::train_expert(&env, discretize, &cfg, &command_line(), eval_episodes, 0, true)?;
    expert
        .save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "trained {} steps in {:.1} s ({:.0} steps/s); last-100 training return {}",
        stats.timesteps,
        stats.seconds,
        stats.timesteps as f64 / stats.seconds.max(1e-9),
        stats
            .mean_return_last100
            .map(|m| format!("{m:.2}"))
            .unwrap_or_else(|| "-".into())
    );
    if let (Some(m), Some(s)) = (
        expert.metadata.get("eval_mean_return"),
        expert.metadata.get("eval_std_return"),
    ) {
        eprintln!("deterministic eval over {eval_episodes} episodes: {m} ± {s}");
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn eval(a: EvalArgs) -> Result<()> {
    let EvalArgs {
        expert,
        env,
        discretize,
        episodes,
        stochastic,
        seed,
        json,
    } = a;
    let e = match &expert {
        Some(p) => Expert::load(p).with_context(|| format!("--expert {}", p.display()))?,
        None => Expert::shipped(&env)?,
    };
    if e.env_id != env || (discretize.is_some() && e.discretize != discretize) {
        bail!(
            "the expert was made for {}{}, not {env}{}",
            e.env_id,
            e.discretize
                .map(|d| format!(" --discretize {d}"))
                .unwrap_or_default(),
            discretize
                .map(|d| format!(" --discretize {d}"))
                .unwrap_or_default()
        );
    }
    let r = e.evaluate(episodes, stochastic, seed)?;
    if json {
        let mut v = r.to_json();
        v["mean_top_prob"] = serde_json::json!(r.mean_top_prob);
        output::println(&v.to_string())?;
    } else {
        output::println(&format!(
            "{env}: mean return {:.2} ± {:.2} (std; s.e. {:.2}) over {} episodes ({}); \
             a sampled label is the argmax with probability {:.3} (mean over visited states)",
            r.mean_return,
            r.std_return,
            r.std_error(),
            r.episodes,
            if stochastic { "stochastic" } else { "deterministic" },
            r.mean_top_prob
        ))?;
    }
    Ok(())
}

fn import_sb3(a: ImportSb3Args) -> Result<()> {
    let ImportSb3Args {
        zip,
        env,
        discretize,
        out,
        eval_episodes,
    } = a;
    check_out_file(&out)?;
    // The SB3 reader's errors name the file.
    let m = ovi_sb3::load_sb3_zip(&zip)?;
    output::println(&m.summary())?;
    let mut e =
        Expert::from_sb3(&m, &env, discretize).with_context(|| format!("converting {}", zip.display()))?;
    let name = zip
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    e.metadata.insert("source".into(), format!("sb3:{name}"));
    e.metadata.insert("command".into(), command_line());
    if eval_episodes > 0 {
        let r = e.evaluate(eval_episodes, false, 0)?;
        e.metadata
            .insert("eval_mean_return".into(), r.mean_return.to_string());
        e.metadata
            .insert("eval_std_return".into(), r.std_return.to_string());
        e.metadata.insert("eval_episodes".into(), r.episodes.to_string());
        output::println(&format!(
            "deterministic eval over {} episodes: {:.2} ± {:.2}",
            r.episodes, r.mean_return, r.std_return
        ))?;
    }
    e.save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
