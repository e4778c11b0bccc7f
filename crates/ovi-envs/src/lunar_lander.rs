//! Gymnasium 1.x `LunarLander-v3`, discrete actions, default parameters (gravity −10,
//! no wind, no turbulence), on real Box2D 2.3 physics through `wrapped2d`.
//!
//! This is a line-by-line port of `gymnasium/envs/box2d/lunar_lander.py`. Every value is
//! computed at the precision Python computes it: Python floats are `f64`, Box2D stores
//! `f32`, so world quantities are read as `f32` and widened, engine impulses and
//! positions are computed in `f64` and narrowed only when handed to Box2D, and the
//! reward and the `|x| >= 1` test use the `f64` state before it is cast to the `f32`
//! observation. Particles are not created: Gymnasium 1.x only creates them when a
//! render mode is set, and even then they are separate bodies that collide only with
//! the ground (category 0x100, mask 0x001), never with the lander or legs.

use std::cell::Cell;
use std::rc::Rc;

use wrapped2d::b2;
use wrapped2d::dynamics::world::callbacks::ContactAccess;
use wrapped2d::user_data::{UserData, UserDataTypes};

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

/// Tags stored as Box2D body user data, so the contact listener can tell bodies apart.
const TAG_MOON: u8 = 0;
const TAG_LANDER: u8 = 1;
const TAG_LEG0: u8 = 2;
const TAG_LEG1: u8 = 3;

struct Tags;
impl UserDataTypes for Tags {
    type BodyData = u8;
    type JointData = ();
    type FixtureData = ();
}

/// What Gymnasium's `ContactDetector` writes: `game_over` and each leg's `ground_contact`.
#[derive(Default)]
struct ContactFlags {
    game_over: Cell<bool>,
    legs: [Cell<bool>; 2],
}

/// Gymnasium's `ContactDetector`, event for event: begin sets, end clears, in the order
/// Box2D reports them during `World::step`.
struct ContactDetector {
    flags: Rc<ContactFlags>,
}

impl b2::ContactListener<Tags> for ContactDetector {
    fn begin_contact(&mut self, c: ContactAccess<Tags>) {
        let a = *c.body_a.user_data();
        let b = *c.body_b.user_data();
        if a == TAG_LANDER || b == TAG_LANDER {
            self.flags.game_over.set(true);
        }
        for (i, tag) in [TAG_LEG0, TAG_LEG1].into_iter().enumerate() {
            if a == tag || b == tag {
                self.flags.legs[i].set(true);
            }
        }
    }

    fn end_contact(&mut self, c: ContactAccess<Tags>) {
        let a = *c.body_a.user_data();
        let b = *c.body_b.user_data();
        for (i, tag) in [TAG_LEG0, TAG_LEG1].into_iter().enumerate() {
            if a == tag || b == tag {
                self.flags.legs[i].set(false);
            }
        }
    }
}

