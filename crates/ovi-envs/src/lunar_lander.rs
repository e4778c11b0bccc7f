//! Gymnasium 1.x `LunarLander-v3`, discrete actions, default parameters (gravity −10,
//! no wind, no turbulence), on Box2D 2.3 physics ported to Rust in `physics/`, which
//! rounds exactly like the Box2D inside pybox2d 2.3.10 (see `physics/README.md`).
//!
//! This is a line-by-line port of `gymnasium/envs/box2d/lunar_lander.py`. Every value is
//! computed at the precision Python computes it: Python floats are `f64`, Box2D stores
//! `f32`, so world quantities are read as `f32` and widened, engine impulses and
//! positions are computed in `f64` and narrowed only when handed to Box2D, and the
//! reward and the `|x| >= 1` test use the `f64` state before it is cast to the `f32`
//! observation. Particles are not created: Gymnasium 1.x only creates them when a
//! render mode is set, and even then they are separate bodies that collide only with
//! the ground (category 0x100, mask 0x001), never with the lander or legs (checked: 20
//! Gymnasium episodes with `render_mode="rgb_array"`, which creates particles, gave the
//! same observations and rewards bit for bit as with `render_mode=None`).

use crate::physics::{Body, Filter, Material, Revolute, World, TAG_LANDER, TAG_LEG0, TAG_LEG1, TAG_MOON};
use crate::seeding::NpRandom;
use crate::{Action, Env, EnvError, Space, Step};

const FPS: f64 = 50.0;
const SCALE: f64 = 30.0;
const MAIN_ENGINE_POWER: f64 = 13.0;
const SIDE_ENGINE_POWER: f64 = 0.6;
const INITIAL_RANDOM: f64 = 1000.0;
const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
const LEG_AWAY: f64 = 20.0;
const LEG_DOWN: f64 = 18.0;
const LEG_W: f64 = 2.0;
const LEG_H: f64 = 8.0;
const LEG_SPRING_TORQUE: f64 = 40.0;
const SIDE_ENGINE_HEIGHT: f64 = 14.0;
const SIDE_ENGINE_AWAY: f64 = 12.0;
const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
const VIEWPORT_W: f64 = 600.0;
const VIEWPORT_H: f64 = 400.0;
const CHUNKS: usize = 11;
const GRAVITY: f64 = -10.0;

/// One episode's Box2D world. A fresh one is built on every reset, as Gymnasium v3 does
/// (reusing a world leaks broad-phase and contact ordering between episodes).
struct Sim {
    world: World,
    lander: Body,
    /// Moon, lander, legs.
    #[cfg_attr(not(test), allow(dead_code))]
    bodies: Vec<Body>,
}

/// Terrain and helipad geometry of the current episode (Gymnasium's `helipad_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Helipad {
    pub x1: f64,
    pub x2: f64,
    pub y: f64,
}

/// `gymnasium.make("LunarLander-v3")` without the `TimeLimit` (1000 steps) wrapper.
///
/// Observation: 8 × `f32` (x, y, vx, vy, angle, angular velocity, leg contacts);
/// actions `Discrete(4)`: 0 noop, 1 left engine, 2 main engine, 3 right engine; or, for
/// [`LunarLander::continuous`], `Box(-1, 1, (2,))` throttles (clipped, as Gymnasium
/// does; NaN and wrong lengths are refused).
pub struct LunarLander {
    /// `LunarLanderContinuous-v3` (`continuous=True`) rather than the discrete v3.
    continuous: bool,
    rng: Option<NpRandom>,
    sim: Option<Sim>,
    helipad: Helipad,
    terrain_y: [f64; CHUNKS],
    prev_shaping: Option<f64>,
    done: bool,
}

impl Default for LunarLander {
    fn default() -> Self {
        Self::new()
    }
}

impl LunarLander {
    pub fn new() -> Self {
        Self::with_actions(false)
    }

    /// `gymnasium.make("LunarLanderContinuous-v3")` without its TimeLimit: actions are
    /// `Box(-1, 1, (2,), float32)`, main throttle then lateral throttle.
    pub fn continuous() -> Self {
        Self::with_actions(true)
    }

