//! The world: follows Box2D 2.3.1's `b2World` (`CreateBody`, `CreateJoint`, `Step`,
//! `Solve`, `SolveTOI`) and `b2Body::SynchronizeFixtures` (zlib licence, Erin Catto),
//! with pybox2d's defaults: sleeping allowed, warm starting, continuous physics, no
//! sub-stepping.
//!
//! Box2D prepends new bodies and joints to the world's lists, so islands are seeded from
//! the newest body first; `body_list` / `joint_list` keep that order. `SolveTOI` finds the
//! earliest time of impact over the contact list (ties keep the first contact in list
//! order), advances both bodies there with `b2Sweep::Advance`, and sub-steps the rest of
//! the step; each contact gets at most `b2_maxSubSteps` such sub-steps per step.

use super::body::{Body, Filter, Fixture};
use super::contact::{Contact, ContactFlags, FixtureRef};
use super::distance::Proxy;
use super::dynamic_tree::BroadPhase;
use super::island::{Island, TimeStep};
use super::math::{fmin, Vec2, EPSILON, MAX_SUB_STEPS, MAX_TOI_CONTACTS};
use super::revolute::{Revolute, RevoluteDef};
use super::shapes::{Edge, Polygon, Shape};
use super::toi::{time_of_impact, ToiState};

pub(crate) struct World {
    pub bodies: Vec<Body>,
    /// `m_bodyList` order: newest first.
    body_list: Vec<usize>,
    pub joints: Vec<Revolute>,
    joint_list: Vec<usize>,
    pub contacts: Vec<Option<Contact>>,
    pub free_contacts: Vec<usize>,
    /// `m_contactList` order: newest first.
    pub contact_list: Vec<usize>,
    pub broad_phase: BroadPhase,
    /// Broad-phase proxy user data: the fixture of each proxy.
    pub proxies: Vec<FixtureRef>,
    pub flags: ContactFlags,
    pub gravity: Vec2,
    new_fixture: bool,
    step_complete: bool,
    inv_dt0: f32,
}

/// Fixture material (`b2FixtureDef` density, friction, restitution).
#[derive(Debug, Clone, Copy)]
pub struct Material {
    pub density: f32,
    pub friction: f32,
    pub restitution: f32,
}

impl World {
    pub fn new(gravity: Vec2) -> World {
        World {
            bodies: Vec::new(),
            body_list: Vec::new(),
            joints: Vec::new(),
            joint_list: Vec::new(),
            contacts: Vec::new(),
            free_contacts: Vec::new(),
            contact_list: Vec::new(),
            broad_phase: BroadPhase::new(),
            proxies: Vec::new(),
            flags: ContactFlags::default(),
            gravity,
            new_fixture: false,
            step_complete: true,
            inv_dt0: 0.0,
        }
    }

    pub fn create_body(&mut self, dynamic: bool, position: Vec2, angle: f32, tag: isize) -> usize {
        self.bodies.push(Body::new(dynamic, position, angle, tag));
        let id = self.bodies.len() - 1;
        self.body_list.insert(0, id);
        id
    }

    /// `b2Body::CreateFixture`: the proxy first, then the mass if the fixture has density.
    pub fn create_fixture(&mut self, body: usize, shape: Shape, m: Material, filter: Filter) {
        let b = &mut self.bodies[body];
        let aabb = shape.compute_aabb(&b.xf);
        let fixture_index = b.fixtures.len();
        let proxy_id = self.broad_phase.create_proxy(&aabb, self.proxies.len());
        self.proxies.push((body, fixture_index));
        b.fixtures.push(Fixture {
            shape,
            density: m.density,
            friction: m.friction,
            restitution: m.restitution,
            filter,
            proxy_id,
        });
        if m.density > 0.0 {
            b.reset_mass_data();
        }
        self.new_fixture = true;
    }

    pub fn create_edge(&mut self, body: usize, v1: Vec2, v2: Vec2, m: Material) {
        self.create_fixture(body, Shape::Edge(Edge::new(v1, v2)), m, Filter::default());
    }

