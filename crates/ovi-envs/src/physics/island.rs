//! Island solving: follows Box2D 2.3.1's `b2Island::Solve` and `b2Island::SolveTOI`
//! (zlib licence, Erin Catto).
//!
//! Order of operations, as in Box2D: integrate velocities (gravity, force, damping),
//! contact constraints initialised and warm-started, then joints; each velocity iteration
//! solves the joints before the contacts; positions are integrated with the
//! translation/rotation caps; each position iteration solves contacts before joints and
//! stops early when both are within slop. Bodies fall asleep together when every one has
//! rested for `b2_timeToSleep` and the positions converged.

use super::contact_solver::{BodyMass, ContactInput, ContactSolver, PosVel};
use super::math::{
    dot, fabs, fmin, Vec2, ANGULAR_SLEEP_TOLERANCE, LINEAR_SLEEP_TOLERANCE, MAX_ROTATION,
    MAX_ROTATION_SQUARED, MAX_TRANSLATION, MAX_TRANSLATION_SQUARED, TIME_TO_SLEEP,
};
use super::revolute::JointBody;
use super::world::World;

/// `b2TimeStep`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TimeStep {
    pub dt: f32,
    pub inv_dt: f32,
    pub dt_ratio: f32,
    pub velocity_iterations: i32,
    pub position_iterations: i32,
    pub warm_starting: bool,
}

/// Bodies, contacts and joints of one island, in the order they were added.
#[derive(Default)]
pub(crate) struct Island {
    pub bodies: Vec<usize>,
    pub contacts: Vec<usize>,
    pub joints: Vec<usize>,
}

impl World {
    /// `b2Island::Add(body)`.
    pub(crate) fn island_add_body(&mut self, island: &mut Island, b: usize) {
        self.bodies[b].island_index = island.bodies.len();
        island.bodies.push(b);
    }

    fn body_mass(&self, b: usize) -> BodyMass {
        let body = &self.bodies[b];
        BodyMass {
            index: body.island_index,
            inv_mass: body.inv_mass,
            inv_i: body.inv_i,
            local_center: body.sweep.local_center,
        }
    }

    fn contact_solver(&self, island: &Island, step: &TimeStep) -> ContactSolver {
        let inputs = island
            .contacts
            .iter()
            .map(|&id| {
                let c = self.contact(id);
                let (fa, fb) = (
                    &self.bodies[c.a.0].fixtures[c.a.1],
                    &self.bodies[c.b.0].fixtures[c.b.1],
                );
                ContactInput {
                    a: self.body_mass(c.a.0),
                    b: self.body_mass(c.b.0),
                    radius_a: fa.shape.radius(),
                    radius_b: fb.shape.radius(),
                    friction: c.friction,
                    restitution: c.restitution,
                    manifold: c.manifold,
                }
            })
            .collect();
        ContactSolver::new(inputs, step.warm_starting, step.dt_ratio)
    }

    fn store_impulses(&mut self, island: &Island, solver: &ContactSolver) {
        for (i, &id) in island.contacts.iter().enumerate() {
            solver.store_impulses(i, &mut self.contact_mut(id).manifold);
        }
    }

    /// `b2Island::Solve`.
    pub(crate) fn solve_island(&mut self, island: &Island, step: &TimeStep) {
        let h = step.dt;
        let gravity = self.gravity;
        let mut pv: Vec<PosVel> = Vec::with_capacity(island.bodies.len());
        for &bi in &island.bodies {
            let b = &mut self.bodies[bi];
            let c = b.sweep.c;
            let a = b.sweep.a;
            let mut v = b.v;
            let mut w = b.w;
            b.sweep.c0 = b.sweep.c;
            b.sweep.a0 = b.sweep.a;
            if b.dynamic {
                v += h * (1.0 * gravity + b.inv_mass * b.force);
                w += h * b.inv_i * b.torque;
                // Damping is 0: `v *= 1 / (1 + h * 0)` multiplies by exactly 1.
                v *= 1.0 / (1.0 + h * 0.0);
                w *= 1.0 / (1.0 + h * 0.0);
            }
            pv.push(PosVel::new(c, a, v, w));
        }
        let mut solver = self.contact_solver(island, step);
        solver.initialize_velocity_constraints(&pv);
        if step.warm_starting {
            solver.warm_start(&mut pv);
        }
        for &ji in &island.joints {
            let (a, b) = (self.joints[ji].body_a, self.joints[ji].body_b);
            let (ja, jb) = (self.joint_body(a), self.joint_body(b));
            self.joints[ji].init_velocity_constraints(ja, jb, &mut pv, step.warm_starting, step.dt_ratio);
        }
        for _ in 0..step.velocity_iterations {
            for &ji in &island.joints {
                self.joints[ji].solve_velocity_constraints(&mut pv, h);
            }
            solver.solve_velocity_constraints(&mut pv);
        }
        self.store_impulses(island, &solver);
        integrate_positions(&mut pv, h);
        let mut position_solved = false;
        for _ in 0..step.position_iterations {
            let contacts_okay = solver.solve_position_constraints(&mut pv, None);
            let mut joints_okay = true;
            for &ji in &island.joints {
                let joint_okay = self.joints[ji].solve_position_constraints(&mut pv);
                joints_okay = joints_okay && joint_okay;
            }
            if contacts_okay && joints_okay {
                position_solved = true;
                break;
            }
        }
        for (i, &bi) in island.bodies.iter().enumerate() {
            let b = &mut self.bodies[bi];
            b.sweep.c = pv[i].c;
            b.sweep.a = pv[i].a;
            b.v = pv[i].v();
            b.w = pv[i].w;
            b.synchronize_transform();
        }
        self.update_sleep(island, h, position_solved);
    }

