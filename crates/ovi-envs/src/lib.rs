//! # ovi-envs — Gymnasium-faithful environments
//!
//! Key types:
//! - [`Env`]: Gymnasium's `reset`/`step` contract (`terminated` vs `truncated`).
//! - [`Space`]: observation and action spaces (`Discrete`, `Box`).
//! - [`Action`]: a discrete index or a continuous vector.
//! - [`Step`]: what one `step` returns.
//! - [`make`] / [`make_discretized`] / [`list`]: the registry by Gymnasium id
//!   (environments come wrapped in their [`wrappers::TimeLimit`]).
//! - [`VecEnv`]: many environments with same-step autoreset, for PPO.
//! - [`seeding::NpRandom`]: numpy's `SeedSequence` + `PCG64` + `Generator.uniform`.
//! - [`commands`]: `replay` and `bench`, the library side of `ovi env`.
//!
//! Observations are `f32`, as Gymnasium returns them; environments keep their internal
//! state at Gymnasium's precision (usually `f64`).

use thiserror::Error;

pub mod acrobot;
mod box2d;
pub mod cartpole;
pub mod commands;
pub mod lunar_lander;
pub mod mountain_car;
pub mod pendulum;
pub mod registry;
pub mod seeding;
pub mod vec_env;
pub mod wrappers;

pub use registry::{list, make, make_discretized, make_with};
pub use seeding::NpRandom;
pub use vec_env::{VecEnv, VecStep};

/// An observation or action space, as in `gymnasium.spaces`.
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// `Discrete(n)`: integers `0..n`.
    Discrete(usize),
    /// `Box(low, high)` of `f32`, one bound per dimension.
    Box { low: Vec<f32>, high: Vec<f32> },
}

impl Space {
    /// Number of dimensions of a `Box`, or 1 for `Discrete`.
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete(_) => 1,
            Space::Box { low, .. } => low.len(),
        }
    }
}

/// One action handed to [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Discrete(usize),
    Continuous(Vec<f32>),
}

/// The result of one [`Env::step`], Gymnasium's `(obs, reward, terminated, truncated)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub obs: Vec<f32>,
    pub reward: f64,
    /// The MDP reached a terminal state.
    pub terminated: bool,
    /// The episode was cut short (time limit).
    pub truncated: bool,
}

/// Errors an environment reports instead of panicking.
#[derive(Debug, Error, PartialEq)]
pub enum EnvError {
    #[error("action {action:?} is not in the action space {space:?}")]
    InvalidAction { action: Action, space: Space },
    #[error("step called before reset, or after the episode ended; call reset first")]
    NeedsReset,
    #[error("unknown environment id {0:?}; `ovi env list` shows the known ones")]
    UnknownEnv(String),
    #[error("{0}")]
    Invalid(String),
}

/// Gymnasium's environment contract.
///
/// `reset(Some(seed))` reseeds the environment's generator exactly as Gymnasium's
/// `env.reset(seed=seed)` does; `reset(None)` continues the current stream.
pub trait Env: Send {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32>;
    fn step(&mut self, action: &Action) -> Result<Step, EnvError>;
    fn observation_space(&self) -> Space;
    fn action_space(&self) -> Space;
    /// Gymnasium id, e.g. `"CartPole-v1"`.
    fn id(&self) -> &str;
}
