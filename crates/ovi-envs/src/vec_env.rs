//! [`VecEnv`]: many environments stepped together with automatic resets.
//!
//! Autoreset mode: **same-step**, i.e. Gymnasium 1.x's `AutoresetMode.SAME_STEP` (also what
//! Stable-Baselines3's `VecEnv` does). When sub-environment `i` ends an episode on a step,
//! that step's `obs[i]` is already the first observation of the next episode (from an
//! unseeded `reset`, which continues env `i`'s random stream), and the observation that
//! ended the episode is kept in `final_obs[i]`. Gymnasium's *default* is `NEXT_STEP` (the
//! reset happens on the following `step` call, whose action is ignored); we do not copy
//! that because PPO wants every step to carry a real transition.
//!
//! Seeding: `reset(Some(seed))` seeds sub-environment `i` with `seed + i`, as Gymnasium's
//! `SyncVectorEnv.reset(seed=seed)` does; `reset(None)` continues every stream.

use crate::registry::make_with;
use crate::wrappers::action_in_space;
use crate::{Action, Env, EnvError, Space};

/// What one [`VecEnv::step`] returns; observations are flattened row-major
/// (`num_envs × obs_dim`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VecStep {
    pub obs: Vec<f32>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// The observation that ended sub-environment `i`'s episode on this step, if it ended.
    pub final_obs: Vec<Option<Vec<f32>>>,
    /// `(return, length)` of the episode sub-environment `i` finished on this step.
    pub episode: Vec<Option<(f64, usize)>>,
}

/// Largest `num_envs` of a [`VecEnv`] (each sub-environment is a separate simulator).
pub const MAX_NUM_ENVS: usize = 1 << 16;

/// A vector of environments of one id with same-step autoreset.
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    obs_dim: usize,
    action_space: Space,
    observation_space: Space,
    ep_return: Vec<f64>,
    ep_len: Vec<usize>,
    started: bool,
    out: VecStep,
}

impl VecEnv {
    /// `num_envs` copies of `make_with(id, discretize)`.
    pub fn new(id: &str, discretize: Option<usize>, num_envs: usize) -> Result<Self, EnvError> {
        if num_envs == 0 || num_envs > MAX_NUM_ENVS {
            return Err(EnvError::Invalid(format!(
                "num_envs must be in 1..={MAX_NUM_ENVS}, got {num_envs}"
            )));
        }
        let envs = (0..num_envs)
            .map(|_| make_with(id, discretize))
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_envs(envs)
    }

    /// Wraps already-built environments; they must share their spaces.
    pub fn from_envs(envs: Vec<Box<dyn Env>>) -> Result<Self, EnvError> {
        let first = envs
            .first()
            .ok_or_else(|| EnvError::Invalid("a VecEnv needs at least one environment".into()))?;
        let action_space = first.action_space();
        let observation_space = first.observation_space();
        if envs
            .iter()
            .any(|e| e.action_space() != action_space || e.observation_space() != observation_space)
        {
            return Err(EnvError::Invalid(
                "all environments of a VecEnv must have the same spaces".into(),
            ));
        }
        let n = envs.len();
        Ok(VecEnv {
            obs_dim: observation_space.dim(),
            action_space,
            observation_space,
            envs,
            ep_return: vec![0.0; n],
            ep_len: vec![0; n],
            started: false,
            out: VecStep {
                obs: Vec::new(),
                rewards: vec![0.0; n],
                terminated: vec![false; n],
                truncated: vec![false; n],
                final_obs: vec![None; n],
                episode: vec![None; n],
            },
        })
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The single environment's action space.
    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// The single environment's observation space.
    pub fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    /// Resets every sub-environment (env `i` with `seed + i`); returns the flattened
    /// observations.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        let mut obs = Vec::with_capacity(self.envs.len() * self.obs_dim);
        for (i, env) in self.envs.iter_mut().enumerate() {
            obs.extend(env.reset(seed.map(|s| s.wrapping_add(i as u64))));
        }
        self.ep_return.iter_mut().for_each(|r| *r = 0.0);
        self.ep_len.iter_mut().for_each(|l| *l = 0);
        self.started = true;
        obs
    }

    /// Steps every sub-environment with its action. All actions are checked before any
    /// environment moves, so an error leaves the VecEnv unchanged.
    pub fn step(&mut self, actions: &[Action]) -> Result<&VecStep, EnvError> {
        if !self.started {
            return Err(EnvError::NeedsReset);
        }
        if actions.len() != self.envs.len() {
            return Err(EnvError::Invalid(format!(
                "VecEnv::step got {} actions for {} environments",
                actions.len(),
                self.envs.len()
            )));
        }
        if let Some((i, a)) = actions
            .iter()
            .enumerate()
            .find(|(_, a)| !action_in_space(&self.action_space, a))
        {
            return Err(EnvError::Invalid(format!(
                "action {a:?} of environment {i} is not in the action space {:?}",
                self.action_space
            )));
        }
        let d = self.obs_dim;
        self.out.obs.resize(self.envs.len() * d, 0.0);
        for (i, (env, a)) in self.envs.iter_mut().zip(actions).enumerate() {
            let slot = &mut self.out.obs[i * d..(i + 1) * d];
            let s = env.step_into(a, slot)?;
            self.ep_return[i] += s.reward;
            self.ep_len[i] += 1;
            self.out.rewards[i] = s.reward;
            self.out.terminated[i] = s.terminated;
            self.out.truncated[i] = s.truncated;
            if s.terminated || s.truncated {
                self.out.episode[i] = Some((self.ep_return[i], self.ep_len[i]));
                self.ep_return[i] = 0.0;
                self.ep_len[i] = 0;
                self.out.final_obs[i] = Some(slot.to_vec());
                let first = env.reset(None);
                if first.len() != d {
                    return Err(EnvError::Invalid(format!(
                        "environment {i} returned a {}-long observation, expected {d}",
                        first.len()
                    )));
                }
                slot.copy_from_slice(&first);
            } else {
                self.out.final_obs[i] = None;
                self.out.episode[i] = None;
            }
        }
        Ok(&self.out)
    }

    /// [`VecEnv::step`] for discrete action spaces.
    pub fn step_discrete(&mut self, actions: &[usize]) -> Result<&VecStep, EnvError> {
        let a: Vec<Action> = actions.iter().map(|&a| Action::Discrete(a)).collect();
        self.step(&a)
    }
}
