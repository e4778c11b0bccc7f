//! Acrobot-v1, a port of `gymnasium/envs/classic_control/acrobot.py` (Gymnasium 1.4):
//! "book" dynamics (Sutton & Barto), one RK4 step of `dt = 0.2`, no torque noise.
//!
//! Precision follows Gymnasium exactly: `reset` draws in `float64` and then casts the
//! state to `float32` (`.astype(np.float32)`); `step` appends the torque, which promotes
//! to `float64`, so every later state is `float64`.

use std::f64::consts::PI;

use crate::seeding::NpRandom;
use crate::{check_obs_len, py_pow2, Action, Env, EnvError, Outcome, Space, Step};

const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];

/// The two-link underactuated pendulum swing-up task.
#[derive(Debug, Clone)]
pub struct Acrobot {
    rng: NpRandom,
    state: Option<[f64; 4]>,
    done: bool,
}

impl Default for Acrobot {
    fn default() -> Self {
        Self::new()
    }
}

/// Gymnasium's `wrap(x, m, M)`: shift by whole periods into `[m, M]`.
fn wrap(mut x: f64, m: f64, big_m: f64) -> f64 {
    let diff = big_m - m;
    while x > big_m {
        x -= diff;
    }
    while x < m {
        x += diff;
    }
    x
}

/// Gymnasium's `bound(x, m, M)` = `min(max(x, m), M)` (Python builtins).
fn bound(x: f64, m: f64, big_m: f64) -> f64 {
    let lo = if m > x { m } else { x };
    if big_m < lo {
        big_m
    } else {
        lo
    }
}

/// `_dsdt` with the "book" equations; `a` is the torque. Expressions keep Python's
/// left-to-right evaluation order so results are bit-identical; `**2` of a variable is C
/// `pow` ([`py_pow2`]), of a constant it is exact (`0.5**2`, `1.0**2`).
fn dsdt(s: &[f64; 4], a: f64) -> [f64; 4] {
    let m1 = LINK_MASS_1;
    let m2 = LINK_MASS_2;
    let l1 = LINK_LENGTH_1;
    let lc1 = LINK_COM_POS_1;
    let lc2 = LINK_COM_POS_2;
    let i1 = LINK_MOI;
    let i2 = LINK_MOI;
    let g = 9.8;
    let [theta1, theta2, dtheta1, dtheta2] = *s;
    let d1 = m1 * (lc1 * lc1) + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * theta2.cos()) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * py_pow2(dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * py_pow2(dtheta1) * theta2.sin() - phi2)
        / (m2 * (lc2 * lc2) + i2 - py_pow2(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// One RK4 step over `t = [0, dt]`, exactly as Gymnasium's `rk4` computes it
/// (`y0 + dt2 * k` per element, then `y0 + dt / 6.0 * (k1 + 2*k2 + 2*k3 + k4)`).
/// The torque component's derivative is 0, so it stays constant.
fn rk4(y0: &[f64; 4], a: f64) -> [f64; 4] {
    let dt = DT - 0.0;
    let dt2 = dt / 2.0;
    let add = |y: &[f64; 4], h: f64, k: &[f64; 4]| -> [f64; 4] {
        [y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2], y[3] + h * k[3]]
    };
    let k1 = dsdt(y0, a);
    let k2 = dsdt(&add(y0, dt2, &k1), a);
    let k3 = dsdt(&add(y0, dt2, &k2), a);
    let k4 = dsdt(&add(y0, dt, &k3), a);
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

impl Acrobot {
    pub fn new() -> Self {
        Acrobot {
            rng: NpRandom::from_seed(0),
            state: None,
            done: false,
        }
    }

    fn obs(s: &[f64; 4]) -> [f32; 6] {
        [
            s[0].cos() as f32,
            s[0].sin() as f32,
            s[1].cos() as f32,
            s[1].sin() as f32,
            s[2] as f32,
            s[3] as f32,
        ]
    }

    /// The internal state `[theta1, theta2, dtheta1, dtheta2]`, if reset.
    pub fn state(&self) -> Option<[f64; 4]> {
        self.state
    }
}

impl Env for Acrobot {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(s) = seed {
            self.rng = NpRandom::from_seed(s);
        }
        let mut s = [0.0; 4];
        for v in &mut s {
            // `.astype(np.float32)`, later promoted back to float64.
            *v = self.rng.uniform(-0.1, 0.1) as f32 as f64;
        }
        self.state = Some(s);
        self.done = false;
        Self::obs(&s).to_vec()
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let mut obs = vec![0.0; 6];
        let o = self.step_into(action, &mut obs)?;
        Ok(o.with_obs(obs))
    }

    fn step_into(&mut self, action: &Action, obs: &mut [f32]) -> Result<Outcome, EnvError> {
        check_obs_len(obs, 6)?;
        let a = match action {
            Action::Discrete(a) if *a < 3 => *a,
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: self.action_space(),
                })
            }
        };
        let s = match self.state {
            Some(s) if !self.done => s,
            _ => return Err(EnvError::NeedsReset),
        };
        let mut ns = rk4(&s, AVAIL_TORQUE[a]);
        ns[0] = wrap(ns[0], -PI, PI);
        ns[1] = wrap(ns[1], -PI, PI);
        ns[2] = bound(ns[2], -MAX_VEL_1, MAX_VEL_1);
        ns[3] = bound(ns[3], -MAX_VEL_2, MAX_VEL_2);
        self.state = Some(ns);
        let terminated = -ns[0].cos() - (ns[1] + ns[0]).cos() > 1.0;
        self.done = terminated;
        obs.copy_from_slice(&Self::obs(&ns));
        Ok(Outcome {
            reward: if terminated { 0.0 } else { -1.0 },
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        let high = vec![1.0, 1.0, 1.0, 1.0, MAX_VEL_1 as f32, MAX_VEL_2 as f32];
        Space::Box {
            low: high.iter().map(|v| -v).collect(),
            high,
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete(3)
    }

    fn id(&self) -> &str {
        "Acrobot-v1"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_bound_follow_gymnasium() {
        assert_eq!(wrap(3.0 * PI, -PI, PI), 3.0 * PI - 2.0 * PI);
        assert_eq!(wrap(-4.0, -PI, PI), -4.0 + 2.0 * PI);
        assert_eq!(bound(100.0, -1.0, 1.0), 1.0);
        assert_eq!(bound(-100.0, -1.0, 1.0), -1.0);
        assert_eq!(bound(0.5, -1.0, 1.0), 0.5);
    }
}
