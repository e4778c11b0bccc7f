//! Pendulum-v1, a port of `gymnasium/envs/classic_control/pendulum.py` (Gymnasium 1.4).
//!
//! The action is a `Box(-2, 2, (1,), float32)` torque; like Gymnasium we *clip* torques
//! outside `[-2, 2]` rather than reject them (only NaN and wrong lengths are errors).
//! Mixed precision is reproduced exactly: under numpy 2's promotion rules (NEP 50)
//! `0.001 * u**2` and `3.0 / (m * l**2) * u` are computed in `float32` because `u` is a
//! `float32` scalar, and then promoted to `float64` when added to the `float64` state terms.

use std::f64::consts::PI;

use crate::seeding::NpRandom;
use crate::{check_obs_len, py_pow2, Action, Env, EnvError, Outcome, Space, Step};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;

/// The inverted-pendulum swing-up task (never terminates; TimeLimit truncates at 200).
#[derive(Debug, Clone)]
pub struct Pendulum {
    rng: NpRandom,
    state: Option<[f64; 2]>,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

/// numpy's float64 `%` (`npy_divmod`): the result takes the sign of the divisor.
fn py_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 {
        if (b < 0.0) != (m < 0.0) {
            m + b
        } else {
            m
        }
    } else {
        0.0f64.copysign(b)
    }
}

/// `((x + np.pi) % (2 * np.pi)) - np.pi`.
fn angle_normalize(x: f64) -> f64 {
    py_mod(x + PI, 2.0 * PI) - PI
}

impl Pendulum {
    pub fn new() -> Self {
        Pendulum {
            rng: NpRandom::from_seed(0),
            state: None,
        }
    }

    fn obs(s: &[f64; 2]) -> [f32; 3] {
        [s[0].cos() as f32, s[0].sin() as f32, s[1] as f32]
    }

    /// The internal state `[theta, theta_dot]`, if reset.
    pub fn state(&self) -> Option<[f64; 2]> {
        self.state
    }
}

impl Env for Pendulum {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(s) = seed {
            self.rng = NpRandom::from_seed(s);
        }
        // uniform(low=-[pi, 1], high=[pi, 1]): numpy's `low + (high - low) * u`.
        let s = [self.rng.uniform(-PI, PI), self.rng.uniform(-1.0, 1.0)];
        self.state = Some(s);
        Self::obs(&s).to_vec()
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let mut obs = vec![0.0; 3];
        let o = self.step_into(action, &mut obs)?;
        Ok(o.with_obs(obs))
    }

    fn step_into(&mut self, action: &Action, obs: &mut [f32]) -> Result<Outcome, EnvError> {
        check_obs_len(obs, 3)?;
        let u = match action {
            Action::Continuous(v) if v.len() == 1 && !v[0].is_nan() => v[0],
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: self.action_space(),
                })
            }
        };
        let [th, thdot] = self.state.ok_or(EnvError::NeedsReset)?;
        let u = u.clamp(-MAX_TORQUE, MAX_TORQUE);
        let an = angle_normalize(th);
        // `angle_normalize(th) ** 2 + 0.1 * thdot**2 + 0.001 * (u**2)`: `**` is C `pow`.
        let costs =
            py_pow2(an) + 0.1 * py_pow2(thdot) + (0.001f32 * u.powf(std::hint::black_box(2.0))) as f64;
        let newthdot =
            thdot + (3.0 * G / (2.0 * L) * th.sin() + ((3.0 / (M * L * L)) as f32 * u) as f64) * DT;
        let newthdot = newthdot.clamp(-MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * DT;
        let s = [newth, newthdot];
        self.state = Some(s);
        obs.copy_from_slice(&Self::obs(&s));
        Ok(Outcome {
            reward: -costs,
            terminated: false,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0, -1.0, -MAX_SPEED as f32],
            high: vec![1.0, 1.0, MAX_SPEED as f32],
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-MAX_TORQUE],
            high: vec![MAX_TORQUE],
        }
    }

    fn id(&self) -> &str {
        "Pendulum-v1"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn py_mod_follows_divisor_sign() {
        assert_eq!(py_mod(-1.0, 3.0), 2.0);
        assert_eq!(py_mod(1.0, 3.0), 1.0);
        assert_eq!(py_mod(4.0, 2.0), 0.0);
        assert!(angle_normalize(3.5 * PI).abs() <= PI);
    }
}