/// One episode's Box2D world. A fresh one is built on every reset, as Gymnasium v3 does
/// (reusing a world leaks broad-phase and contact ordering between episodes).
struct Sim {
    world: b2::World<Tags>,
    lander: b2::BodyHandle,
    flags: Rc<ContactFlags>,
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
/// actions `Discrete(4)`: 0 noop, 1 left engine, 2 main engine, 3 right engine.
pub struct LunarLander {
    rng: Option<NpRandom>,
    sim: Option<Sim>,
    helipad: Helipad,
    terrain_y: [f64; CHUNKS],
    prev_shaping: Option<f64>,
    done: bool,
}

// SAFETY: `World` holds raw pointers to the C++ world and `Rc`s shared only with that
// world's own contact listener; every one of them is owned by this struct, never handed
// out, and moves with it. Box2D 2.3 keeps no thread-local state; its only globals are
// profiling counters (b2_gjkCalls, b2_toiCalls, ...) that the simulation never reads.
unsafe impl Send for LunarLander {}

impl Default for LunarLander {
    fn default() -> Self {
        Self::new()
    }
}

impl LunarLander {
    pub fn new() -> Self {
        LunarLander {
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

    /// Terrain heights `smooth_y` at the 11 chunk boundaries of the current episode.
    pub fn terrain(&self) -> [f64; CHUNKS] {
        self.terrain_y
    }

    fn build_world(&mut self) -> Sim {
        let rng = self.rng.as_mut().expect("rng is set before build_world");
        let mut world = b2::World::<Tags>::new(&vec2(0.0, GRAVITY));
        let flags = Rc::new(ContactFlags::default());
        world.set_contact_listener(Box::new(ContactDetector {
            flags: flags.clone(),
        }));

        let w = VIEWPORT_W / SCALE;
        let h = VIEWPORT_H / SCALE;

        // Terrain.
        let mut height = [0.0f64; CHUNKS + 1];
        for v in height.iter_mut() {
            *v = rng.uniform(0.0, h / 2.0);
        }
        let chunk_x: Vec<f64> = (0..CHUNKS)
            .map(|i| w / (CHUNKS - 1) as f64 * i as f64)
            .collect();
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
            let prev = if i == 0 {
                height[CHUNKS]
            } else {
                height[i - 1]
            };
            *s = 0.33 * (prev + height[i] + height[i + 1]);
        }
        self.terrain_y = smooth_y;

        // The moon: pybox2d's `CreateStaticBody(shapes=edgeShape(...))` uses a default
        // fixture definition (friction 0.2, density 0), then the terrain edges.
        let moon = world.create_body_with(&b2::BodyDef::new(), TAG_MOON);
        {
            let mut body = world.body_mut(moon);
            let ground = b2::EdgeShape::new_with(&vec2(0.0, 0.0), &vec2(w, 0.0));
            body.create_fixture(&ground, &mut b2::FixtureDef::new());
            for i in 0..CHUNKS - 1 {
                let edge = b2::EdgeShape::new_with(
                    &vec2(chunk_x[i], smooth_y[i]),
                    &vec2(chunk_x[i + 1], smooth_y[i + 1]),
                );
                let mut def = b2::FixtureDef {
                    density: 0.0,
                    friction: 0.1,
                    ..b2::FixtureDef::new()
                };
                body.create_fixture(&edge, &mut def);
            }
        }

        // The lander.
        let initial_y = VIEWPORT_H / SCALE;
        let initial_x = VIEWPORT_W / SCALE / 2.0;
        let lander_def = b2::BodyDef {
            body_type: b2::BodyType::Dynamic,
            position: vec2(initial_x, initial_y),
            angle: 0.0,
            ..b2::BodyDef::new()
        };
        let lander = world.create_body_with(&lander_def, TAG_LANDER);
        {
            let verts: Vec<b2::Vec2> = LANDER_POLY
                .iter()
                .map(|&(x, y)| vec2(x / SCALE, y / SCALE))
                .collect();
            let shape = b2::PolygonShape::new_with(&verts);
            let mut def = b2::FixtureDef {
                density: 5.0,
                friction: 0.1,
                restitution: 0.0,
                filter: b2::Filter {
                    category_bits: 0x0010,
                    mask_bits: 0x001,
                    group_index: 0,
                },
                ..b2::FixtureDef::new()
            };
            let mut body = world.body_mut(lander);
            body.create_fixture(&shape, &mut def);
            // Python evaluates the tuple left to right: x draw first, then y.
            let fx = rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
            let fy = rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
            body.apply_force_to_center(&vec2(fx, fy), true);
        }

        // The legs.
        for (k, i) in [-1.0f64, 1.0].into_iter().enumerate() {
            let leg_def = b2::BodyDef {
                body_type: b2::BodyType::Dynamic,
                position: vec2(initial_x - i * LEG_AWAY / SCALE, initial_y),
                angle: (i * 0.05) as f32,
                ..b2::BodyDef::new()
            };
            let leg = world.create_body_with(&leg_def, [TAG_LEG0, TAG_LEG1][k]);
            {
                let shape =
                    b2::PolygonShape::new_box((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32);
                let mut def = b2::FixtureDef {
                    density: 1.0,
                    restitution: 0.0,
                    filter: b2::Filter {
                        category_bits: 0x0020,
                        mask_bits: 0x001,
                        group_index: 0,
                    },
                    ..b2::FixtureDef::new()
                };
                world.body_mut(leg).create_fixture(&shape, &mut def);
            }
            // pybox2d's `revoluteJointDef(bodyA=..., bodyB=...)` sets the reference angle to
            // `bodyB.angle - bodyA.angle` (Python floats, then stored as f32).
            let reference_angle = {
                let a = world.body(lander).angle() as f64;
                let b = world.body(leg).angle() as f64;
                (b - a) as f32
            };
            let (lower, upper) = if i < 0.0 {
                (0.9 - 0.5, 0.9)
            } else {
                (-0.9, -0.9 + 0.5)
            };
            let mut rjd = b2::RevoluteJointDef::new(lander, leg);
            rjd.local_anchor_a = vec2(0.0, 0.0);
            rjd.local_anchor_b = vec2(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE);
            rjd.reference_angle = reference_angle;
            rjd.enable_motor = true;
            rjd.enable_limit = true;
            rjd.max_motor_torque = LEG_SPRING_TORQUE as f32;
            rjd.motor_speed = (0.3 * i) as f32;
            rjd.lower_angle = lower as f32;
            rjd.upper_angle = upper as f32;
            world.create_joint(&rjd);
        }

        Sim {
            world,
            lander,
            flags,
        }
    }

    /// The physics step, shared by `reset` (which steps with action 0) and `step`.
    fn physics_step(&mut self, action: usize) -> Step {
        let rng = self.rng.as_mut().expect("rng is set after reset");
        let sim = self.sim.as_mut().expect("sim is set after reset");
        let (s_power, m_power);
        {
            let mut lander = sim.world.body_mut(sim.lander);
            let angle = lander.angle() as f64;
            let pos = *lander.position();
            let (px, py) = (pos.x as f64, pos.y as f64);
            let tip = (angle.sin(), angle.cos());
            let side = (-tip.1, tip.0);
            // Both dispersion draws happen every step, whatever the action.
            let d0 = rng.uniform(-1.0, 1.0) / SCALE;
            let d1 = rng.uniform(-1.0, 1.0) / SCALE;

            m_power = if action == 2 { 1.0 } else { 0.0 };
            if action == 2 {
                let ox = tip.0 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) + side.0 * d1;
                let oy = -tip.1 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) - side.1 * d1;
                let impulse_pos = vec2(px + ox, py + oy);
                lander.apply_linear_impulse(
                    &vec2(
                        -ox * MAIN_ENGINE_POWER * m_power,
                        -oy * MAIN_ENGINE_POWER * m_power,
                    ),
                    &impulse_pos,
                    true,
                );
            }

            s_power = if action == 1 || action == 3 { 1.0 } else { 0.0 };
            if action == 1 || action == 3 {
                let direction = action as f64 - 2.0;
                let ox = tip.0 * d0 + side.0 * (3.0 * d1 + direction * SIDE_ENGINE_AWAY / SCALE);
                let oy = -tip.1 * d0 - side.1 * (3.0 * d1 + direction * SIDE_ENGINE_AWAY / SCALE);
                // Gymnasium uses 17 here where SIDE_ENGINE_HEIGHT (14) was presumably meant.
                let impulse_pos = vec2(
                    px + ox - tip.0 * 17.0 / SCALE,
                    py + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
                );
                lander.apply_linear_impulse(
                    &vec2(
                        -ox * SIDE_ENGINE_POWER * s_power,
                        -oy * SIDE_ENGINE_POWER * s_power,
                    ),
                    &impulse_pos,
                    true,
                );
            }
        }

        sim.world.step((1.0 / FPS) as f32, 6 * 30, 2 * 30);

        let lander = sim.world.body(sim.lander);
        let pos = *lander.position();
        let vel = *lander.linear_velocity();
        let (px, py) = (pos.x as f64, pos.y as f64);
        let (vx, vy) = (vel.x as f64, vel.y as f64);
        let leg = |i: usize| if sim.flags.legs[i].get() { 1.0 } else { 0.0 };
        let state: [f64; 8] = [
            (px - VIEWPORT_W / SCALE / 2.0) / (VIEWPORT_W / SCALE / 2.0),
            (py - (self.helipad.y + LEG_DOWN / SCALE)) / (VIEWPORT_H / SCALE / 2.0),
            vx * (VIEWPORT_W / SCALE / 2.0) / FPS,
            vy * (VIEWPORT_H / SCALE / 2.0) / FPS,
            lander.angle() as f64,
            20.0 * lander.angular_velocity() as f64 / FPS,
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
        if sim.flags.game_over.get() || state[0].abs() >= 1.0 {
            terminated = true;
            reward = -100.0;
        }
        if !lander.is_awake() {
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

fn vec2(x: f64, y: f64) -> b2::Vec2 {
    b2::Vec2 {
        x: x as f32,
        y: y as f32,
    }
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
        let first = self.physics_step(0);
        first.obs
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let a = match action {
            Action::Discrete(a) if *a < 4 => *a,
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
        let step = self.physics_step(a);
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
        Space::Discrete(4)
    }

    fn id(&self) -> &str {
        "LunarLander-v3"
    }
}

/// Gymnasium's `heuristic(env, s)` for the discrete lander, in `f32` as NumPy 2 computes it
/// (the observation is `float32` and Python float constants are weak under NEP 50).
pub fn heuristic(s: &[f32]) -> usize {
    // `clamp` keeps a NaN as NaN, like the two `if`s in Python.
    let angle_targ = (s[0] * 0.5 + s[2] * 1.0).clamp(-0.4, 0.4);
    let hover_targ = 0.55 * s[0].abs();
    let mut angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0;
    let mut hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
    if s[6] != 0.0 || s[7] != 0.0 {
        angle_todo = 0.0;
        hover_todo = -s[3] * 0.5;
    }
    if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
        2
    } else if angle_todo < -0.05 {
        3
    } else if angle_todo > 0.05 {
        1
    } else {
        0
    }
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