    fn joint_body(&self, b: usize) -> JointBody {
        let body = &self.bodies[b];
        JointBody {
            index: body.island_index,
            local_center: body.sweep.local_center,
            inv_mass: body.inv_mass,
            inv_i: body.inv_i,
        }
    }

    fn update_sleep(&mut self, island: &Island, h: f32, position_solved: bool) {
        let mut min_sleep_time = f32::MAX;
        let lin_tol_sqr = LINEAR_SLEEP_TOLERANCE * LINEAR_SLEEP_TOLERANCE;
        let ang_tol_sqr = ANGULAR_SLEEP_TOLERANCE * ANGULAR_SLEEP_TOLERANCE;
        for &bi in &island.bodies {
            let b = &mut self.bodies[bi];
            if !b.dynamic {
                continue;
            }
            if b.w * b.w > ang_tol_sqr || dot(b.v, b.v) > lin_tol_sqr {
                b.sleep_time = 0.0;
                min_sleep_time = 0.0;
            } else {
                b.sleep_time += h;
                min_sleep_time = fmin(min_sleep_time, b.sleep_time);
            }
        }
        if min_sleep_time >= TIME_TO_SLEEP && position_solved {
            for &bi in &island.bodies {
                self.bodies[bi].set_awake(false);
            }
        }
    }

    /// `b2Island::SolveTOI`: pushes the two TOI bodies out of overlap, then re-solves
    /// velocities (no warm start) and integrates the rest of the step.
    pub(crate) fn solve_toi_island(
        &mut self,
        island: &Island,
        sub_step: &TimeStep,
        toi_a: usize,
        toi_b: usize,
    ) {
        let mut pv: Vec<PosVel> = island
            .bodies
            .iter()
            .map(|&bi| {
                let b = &self.bodies[bi];
                PosVel::new(b.sweep.c, b.sweep.a, b.v, b.w)
            })
            .collect();
        let mut solver = self.contact_solver(island, sub_step);
        for _ in 0..sub_step.position_iterations {
            if solver.solve_position_constraints(&mut pv, Some((toi_a, toi_b))) {
                break;
            }
        }
        for t in [toi_a, toi_b] {
            let b = &mut self.bodies[island.bodies[t]];
            b.sweep.c0 = pv[t].c;
            b.sweep.a0 = pv[t].a;
        }
        solver.initialize_velocity_constraints(&pv);
        for _ in 0..sub_step.velocity_iterations {
            solver.solve_velocity_constraints(&mut pv);
        }
        integrate_positions(&mut pv, sub_step.dt);
        for (i, &bi) in island.bodies.iter().enumerate() {
            let b = &mut self.bodies[bi];
            b.sweep.c = pv[i].c;
            b.sweep.a = pv[i].a;
            b.v = pv[i].v();
            b.w = pv[i].w;
            b.synchronize_transform();
        }
    }
}

/// Integrates positions with Box2D's per-step translation and rotation caps.
fn integrate_positions(pv: &mut [PosVel], h: f32) {
    for s in pv.iter_mut() {
        let mut v = s.v();
        let mut w = s.w;
        let translation: Vec2 = h * v;
        if dot(translation, translation) > MAX_TRANSLATION_SQUARED {
            let ratio = MAX_TRANSLATION / translation.length();
            v *= ratio;
        }
        let rotation = h * w;
        if rotation * rotation > MAX_ROTATION_SQUARED {
            let ratio = MAX_ROTATION / fabs(rotation);
            w *= ratio;
        }
        s.c += h * v;
        s.a += h * w;
        s.set_v(v);
        s.w = w;
    }
}
