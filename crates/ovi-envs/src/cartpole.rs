//! CartPole-v1, a line-by-line port of `gymnasium/envs/classic_control/cartpole.py`
//! (Gymnasium 1.4, Euler integrator, default reward of +1 per step).
//!
//! The state is `float64` (numpy's `uniform` output and `np.array(..., float64)` in `step`);
//! observations are that state cast to `f32`.

use crate::seeding::NpRandom;
use crate::{check_obs_len, Action, Env, EnvError, Outcome, Space, Step};

const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASSPOLE + MASSCART;
const LENGTH: f64 = 0.5;
const POLEMASS_LENGTH: f64 = MASSPOLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const X_THRESHOLD: f64 = 2.4;

/// `12 * 2 * math.pi / 360`, evaluated left to right as Python does.
fn theta_threshold() -> f64 {
    12.0 * 2.0 * std::f64::consts::PI / 360.0
}

/// The cart-pole system of Barto, Sutton and Anderson, as Gymnasium implements it.
#[derive(Debug, Clone)]
pub struct CartPole {
    rng: NpRandom,
    state: Option<[f64; 4]>,
    done: bool,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    pub fn new() -> Self {
        CartPole {
            rng: NpRandom::from_seed(0),
            state: None,
            done: false,
        }
    }

    fn obs(s: &[f64; 4]) -> [f32; 4] {
        s.map(|v| v as f32)
    }

    /// The internal `float64` state, if reset.
    pub fn state(&self) -> Option<[f64; 4]> {
        self.state
    }
}

impl Env for CartPole {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(s) = seed {
            self.rng = NpRandom::from_seed(s);
        }
        let mut s = [0.0; 4];
        for v in &mut s {
            *v = self.rng.uniform(-0.05, 0.05);
        }
        self.state = Some(s);
        self.done = false;
        Self::obs(&s).to_vec()
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let mut obs = vec![0.0; 4];
        let o = self.step_into(action, &mut obs)?;
        Ok(o.with_obs(obs))
    }

    fn step_into(&mut self, action: &Action, obs: &mut [f32]) -> Result<Outcome, EnvError> {
        check_obs_len(obs, 4)?;
        let a = match action {
            Action::Discrete(a) if *a < 2 => *a,
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: self.action_space(),
                })
            }
        };
        let [mut x, mut x_dot, mut theta, mut theta_dot] = match self.state {
            Some(s) if !self.done => s,
            _ => return Err(EnvError::NeedsReset),
        };
        let force = if a == 1 { FORCE_MAG } else { -FORCE_MAG };
        let costheta = theta.cos();
        let sintheta = theta.sin();
        let temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / TOTAL_MASS));
        let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        x += TAU * x_dot;
        x_dot += TAU * xacc;
        theta += TAU * theta_dot;
        theta_dot += TAU * thetaacc;
        let s = [x, x_dot, theta, theta_dot];
        self.state = Some(s);
        let th = theta_threshold();
        // Gymnasium's four comparisons (not a range test: they differ on NaN).
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -th || theta > th;
        self.done = terminated;
        obs.copy_from_slice(&Self::obs(&s));
        Ok(Outcome {
            reward: 1.0,
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        let th = theta_threshold();
        let high = [
            (X_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
            (th * 2.0) as f32,
            f32::INFINITY,
        ];
        Space::Box {
            low: high.iter().map(|v| -v).collect(),
            high: high.to_vec(),
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete(2)
    }

    fn id(&self) -> &str {
        "CartPole-v1"
    }
}