    pub fn create_polygon(&mut self, body: usize, points: &[Vec2], m: Material, filter: Filter) {
        self.create_fixture(body, Shape::Polygon(Polygon::new_hull(points)), m, filter);
    }

    pub fn create_box(&mut self, body: usize, hx: f32, hy: f32, m: Material, filter: Filter) {
        self.create_fixture(body, Shape::Polygon(Polygon::new_box(hx, hy)), m, filter);
    }

    /// `b2World::CreateJoint` for a revolute joint (no contacts exist yet to re-filter).
    pub fn create_revolute(&mut self, a: usize, b: usize, def: &RevoluteDef) {
        let id = self.joints.len();
        self.joints.push(Revolute::new(a, b, def));
        self.joint_list.insert(0, id);
        self.bodies[a].joint_edges.insert(0, (id, b));
        self.bodies[b].joint_edges.insert(0, (id, a));
        for &(cid, other) in &self.bodies[b].contact_edges {
            if other == a {
                if let Some(c) = self.contacts[cid].as_mut() {
                    c.filter = true;
                }
            }
        }
    }

    /// `b2Body::ApplyForceToCenter`.
    pub fn apply_force_to_center(&mut self, body: usize, force: Vec2, wake: bool) {
        let b = &mut self.bodies[body];
        if !b.dynamic {
            return;
        }
        if wake && !b.awake {
            b.set_awake(true);
        }
        if b.awake {
            b.force += force;
        }
    }

    /// `b2Body::ApplyLinearImpulse`.
    pub fn apply_linear_impulse(&mut self, body: usize, impulse: Vec2, point: Vec2, wake: bool) {
        let b = &mut self.bodies[body];
        if !b.dynamic {
            return;
        }
        if wake && !b.awake {
            b.set_awake(true);
        }
        if b.awake {
            b.v += b.inv_mass * impulse;
            b.w += b.inv_i * super::math::cross(point - b.sweep.c, impulse);
        }
    }

    /// `b2World::Step`, forces cleared at the end (`m_flags & e_clearForces`).
    pub fn step(&mut self, dt: f32, velocity_iterations: i32, position_iterations: i32) {
        if self.new_fixture {
            self.find_new_contacts();
            self.new_fixture = false;
        }
        let inv_dt = if dt > 0.0 { 1.0 / dt } else { 0.0 };
        let step = TimeStep {
            dt,
            inv_dt,
            dt_ratio: self.inv_dt0 * dt,
            velocity_iterations,
            position_iterations,
            warm_starting: true,
        };
        self.collide();
        if self.step_complete && step.dt > 0.0 {
            self.solve(&step);
        }
        if step.dt > 0.0 {
            self.solve_toi(&step);
            self.inv_dt0 = step.inv_dt;
        }
        for b in &mut self.bodies {
            b.force = Vec2::ZERO;
            b.torque = 0.0;
        }
    }

    fn synchronize_fixtures(&mut self, body: usize) {
        let b = &self.bodies[body];
        let xf1 = b.start_transform();
        for f in b.fixtures.iter().rev() {
            let (aabb, displacement) = f.swept_aabb(&xf1, &b.xf);
            self.broad_phase.move_proxy(f.proxy_id, &aabb, displacement);
        }
    }

    /// `b2World::Solve`: islands by depth-first search from each awake dynamic seed.
    fn solve(&mut self, step: &TimeStep) {
        for b in &mut self.bodies {
            b.island = false;
        }
        for c in self.contacts.iter_mut().flatten() {
            c.island = false;
        }
        for j in &mut self.joints {
            j.island = false;
        }
        let order = self.body_list.clone();
        for &seed in &order {
            let s = &self.bodies[seed];
            if s.island || !s.awake || !s.dynamic {
                continue;
            }
            let island = self.build_island(seed);
            self.solve_island(&island, step);
            for &bi in &island.bodies {
                if !self.bodies[bi].dynamic {
                    self.bodies[bi].island = false;
                }
            }
        }
        for &bi in &order {
            if self.bodies[bi].island && self.bodies[bi].dynamic {
                self.synchronize_fixtures(bi);
            }
        }
        self.find_new_contacts();
    }