    fn with_actions(continuous: bool) -> Self {
        LunarLander {
            continuous,
            rng: None,
            sim: None,
            helipad: Helipad {
                x1: 0.0,
                x2: 0.0,
                y: 0.0,
            },
            terrain_y: [0.0; CHUNKS],
            prev_shaping: None,
            done: true,
        }
    }

    /// Helipad of the current episode.
    pub fn helipad(&self) -> Helipad {
        self.helipad
    }

    /// Every body's state (moon, lander, legs), for the differential test.
    #[cfg(test)]
    pub(crate) fn body_states(&self) -> Vec<crate::physics::BodyState> {
        let sim = self.sim.as_ref().expect("reset first");
        sim.bodies.iter().map(|&b| sim.world.state(b)).collect()
    }

    /// Terrain heights `smooth_y` at the 11 chunk boundaries of the current episode.
    pub fn terrain(&self) -> [f64; CHUNKS] {
        self.terrain_y
    }

    fn build_world(&mut self) -> Sim {
        let rng = self.rng.as_mut().expect("rng is set before build_world");
        let mut world = World::new(0.0, GRAVITY as f32);

        let w = VIEWPORT_W / SCALE;
        let h = VIEWPORT_H / SCALE;

        // Terrain.
        let mut height = [0.0f64; CHUNKS + 1];
        for v in height.iter_mut() {
            *v = rng.uniform(0.0, h / 2.0);
        }
        let chunk_x: Vec<f64> = (0..CHUNKS).map(|i| w / (CHUNKS - 1) as f64 * i as f64).collect();
        let helipad_y = h / 4.0;
        self.helipad = Helipad {
            x1: chunk_x[CHUNKS / 2 - 1],
            x2: chunk_x[CHUNKS / 2 + 1],
            y: helipad_y,
        };
        for v in &mut height[CHUNKS / 2 - 2..=CHUNKS / 2 + 2] {
            *v = helipad_y;
        }
        // Python's `height[i - 1]` at i = 0 is `height[-1]`, the last of the 12 heights.
        let mut smooth_y = [0.0f64; CHUNKS];
        for (i, s) in smooth_y.iter_mut().enumerate() {
            let prev = if i == 0 { height[CHUNKS] } else { height[i - 1] };
            *s = 0.33 * (prev + height[i] + height[i + 1]);
        }
        self.terrain_y = smooth_y;

        // The moon: pybox2d's `CreateStaticBody(shapes=edgeShape(...))` uses a default
        // fixture definition (friction 0.2, density 0), then come the terrain edges.
        let moon = world.create_body(false, (0.0, 0.0), 0.0, TAG_MOON);
        world.add_edge(moon, (0.0, 0.0), v2(w, 0.0), 0.0, 0.2);
        for i in 0..CHUNKS - 1 {
            world.add_edge(
                moon,
                v2(chunk_x[i], smooth_y[i]),
                v2(chunk_x[i + 1], smooth_y[i + 1]),
                0.0,
                0.1,
            );
        }

        // The lander: collides only with the ground (category 0x0010, mask 0x001).
        let initial_y = VIEWPORT_H / SCALE;
        let initial_x = VIEWPORT_W / SCALE / 2.0;
        let lander = world.create_body(true, v2(initial_x, initial_y), 0.0, TAG_LANDER);
        let verts: Vec<(f32, f32)> = LANDER_POLY
            .iter()
            .map(|&(x, y)| v2(x / SCALE, y / SCALE))
            .collect();
        let lander_material = Material {
            density: 5.0,
            friction: 0.1,
            restitution: 0.0,
        };
        let lander_filter = Filter {
            category: 0x0010,
            mask: 0x001,
        };
        world.add_polygon(lander, &verts, lander_material, lander_filter);
        // Python evaluates the tuple left to right: the x draw first, then y.
        let fx = rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        let fy = rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        world.apply_force_to_center(lander, v2(fx, fy), true);
        let lander_angle = world.state(lander).angle;

        // The legs (friction is pybox2d's default 0.2).
        let mut bodies = vec![moon, lander];
        for (k, i) in [-1.0f64, 1.0].into_iter().enumerate() {
            let leg_angle = (i * 0.05) as f32;
            let tag = [TAG_LEG0, TAG_LEG1][k];
            let leg = world.create_body(
                true,
                v2(initial_x - i * LEG_AWAY / SCALE, initial_y),
                leg_angle,
                tag,
            );
            let leg_material = Material {
                density: 1.0,
                friction: 0.2,
                restitution: 0.0,
            };
            let leg_filter = Filter {
                category: 0x0020,
                mask: 0x001,
            };
            let (hw, hh) = v2(LEG_W / SCALE, LEG_H / SCALE);
            world.add_box(leg, hw, hh, leg_material, leg_filter);
            // pybox2d's `revoluteJointDef(bodyA=..., bodyB=...)` sets the reference angle
            // to `bodyB.angle - bodyA.angle` (Python floats, then stored as f32).
            let reference_angle = (world.state(leg).angle as f64 - lander_angle as f64) as f32;
            let (lower, upper) = if i < 0.0 {
                (0.9 - 0.5, 0.9)
            } else {
                (-0.9, -0.9 + 0.5)
            };
            let joint = Revolute {
                local_anchor_a: (0.0, 0.0),
                local_anchor_b: v2(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE),
                reference_angle,
                enable_motor: true,
                enable_limit: true,
                max_motor_torque: LEG_SPRING_TORQUE as f32,
                motor_speed: (0.3 * i) as f32,
                lower_angle: lower as f32,
                upper_angle: upper as f32,
            };
            world.create_revolute(lander, leg, &joint);
            bodies.push(leg);
        }

        Sim {
            world,
            lander,
            bodies,
        }
    }

