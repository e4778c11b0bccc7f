//! MountainCar-v0, a port of `gymnasium/envs/classic_control/mountain_car.py` (Gymnasium 1.4).
//! State in `float64`; reward −1 per step; terminates at `position >= 0.5` with
//! non-negative velocity.

use crate::seeding::NpRandom;
use crate::{check_obs_len, Action, Env, EnvError, Outcome, Space, Step};

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;

/// The Moore (1990) mountain car with three discrete pushes (left, none, right).
#[derive(Debug, Clone)]
pub struct MountainCar {
    rng: NpRandom,
    state: Option<[f64; 2]>,
    done: bool,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

/// `np.clip` for a scalar (`min(max(x, lo), hi)`).
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

impl MountainCar {
    pub fn new() -> Self {
        MountainCar {
            rng: NpRandom::from_seed(0),
            state: None,
            done: false,
        }
    }
}

impl Env for MountainCar {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(s) = seed {
            self.rng = NpRandom::from_seed(s);
        }
        let s = [self.rng.uniform(-0.6, -0.4), 0.0];
        self.state = Some(s);
        self.done = false;
        vec![s[0] as f32, s[1] as f32]
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let mut obs = vec![0.0; 2];
        let o = self.step_into(action, &mut obs)?;
        Ok(o.with_obs(obs))
    }

    fn step_into(&mut self, action: &Action, obs: &mut [f32]) -> Result<Outcome, EnvError> {
        check_obs_len(obs, 2)?;
        let a = match action {
            Action::Discrete(a) if *a < 3 => *a,
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: self.action_space(),
                })
            }
        };
        let [mut position, mut velocity] = match self.state {
            Some(s) if !self.done => s,
            _ => return Err(EnvError::NeedsReset),
        };
        // `velocity += (action - 1) * force + cos(3 * position) * (-gravity)`: the
        // right-hand side is summed first.
        velocity += (a as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = clip(velocity, -MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = clip(position, MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        self.state = Some([position, velocity]);
        self.done = terminated;
        obs.copy_from_slice(&[position as f32, velocity as f32]);
        Ok(Outcome {
            reward: -1.0,
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![MIN_POSITION as f32, -MAX_SPEED as f32],
            high: vec![MAX_POSITION as f32, MAX_SPEED as f32],
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete(3)
    }

    fn id(&self) -> &str {
        "MountainCar-v0"
    }
}