    fn build_island(&mut self, seed: usize) -> Island {
        let mut island = Island::default();
        let mut stack = vec![seed];
        self.bodies[seed].island = true;
        while let Some(bi) = stack.pop() {
            self.island_add_body(&mut island, bi);
            self.bodies[bi].set_awake(true);
            if !self.bodies[bi].dynamic {
                continue;
            }
            for k in 0..self.bodies[bi].contact_edges.len() {
                let (cid, other) = self.bodies[bi].contact_edges[k];
                let c = self.contact(cid);
                if c.island || !c.enabled || !c.touching {
                    continue;
                }
                island.contacts.push(cid);
                self.contact_mut(cid).island = true;
                if self.bodies[other].island {
                    continue;
                }
                stack.push(other);
                self.bodies[other].island = true;
            }
            for k in 0..self.bodies[bi].joint_edges.len() {
                let (ji, other) = self.bodies[bi].joint_edges[k];
                if self.joints[ji].island {
                    continue;
                }
                island.joints.push(ji);
                self.joints[ji].island = true;
                if self.bodies[other].island {
                    continue;
                }
                stack.push(other);
                self.bodies[other].island = true;
            }
        }
        island
    }

    /// The time of impact of one contact, as an absolute step fraction (`alpha`).
    fn contact_toi(&mut self, cid: usize) -> Option<f32> {
        let c = self.contact(cid);
        let (ba, bb) = (c.a.0, c.b.0);
        let (fa, fb) = (c.a.1, c.b.1);
        let (a, b) = (&self.bodies[ba], &self.bodies[bb]);
        let active_a = a.awake && a.dynamic;
        let active_b = b.awake && b.dynamic;
        if !active_a && !active_b {
            return None;
        }
        // Neither body is a bullet, so only pairs with a non-dynamic body get a TOI.
        if a.dynamic && b.dynamic {
            return None;
        }
        let mut alpha0 = a.sweep.alpha0;
        if a.sweep.alpha0 < b.sweep.alpha0 {
            alpha0 = b.sweep.alpha0;
            self.bodies[ba].sweep.advance(alpha0);
        } else if b.sweep.alpha0 < a.sweep.alpha0 {
            alpha0 = a.sweep.alpha0;
            self.bodies[bb].sweep.advance(alpha0);
        }
        let (a, b) = (&self.bodies[ba], &self.bodies[bb]);
        let (va, ra) = a.fixtures[fa].shape.proxy();
        let (vb, rb) = b.fixtures[fb].shape.proxy();
        let (state, beta) = time_of_impact(
            Proxy {
                vertices: va,
                radius: ra,
            },
            a.sweep,
            Proxy {
                vertices: vb,
                radius: rb,
            },
            b.sweep,
        );
        let alpha = if state == ToiState::Touching {
            fmin(alpha0 + (1.0 - alpha0) * beta, 1.0)
        } else {
            1.0
        };
        let c = self.contact_mut(cid);
        c.toi = alpha;
        c.toi_flag = true;
        Some(alpha)
    }

    /// The contact with the earliest time of impact, if any is before the step's end.
    fn min_toi_contact(&mut self) -> Option<(usize, f32)> {
        let mut min_contact = None;
        let mut min_alpha = 1.0f32;
        for cid in self.contact_list.clone() {
            let c = self.contact(cid);
            if !c.enabled || c.toi_count > MAX_SUB_STEPS {
                continue;
            }
            let alpha = if c.toi_flag {
                c.toi
            } else {
                match self.contact_toi(cid) {
                    Some(a) => a,
                    None => continue,
                }
            };
            if alpha < min_alpha {
                min_contact = Some(cid);
                min_alpha = alpha;
            }
        }
        match min_contact {
            // `min_alpha` is never NaN: it only takes values that compared below it.
            Some(c) if min_alpha <= 1.0 - 10.0 * EPSILON => Some((c, min_alpha)),
            _ => None,
        }
    }

