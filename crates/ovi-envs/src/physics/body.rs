//! Rigid bodies and fixtures: follows Box2D 2.3.1's `b2Body` and `b2Fixture` (zlib
//! licence, Erin Catto).
//!
//! Box2D keeps a body's fixtures, contact edges and joint edges in linked lists with new
//! entries prepended; islands and the broad phase walk them in that order, which decides
//! the order of solver rows. Here `fixtures` is in creation order (walked in reverse
//! where Box2D walks `m_fixtureList`) and `contact_edges` / `joint_edges` are kept head
//! first. `ResetMassData` accumulates fixture masses in list order.

use super::math::{cross_sv, dot, Aabb, Sweep, Transform, Vec2};
use super::shapes::{MassData, Shape};

/// `b2Filter` (LunarLander uses no collision groups: `groupIndex` is always 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Filter {
    pub category: u16,
    pub mask: u16,
}

impl Default for Filter {
    /// `b2Filter()`: category 1, mask 0xFFFF.
    fn default() -> Self {
        Filter {
            category: 0x0001,
            mask: 0xFFFF,
        }
    }
}

pub(crate) struct Fixture {
    pub shape: Shape,
    pub density: f32,
    pub friction: f32,
    pub restitution: f32,
    pub filter: Filter,
    /// The broad-phase proxy id of the shape's single child.
    pub proxy_id: i32,
}

impl Fixture {
    /// `b2Fixture::Synchronize`: moves the proxy to cover both transforms.
    pub fn swept_aabb(&self, xf1: &Transform, xf2: &Transform) -> (Aabb, Vec2) {
        let aabb1 = self.shape.compute_aabb(xf1);
        let aabb2 = self.shape.compute_aabb(xf2);
        (Aabb::combine(&aabb1, &aabb2), xf2.p - xf1.p)
    }

    fn mass_data(&self) -> MassData {
        match &self.shape {
            Shape::Polygon(p) => p.compute_mass(self.density),
            Shape::Edge(e) => MassData {
                mass: 0.0,
                center: 0.5 * (e.v[0] + e.v[1]),
                i: 0.0,
            },
        }
    }
}

pub(crate) struct Body {
    pub dynamic: bool,
    pub awake: bool,
    pub island: bool,
    pub island_index: usize,
    pub xf: Transform,
    pub sweep: Sweep,
    pub v: Vec2,
    pub w: f32,
    pub force: Vec2,
    pub torque: f32,
    pub mass: f32,
    pub inv_mass: f32,
    pub inertia: f32,
    pub inv_i: f32,
    pub sleep_time: f32,
    pub fixtures: Vec<Fixture>,
    /// `(contact id, other body)`, head of Box2D's list first.
    pub contact_edges: Vec<(usize, usize)>,
    /// `(joint id, other body)`, head first.
    pub joint_edges: Vec<(usize, usize)>,
    pub tag: isize,
}

impl Body {
    /// `b2Body::b2Body` with a default body definition at `position`, `angle`.
    pub fn new(dynamic: bool, position: Vec2, angle: f32, tag: isize) -> Body {
        let xf = Transform::new(position, angle);
        Body {
            dynamic,
            awake: true,
            island: false,
            island_index: 0,
            xf,
            sweep: Sweep {
                local_center: Vec2::ZERO,
                c0: position,
                c: position,
                a0: angle,
                a: angle,
                alpha0: 0.0,
            },
            v: Vec2::ZERO,
            w: 0.0,
            force: Vec2::ZERO,
            torque: 0.0,
            mass: if dynamic { 1.0 } else { 0.0 },
            inv_mass: if dynamic { 1.0 } else { 0.0 },
            inertia: 0.0,
            inv_i: 0.0,
            sleep_time: 0.0,
            fixtures: Vec::new(),
            contact_edges: Vec::new(),
            joint_edges: Vec::new(),
            tag,
        }
    }

    /// `b2Body::SetAwake`.
    pub fn set_awake(&mut self, flag: bool) {
        if flag {
            if !self.awake {
                self.awake = true;
                self.sleep_time = 0.0;
            }
        } else {
            self.awake = false;
            self.sleep_time = 0.0;
            self.v = Vec2::ZERO;
            self.w = 0.0;
            self.force = Vec2::ZERO;
            self.torque = 0.0;
        }
    }

    /// `b2Body::ResetMassData`.
    pub fn reset_mass_data(&mut self) {
        self.mass = 0.0;
        self.inv_mass = 0.0;
        self.inertia = 0.0;
        self.inv_i = 0.0;
        self.sweep.local_center = Vec2::ZERO;
        if !self.dynamic {
            self.sweep.c0 = self.xf.p;
            self.sweep.c = self.xf.p;
            self.sweep.a0 = self.sweep.a;
            return;
        }
        let mut local_center = Vec2::ZERO;
        for f in self.fixtures.iter().rev() {
            if f.density == 0.0 {
                continue;
            }
            let md = f.mass_data();
            self.mass += md.mass;
            local_center += md.mass * md.center;
            self.inertia += md.i;
        }
        if self.mass > 0.0 {
            self.inv_mass = 1.0 / self.mass;
            local_center *= self.inv_mass;
        } else {
            self.mass = 1.0;
            self.inv_mass = 1.0;
        }
        if self.inertia > 0.0 {
            self.inertia -= self.mass * dot(local_center, local_center);
            self.inv_i = 1.0 / self.inertia;
        } else {
            self.inertia = 0.0;
            self.inv_i = 0.0;
        }
        let old_center = self.sweep.c;
        self.sweep.local_center = local_center;
        self.sweep.c = self.xf.mul(local_center);
        self.sweep.c0 = self.sweep.c;
        self.v += cross_sv(self.w, self.sweep.c - old_center);
    }

    pub fn synchronize_transform(&mut self) {
        self.xf = Transform::new(Vec2::ZERO, self.sweep.a);
        self.xf.p = self.sweep.c - self.xf.q.mul(self.sweep.local_center);
    }

    /// `b2Body::Advance`: moves to the safe time `alpha` (no broad-phase update).
    pub fn advance(&mut self, alpha: f32) {
        self.sweep.advance(alpha);
        self.sweep.c = self.sweep.c0;
        self.sweep.a = self.sweep.a0;
        self.synchronize_transform();
    }

    /// The transform at the start of the step (`xf1` of `SynchronizeFixtures`).
    pub fn start_transform(&self) -> Transform {
        let mut xf1 = Transform::new(Vec2::ZERO, self.sweep.a0);
        xf1.p = self.sweep.c0 - xf1.q.mul(self.sweep.local_center);
        xf1
    }

    /// `b2Body::ShouldCollide`: some body is dynamic and no joint connects them
    /// (LunarLander's joints never set `collideConnected`).
    pub fn should_collide(&self, other_dynamic: bool, other: usize) -> bool {
        if !self.dynamic && !other_dynamic {
            return false;
        }
        !self.joint_edges.iter().any(|&(_, o)| o == other)
    }
}