    /// The physics step, shared by `reset` (which steps with action 0) and `step`.
    fn physics_step(&mut self, engines: Engines) -> Step {
        let rng = self.rng.as_mut().expect("rng is set after reset");
        let sim = self.sim.as_mut().expect("sim is set after reset");
        let before = sim.world.state(sim.lander);
        let angle = before.angle as f64;
        let (px, py) = (before.x as f64, before.y as f64);
        let tip = (angle.sin(), angle.cos());
        let side = (-tip.1, tip.0);
        // Both dispersion draws happen every step, whatever the action.
        let d0 = rng.uniform(-1.0, 1.0) / SCALE;
        let d1 = rng.uniform(-1.0, 1.0) / SCALE;

        // Impulses and their points are computed in f64 and narrowed only here, at the
        // call into Box2D, as pybox2d does.
        let m_power = engines.main;
        if m_power > 0.0 {
            let ox = tip.0 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) + side.0 * d1;
            let oy = -tip.1 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) - side.1 * d1;
            let impulse_pos = v2(px + ox, py + oy);
            let impulse = v2(
                -ox * MAIN_ENGINE_POWER * m_power,
                -oy * MAIN_ENGINE_POWER * m_power,
            );
            sim.world
                .apply_linear_impulse(sim.lander, impulse, impulse_pos, true);
        }

        let (direction, s_power) = engines.side.unwrap_or((0.0, 0.0));
        if engines.side.is_some() {
            let ox = tip.0 * d0 + side.0 * (3.0 * d1 + direction * SIDE_ENGINE_AWAY / SCALE);
            let oy = -tip.1 * d0 - side.1 * (3.0 * d1 + direction * SIDE_ENGINE_AWAY / SCALE);
            // Gymnasium uses 17 here where SIDE_ENGINE_HEIGHT (14) was presumably meant.
            let impulse_pos = v2(
                px + ox - tip.0 * 17.0 / SCALE,
                py + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
            );
            let impulse = v2(
                -ox * SIDE_ENGINE_POWER * s_power,
                -oy * SIDE_ENGINE_POWER * s_power,
            );
            sim.world
                .apply_linear_impulse(sim.lander, impulse, impulse_pos, true);
        }

        sim.world.step((1.0 / FPS) as f32, 6 * 30, 2 * 30);

        let after = sim.world.state(sim.lander);
        let contacts = sim.world.contacts();
        let (px, py) = (after.x as f64, after.y as f64);
        let (vx, vy) = (after.vx as f64, after.vy as f64);
        let leg = |i: usize| if contacts.legs[i] != 0 { 1.0 } else { 0.0 };
        let state: [f64; 8] = [
            (px - VIEWPORT_W / SCALE / 2.0) / (VIEWPORT_W / SCALE / 2.0),
            (py - (self.helipad.y + LEG_DOWN / SCALE)) / (VIEWPORT_H / SCALE / 2.0),
            vx * (VIEWPORT_W / SCALE / 2.0) / FPS,
            vy * (VIEWPORT_H / SCALE / 2.0) / FPS,
            after.angle as f64,
            20.0 * after.omega as f64 / FPS,
            leg(0),
            leg(1),
        ];

        let shaping = -100.0 * (state[0] * state[0] + state[1] * state[1]).sqrt()
            - 100.0 * (state[2] * state[2] + state[3] * state[3]).sqrt()
            - 100.0 * state[4].abs()
            + 10.0 * state[6]
            + 10.0 * state[7];
        let mut reward = match self.prev_shaping {
            Some(prev) => shaping - prev,
            None => 0.0,
        };
        self.prev_shaping = Some(shaping);
        reward -= m_power * 0.30;
        reward -= s_power * 0.03;

        let mut terminated = false;
        if contacts.game_over != 0 || state[0].abs() >= 1.0 {
            terminated = true;
            reward = -100.0;
        }
        if after.awake == 0 {
            terminated = true;
            reward = 100.0;
        }

        Step {
            obs: state.iter().map(|&v| v as f32).collect(),
            reward,
            terminated,
            truncated: false,
        }
    }
}