    /// `b2World::SolveTOI`.
    fn solve_toi(&mut self, step: &TimeStep) {
        if self.step_complete {
            for b in &mut self.bodies {
                b.island = false;
                b.sweep.alpha0 = 0.0;
            }
            for c in self.contacts.iter_mut().flatten() {
                c.toi_flag = false;
                c.island = false;
                c.toi_count = 0;
                c.toi = 1.0;
            }
        }
        while let Some((cid, min_alpha)) = self.min_toi_contact() {
            let (ba, bb) = (self.contact(cid).a.0, self.contact(cid).b.0);
            let backup1 = self.bodies[ba].sweep;
            let backup2 = self.bodies[bb].sweep;
            self.bodies[ba].advance(min_alpha);
            self.bodies[bb].advance(min_alpha);
            self.update_contact(cid);
            let c = self.contact_mut(cid);
            c.toi_flag = false;
            c.toi_count += 1;
            if !c.enabled || !c.touching {
                c.enabled = false;
                for (b, backup) in [(ba, backup1), (bb, backup2)] {
                    self.bodies[b].sweep = backup;
                    self.bodies[b].synchronize_transform();
                }
                continue;
            }
            self.bodies[ba].set_awake(true);
            self.bodies[bb].set_awake(true);
            let island = self.toi_island(cid, ba, bb, min_alpha);
            let sub_dt = (1.0 - min_alpha) * step.dt;
            let sub_step = TimeStep {
                dt: sub_dt,
                inv_dt: 1.0 / sub_dt,
                dt_ratio: 1.0,
                velocity_iterations: step.velocity_iterations,
                position_iterations: 20,
                warm_starting: false,
            };
            let (ia, ib) = (self.bodies[ba].island_index, self.bodies[bb].island_index);
            self.solve_toi_island(&island, &sub_step, ia, ib);
            for &bi in &island.bodies {
                self.bodies[bi].island = false;
                if !self.bodies[bi].dynamic {
                    continue;
                }
                self.synchronize_fixtures(bi);
                for k in 0..self.bodies[bi].contact_edges.len() {
                    let (ce, _) = self.bodies[bi].contact_edges[k];
                    let c = self.contact_mut(ce);
                    c.toi_flag = false;
                    c.island = false;
                }
            }
            self.find_new_contacts();
        }
        self.step_complete = true;
    }

    /// The TOI island: the two bodies, their contact, and the static contacts of the
    /// dynamic ones that touch after advancing to `min_alpha`.
    fn toi_island(&mut self, cid: usize, ba: usize, bb: usize, min_alpha: f32) -> Island {
        let mut island = Island::default();
        self.island_add_body(&mut island, ba);
        self.island_add_body(&mut island, bb);
        island.contacts.push(cid);
        self.bodies[ba].island = true;
        self.bodies[bb].island = true;
        self.contact_mut(cid).island = true;
        for body in [ba, bb] {
            if !self.bodies[body].dynamic {
                continue;
            }
            for k in 0..self.bodies[body].contact_edges.len() {
                if island.bodies.len() == 2 * MAX_TOI_CONTACTS || island.contacts.len() == MAX_TOI_CONTACTS {
                    break;
                }
                let (ce, other) = self.bodies[body].contact_edges[k];
                if self.contact(ce).island {
                    continue;
                }
                if self.bodies[other].dynamic {
                    continue;
                }
                let backup = self.bodies[other].sweep;
                if !self.bodies[other].island {
                    self.bodies[other].advance(min_alpha);
                }
                self.update_contact(ce);
                let c = self.contact(ce);
                if !c.enabled || !c.touching {
                    self.bodies[other].sweep = backup;
                    self.bodies[other].synchronize_transform();
                    continue;
                }
                self.contact_mut(ce).island = true;
                island.contacts.push(ce);
                if self.bodies[other].island {
                    continue;
                }
                self.bodies[other].island = true;
                if self.bodies[other].dynamic {
                    self.bodies[other].set_awake(true);
                }
                self.island_add_body(&mut island, other);
            }
        }
        island
    }

    /// Position, angle, velocities and awake flag of a body.
    pub fn body_state(&self, body: usize) -> (Vec2, f32, Vec2, f32, bool) {
        let b = &self.bodies[body];
        (b.xf.p, b.sweep.a, b.v, b.w, b.awake)
    }
}
