//! LunarLander's rigid-body physics in Rust: the subset of Box2D 2.3.1 (zlib licence,
//! Erin Catto) that Gymnasium's `lunar_lander.py` reaches through pybox2d 2.3.10,
//! written to perform the same IEEE single-precision operations in the same order, so
//! trajectories are bit-identical to Gymnasium's. See `README.md` beside this file for
//! the parity traps; each module's docs say which Box2D routine it follows.
//!
//! [`World`] is the interface `lunar_lander.rs` steps: the calls `lunar_lander.py` makes
//! through pybox2d, and nothing more.

mod body;
mod collide;
mod contact;
mod contact_solver;
mod distance;
mod dynamic_tree;
mod island;
mod math;
mod revolute;
mod shapes;
mod toi;
mod world;

pub(crate) use revolute::RevoluteDef as Revolute;

use math::Vec2;

/// The flags Gymnasium's `ContactDetector` keeps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ContactFlags {
    pub game_over: u8,
    pub legs: [u8; 2],
}

/// A body's position, angle, velocities and awake flag, as Box2D stores them (`f32`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct BodyState {
    pub x: f32,
    pub y: f32,
    pub angle: f32,
    pub vx: f32,
    pub vy: f32,
    pub omega: f32,
    pub awake: u8,
}

/// Body tags understood by the contact listener.
pub(crate) const TAG_MOON: isize = 1;
pub(crate) const TAG_LANDER: isize = contact::TAG_LANDER;
pub(crate) const TAG_LEG0: isize = contact::TAG_LEG0;
pub(crate) const TAG_LEG1: isize = contact::TAG_LEG1;

pub(crate) use body::Filter;
pub(crate) use world::Material;

/// A body handle: its creation index in its world.
pub(crate) type Body = usize;

/// A LunarLander world with Gymnasium's contact listener. Bodies are numbered in
/// creation order.
pub(crate) struct World(world::World);

fn v(p: (f32, f32)) -> Vec2 {
    Vec2::new(p.0, p.1)
}

impl World {
    pub fn new(gx: f32, gy: f32) -> Self {
        World(world::World::new(Vec2::new(gx, gy)))
    }

    pub fn create_body(&mut self, dynamic: bool, pos: (f32, f32), angle: f32, tag: isize) -> Body {
        self.0.create_body(dynamic, v(pos), angle, tag)
    }

    /// An edge fixture with default restitution (0) and filter.
    pub fn add_edge(&mut self, body: Body, p1: (f32, f32), p2: (f32, f32), density: f32, friction: f32) {
        let m = Material {
            density,
            friction,
            restitution: 0.0,
        };
        self.0.create_edge(body, v(p1), v(p2), m);
    }

    pub fn add_polygon(&mut self, body: Body, verts: &[(f32, f32)], m: Material, f: Filter) {
        let points: Vec<Vec2> = verts.iter().map(|&p| v(p)).collect();
        self.0.create_polygon(body, &points, m, f);
    }

    pub fn add_box(&mut self, body: Body, hw: f32, hh: f32, m: Material, f: Filter) {
        self.0.create_box(body, hw, hh, m, f);
    }

    pub fn create_revolute(&mut self, a: Body, b: Body, j: &Revolute) {
        self.0.create_revolute(a, b, j);
    }

    pub fn apply_force_to_center(&mut self, body: Body, force: (f32, f32), wake: bool) {
        self.0.apply_force_to_center(body, v(force), wake);
    }

    pub fn apply_linear_impulse(&mut self, body: Body, impulse: (f32, f32), point: (f32, f32), wake: bool) {
        self.0.apply_linear_impulse(body, v(impulse), v(point), wake);
    }

    pub fn step(&mut self, dt: f32, velocity_iterations: i32, position_iterations: i32) {
        self.0.step(dt, velocity_iterations, position_iterations);
    }

    pub fn contacts(&self) -> ContactFlags {
        let f = self.0.flags;
        ContactFlags {
            game_over: f.game_over as u8,
            legs: [f.legs[0] as u8, f.legs[1] as u8],
        }
    }

    pub fn state(&self, body: Body) -> BodyState {
        let (p, angle, lv, w, awake) = self.0.body_state(body);
        BodyState {
            x: p.x,
            y: p.y,
            angle,
            vx: lv.x,
            vy: lv.y,
            omega: w,
            awake: awake as u8,
        }
    }
}