/// The engine throttles of one step, as Gymnasium's `step` derives them from the action.
#[derive(Debug, Clone, Copy)]
struct Engines {
    /// `m_power`: 0 (off), 1 (discrete main engine) or 0.5..=1 (continuous throttle).
    main: f64,
    /// `(direction, s_power)` when a side engine fires: direction ±1, power 1 (discrete)
    /// or 0.5..=1 (continuous).
    side: Option<(f64, f64)>,
}

impl Engines {
    const OFF: Engines = Engines {
        main: 0.0,
        side: None,
    };

    /// Discrete actions: 1 left engine, 2 main engine, 3 right engine.
    fn discrete(a: usize) -> Engines {
        Engines {
            main: if a == 2 { 1.0 } else { 0.0 },
            side: (a == 1 || a == 3).then_some((a as f64 - 2.0, 1.0)),
        }
    }

    /// `np.clip(action, -1, +1).astype(np.float64)`, then the main engine fires when
    /// `action[0] > 0` at `(clip(action[0], 0, 1) + 1) * 0.5` and a side engine when
    /// `|action[1]| > 0.5`, in the direction `sign(action[1])` at `clip(|action[1]|, 0.5, 1)`.
    fn continuous(a: [f32; 2]) -> Engines {
        let a0 = a[0].clamp(-1.0, 1.0) as f64;
        let a1 = a[1].clamp(-1.0, 1.0) as f64;
        Engines {
            main: if a0 > 0.0 {
                (a0.clamp(0.0, 1.0) + 1.0) * 0.5
            } else {
                0.0
            },
            side: (a1.abs() > 0.5).then(|| (a1.signum(), a1.abs().clamp(0.5, 1.0))),
        }
    }
}

/// A Python (f64) pair as pybox2d hands it to Box2D: each coordinate narrowed to f32.
fn v2(x: f64, y: f64) -> (f32, f32) {
    (x as f32, y as f32)
}

