//! Library side of the CLI's `ovi env list|replay|bench`.

use std::time::Instant;

use serde::Serialize;
use thiserror::Error;

use crate::registry::make_with;
use crate::seeding::NpRandom;
use crate::vec_env::VecEnv;
use crate::{Action, EnvError, Space};

/// Why `replay` failed; line numbers are 1-based lines of the actions text.
#[derive(Debug, Error, PartialEq)]
pub enum ReplayError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("actions line {line}: {msg}")]
    Line { line: usize, msg: String },
}

#[derive(Serialize)]
struct ResetLine<'a> {
    obs: &'a [f32],
}

#[derive(Serialize)]
struct StepLine<'a> {
    obs: &'a [f32],
    reward: f64,
    terminated: bool,
    truncated: bool,
}

fn to_json<T: Serialize>(v: &T) -> String {
    // Serializing these plain structs cannot fail; fall back to an explicit error object
    // rather than panic.
    serde_json::to_string(v).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

/// `ovi env replay --env ID --seed S --actions FILE [--discretize N]`.
///
/// Resets with `seed`, then applies one action per non-blank line of `actions_text`: an
/// integer index for discrete action spaces (including discretized ones), a float torque
/// for a continuous one-dimensional space (e.g. `Pendulum-v1`); a continuous space of
/// more dimensions takes whitespace-separated floats. Returns the JSON lines to print:
/// `{"obs": [...]}` after reset, then `{"obs", "reward", "terminated", "truncated"}` per
/// step. Stops at the end of the episode; any action line after that is an error.
pub fn replay(
    env_id: &str,
    discretize: Option<usize>,
    seed: u64,
    actions_text: &str,
) -> Result<Vec<String>, ReplayError> {
    let mut env = make_with(env_id, discretize)?;
    let space = env.action_space();
    let obs = env.reset(Some(seed));
    let mut out = vec![to_json(&ResetLine { obs: &obs })];
    let mut ended_at: Option<usize> = None;
    for (idx, raw) in actions_text.lines().enumerate() {
        let line = idx + 1;
        let text = raw.trim();
        if text.is_empty() {
            continue;
        }
        if let Some(end) = ended_at {
            return Err(ReplayError::Line {
                line,
                msg: format!("the episode already ended at the action on line {end}"),
            });
        }
        let action = parse_action(&space, text).map_err(|msg| ReplayError::Line { line, msg })?;
        let s = env.step(&action).map_err(|e| ReplayError::Line {
            line,
            msg: e.to_string(),
        })?;
        out.push(to_json(&StepLine {
            obs: &s.obs,
            reward: s.reward,
            terminated: s.terminated,
            truncated: s.truncated,
        }));
        if s.terminated || s.truncated {
            ended_at = Some(line);
        }
    }
    Ok(out)
}

fn parse_action(space: &Space, text: &str) -> Result<Action, String> {
    match space {
        Space::Discrete(n) => {
            let a: usize = text
                .parse()
                .map_err(|_| format!("{text:?} is not an action index (an integer in 0..{n})"))?;
            if a >= *n {
                return Err(format!("action {a} is out of range 0..{n}"));
            }
            Ok(Action::Discrete(a))
        }
        Space::Box { low, .. } => {
            let v = text
                .split_whitespace()
                .map(|t| t.parse::<f32>())
                .collect::<Result<Vec<f32>, _>>()
                .map_err(|_| format!("{text:?} is not a number (a continuous action)"))?;
            if v.len() != low.len() {
                return Err(format!(
                    "expected {} number(s) for a continuous action, got {}",
                    low.len(),
                    v.len()
                ));
            }
            if v.iter().any(|x| x.is_nan()) {
                return Err("NaN is not a valid action".to_string());
            }
            Ok(Action::Continuous(v))
        }
    }
}

/// The one JSON line `ovi env bench` prints.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BenchResult {
    pub env: String,
    pub steps: u64,
    pub seconds: f64,
    pub steps_per_sec: f64,
}

impl BenchResult {
    pub fn to_json(&self) -> String {
        to_json(self)
    }
}

/// `ovi env bench --env ID --steps N [--num-envs M] [--discretize K]`: steps a
/// [`VecEnv`] of `num_envs` environments (auto-reset) with uniformly random actions,
/// `steps` environment steps in total (rounded up to whole vector steps), on this thread.
/// `steps = 0` and `num_envs = 0` are refused.
pub fn bench(
    env_id: &str,
    discretize: Option<usize>,
    steps: u64,
    num_envs: usize,
    seed: u64,
) -> Result<BenchResult, EnvError> {
    if steps == 0 {
        return Err(EnvError::Invalid(
            "bench: --steps must be at least 1, got 0".into(),
        ));
    }
    if num_envs == 0 {
        return Err(EnvError::Invalid(
            "bench: --num-envs must be at least 1, got 0".into(),
        ));
    }
    let mut venv = VecEnv::new(env_id, discretize, num_envs)?;
    let mut rng = NpRandom::from_seed(seed.wrapping_add(0x5eed));
    let space = venv.action_space().clone();
    let iters = steps.div_ceil(num_envs as u64);
    let mut actions: Vec<Action> = vec![Action::Discrete(0); num_envs];
    let start = Instant::now();
    venv.reset(Some(seed));
    for _ in 0..iters {
        for a in actions.iter_mut() {
            *a = match &space {
                Space::Discrete(n) => Action::Discrete(rng.below(*n as u64) as usize),
                Space::Box { low, high } => Action::Continuous(
                    low.iter()
                        .zip(high)
                        .map(|(&l, &h)| rng.uniform(l as f64, h as f64) as f32)
                        .collect(),
                ),
            };
        }
        venv.step(&actions)?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let total = iters * num_envs as u64;
    Ok(BenchResult {
        env: match discretize {
            Some(n) => format!("{env_id} (discretize {n})"),
            None => env_id.to_string(),
        },
        steps: total,
        seconds,
        steps_per_sec: if seconds > 0.0 {
            total as f64 / seconds
        } else {
            f64::INFINITY
        },
    })
}