impl Env for LunarLander {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        // Seeded: reseed exactly as Gymnasium. Unseeded: continue the stream; the very
        // first unseeded reset uses seed 0, as the other ovi-envs environments do, so runs
        // stay reproducible (Gymnasium would draw OS entropy there).
        match seed {
            Some(s) => self.rng = Some(NpRandom::from_seed(s)),
            None => {
                self.rng.get_or_insert_with(|| NpRandom::from_seed(0));
            }
        }
        // Drop the old world before building the new one, as Gymnasium destroys it.
        self.sim = None;
        self.prev_shaping = None;
        let sim = self.build_world();
        self.sim = Some(sim);
        self.done = false;
        // Gymnasium's reset returns the observation of one step with action 0.
        let first = self.physics_step(Engines::OFF);
        first.obs
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        // Gymnasium clips continuous actions; NaN and wrong lengths are refused.
        let engines = match (self.continuous, action) {
            (false, Action::Discrete(a)) if *a < 4 => Engines::discrete(*a),
            (true, Action::Continuous(v)) if v.len() == 2 && !v.iter().any(|x| x.is_nan()) => {
                Engines::continuous([v[0], v[1]])
            }
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: self.action_space(),
                })
            }
        };
        if self.done {
            return Err(EnvError::NeedsReset);
        }
        let step = self.physics_step(engines);
        if step.terminated {
            self.done = true;
        }
        Ok(step)
    }

    fn observation_space(&self) -> Space {
        let pi2 = (2.0 * std::f64::consts::PI) as f32;
        Space::Box {
            low: vec![-2.5, -2.5, -10.0, -10.0, -pi2, -10.0, -0.0, -0.0],
            high: vec![2.5, 2.5, 10.0, 10.0, pi2, 10.0, 1.0, 1.0],
        }
    }

    fn action_space(&self) -> Space {
        if self.continuous {
            Space::Box {
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            }
        } else {
            Space::Discrete(4)
        }
    }

    fn id(&self) -> &str {
        if self.continuous {
            "LunarLanderContinuous-v3"
        } else {
            "LunarLander-v3"
        }
    }
}

/// Gymnasium's `heuristic(env, s)` for the discrete lander, in `f32` as NumPy 2 computes it
/// (the observation is `float32` and Python float constants are weak under NEP 50).
/// `s` must be an 8-element LunarLander observation.
pub fn heuristic(s: &[f32]) -> Result<usize, EnvError> {
    if s.len() != 8 {
        return Err(EnvError::Invalid(format!(
            "heuristic: observation has {} elements, LunarLander's have 8",
            s.len()
        )));
    }
    // `clamp` keeps a NaN as NaN, like the two `if`s in Python.
    let angle_targ = (s[0] * 0.5 + s[2] * 1.0).clamp(-0.4, 0.4);
    let hover_targ = 0.55 * s[0].abs();
    let mut angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0;
    let mut hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
    if s[6] != 0.0 || s[7] != 0.0 {
        angle_todo = 0.0;
        hover_todo = -s[3] * 0.5;
    }
    Ok(if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
        2
    } else if angle_todo < -0.05 {
        3
    } else if angle_todo > 0.05 {
        1
    } else {
        0
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_actions_are_errors() {
        let mut env = LunarLander::new();
        env.reset(Some(0));
        assert!(matches!(
            env.step(&Action::Discrete(4)),
            Err(EnvError::InvalidAction { .. })
        ));
        assert!(matches!(
            env.step(&Action::Continuous(vec![0.0, 0.0])),
            Err(EnvError::InvalidAction { .. })
        ));
        assert!(env.step(&Action::Discrete(0)).is_ok());
    }

    #[test]
    fn heuristic_rejects_wrong_length() {
        assert!(heuristic(&[0.0; 7]).is_err());
        assert_eq!(heuristic(&[0.0; 8]), Ok(0));
    }

    #[test]
    fn step_before_reset_is_an_error() {
        let mut env = LunarLander::new();
        assert_eq!(env.step(&Action::Discrete(0)), Err(EnvError::NeedsReset));
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut env = LunarLander::new();
            let mut obs = vec![env.reset(Some(seed))];
            for t in 0..200 {
                let s = env.step(&Action::Discrete(t % 4)).unwrap();
                obs.push(s.obs);
                if s.terminated {
                    break;
                }
            }
            obs
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
