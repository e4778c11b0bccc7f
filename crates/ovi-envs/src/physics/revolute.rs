//! The revolute joint with limit and motor (LunarLander's legs): follows Box2D 2.3.1's
//! `b2RevoluteJoint` (zlib licence, Erin Catto).
//!
//! The effective-mass entries are written as Box2D writes them; note that the velocity
//! solver's `m_rA.y * m_rA.y * iA` and the position solver's `iA * rA.y * rA.y` group
//! differently and therefore round differently, so both forms are kept.

use super::contact_solver::PosVel;
use super::math::{
    clamp, cross, cross_sv, fabs, Mat22, Mat33, Mat33Solver, Rot, Vec2, Vec3, ANGULAR_SLOP, LINEAR_SLOP,
    MAX_ANGULAR_CORRECTION,
};

/// A revolute joint definition (Box2D's `b2RevoluteJointDef` fields LunarLander sets).
#[derive(Debug, Clone, Copy)]
pub struct RevoluteDef {
    pub local_anchor_a: (f32, f32),
    pub local_anchor_b: (f32, f32),
    pub reference_angle: f32,
    pub enable_motor: bool,
    pub enable_limit: bool,
    pub max_motor_torque: f32,
    pub motor_speed: f32,
    pub lower_angle: f32,
    pub upper_angle: f32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LimitState {
    Inactive,
    AtLower,
    AtUpper,
    Equal,
}

/// Per-body data copied at `InitVelocityConstraints`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct JointBody {
    pub index: usize,
    pub local_center: Vec2,
    pub inv_mass: f32,
    pub inv_i: f32,
}

pub(crate) struct Revolute {
    pub body_a: usize,
    pub body_b: usize,
    pub island: bool,
    def: RevoluteDef,
    local_anchor_a: Vec2,
    local_anchor_b: Vec2,
    impulse: Vec3,
    motor_impulse: f32,
    limit_state: LimitState,
    a: JointBody,
    b: JointBody,
    r_a: Vec2,
    r_b: Vec2,
    mass: Mat33,
    /// `mass` prepared for the velocity iterations' solves.
    solver: Mat33Solver,
    motor_mass: f32,
}

impl Revolute {
    pub fn new(body_a: usize, body_b: usize, def: &RevoluteDef) -> Revolute {
        Revolute {
            body_a,
            body_b,
            island: false,
            def: *def,
            local_anchor_a: Vec2::new(def.local_anchor_a.0, def.local_anchor_a.1),
            local_anchor_b: Vec2::new(def.local_anchor_b.0, def.local_anchor_b.1),
            impulse: Vec3::default(),
            motor_impulse: 0.0,
            limit_state: LimitState::Inactive,
            a: JointBody::default(),
            b: JointBody::default(),
            r_a: Vec2::ZERO,
            r_b: Vec2::ZERO,
            mass: Mat33::default(),
            solver: Mat33Solver::default(),
            motor_mass: 0.0,
        }
    }

    pub fn init_velocity_constraints(
        &mut self,
        a: JointBody,
        b: JointBody,
        pv: &mut [PosVel],
        warm_starting: bool,
        dt_ratio: f32,
    ) {
        self.a = a;
        self.b = b;
        let (sa, sb) = (pv[a.index], pv[b.index]);
        let (mut va, mut wa, mut vb, mut wb) = (sa.v(), sa.w, sb.v(), sb.w);
        let (qa, qb) = (Rot::new(sa.a), Rot::new(sb.a));
        self.r_a = qa.mul(self.local_anchor_a - a.local_center);
        self.r_b = qb.mul(self.local_anchor_b - b.local_center);
        let (ra, rb) = (self.r_a, self.r_b);
        let (ma, mb, ia, ib) = (a.inv_mass, b.inv_mass, a.inv_i, b.inv_i);
        let fixed_rotation = ia + ib == 0.0;
        let m = &mut self.mass;
        m.ex.x = ma + mb + ra.y * ra.y * ia + rb.y * rb.y * ib;
        m.ey.x = -ra.y * ra.x * ia - rb.y * rb.x * ib;
        m.ez.x = -ra.y * ia - rb.y * ib;
        m.ex.y = m.ey.x;
        m.ey.y = ma + mb + ra.x * ra.x * ia + rb.x * rb.x * ib;
        m.ez.y = ra.x * ia + rb.x * ib;
        m.ex.z = m.ez.x;
        m.ey.z = m.ez.y;
        m.ez.z = ia + ib;
        self.solver = Mat33Solver::new(self.mass);
        self.motor_mass = ia + ib;
        if self.motor_mass > 0.0 {
            self.motor_mass = 1.0 / self.motor_mass;
        }
        if !self.def.enable_motor || fixed_rotation {
            self.motor_impulse = 0.0;
        }
        if self.def.enable_limit && !fixed_rotation {
            let joint_angle = sb.a - sa.a - self.def.reference_angle;
            if fabs(self.def.upper_angle - self.def.lower_angle) < 2.0 * ANGULAR_SLOP {
                self.limit_state = LimitState::Equal;
            } else if joint_angle <= self.def.lower_angle {
                if self.limit_state != LimitState::AtLower {
                    self.impulse.z = 0.0;
                }
                self.limit_state = LimitState::AtLower;
            } else if joint_angle >= self.def.upper_angle {
                if self.limit_state != LimitState::AtUpper {
                    self.impulse.z = 0.0;
                }
                self.limit_state = LimitState::AtUpper;
            } else {
                self.limit_state = LimitState::Inactive;
                self.impulse.z = 0.0;
            }
        } else {
            self.limit_state = LimitState::Inactive;
        }
        if warm_starting {
            self.impulse = Vec3::new(
                self.impulse.x * dt_ratio,
                self.impulse.y * dt_ratio,
                self.impulse.z * dt_ratio,
            );
            self.motor_impulse *= dt_ratio;
            let p = Vec2::new(self.impulse.x, self.impulse.y);
            va -= ma * p;
            wa -= ia * (cross(ra, p) + self.motor_impulse + self.impulse.z);
            vb += mb * p;
            wb += ib * (cross(rb, p) + self.motor_impulse + self.impulse.z);
        } else {
            self.impulse = Vec3::default();
            self.motor_impulse = 0.0;
        }
        store_vel(pv, a.index, va, wa);
        store_vel(pv, b.index, vb, wb);
    }

    pub fn solve_velocity_constraints(&mut self, pv: &mut [PosVel], dt: f32) {
        let (ai, bi) = (self.a.index, self.b.index);
        let (mut va, mut wa, mut vb, mut wb) = (pv[ai].v(), pv[ai].w, pv[bi].v(), pv[bi].w);
        let (ma, mb, ia, ib) = (self.a.inv_mass, self.b.inv_mass, self.a.inv_i, self.b.inv_i);
        let fixed_rotation = ia + ib == 0.0;
        if self.def.enable_motor && self.limit_state != LimitState::Equal && !fixed_rotation {
            let cdot = wb - wa - self.def.motor_speed;
            let mut impulse = -self.motor_mass * cdot;
            let old_impulse = self.motor_impulse;
            let max_impulse = dt * self.def.max_motor_torque;
            self.motor_impulse = clamp(self.motor_impulse + impulse, -max_impulse, max_impulse);
            impulse = self.motor_impulse - old_impulse;
            wa -= ia * impulse;
            wb += ib * impulse;
        }
        let (ra, rb) = (self.r_a, self.r_b);
        if self.def.enable_limit && self.limit_state != LimitState::Inactive && !fixed_rotation {
            let cdot1 = vb + cross_sv(wb, rb) - va - cross_sv(wa, ra);
            let cdot2 = wb - wa;
            let s = self.solver.solve33(Vec3::new(cdot1.x, cdot1.y, cdot2));
            let mut impulse = Vec3::new(-s.x, -s.y, -s.z);
            let new_impulse = self.impulse.z + impulse.z;
            let reduce = match self.limit_state {
                LimitState::AtLower => new_impulse < 0.0,
                LimitState::AtUpper => new_impulse > 0.0,
                _ => false,
            };
            if reduce {
                let ez = Vec2::new(self.mass.ez.x, self.mass.ez.y);
                let rhs = -cdot1 + self.impulse.z * ez;
                let reduced = self.solver.solve22(rhs);
                impulse = Vec3::new(reduced.x, reduced.y, -self.impulse.z);
                self.impulse.x += reduced.x;
                self.impulse.y += reduced.y;
                self.impulse.z = 0.0;
            } else {
                self.impulse = self.impulse.add(impulse);
            }
            let p = Vec2::new(impulse.x, impulse.y);
            va -= ma * p;
            wa -= ia * (cross(ra, p) + impulse.z);
            vb += mb * p;
            wb += ib * (cross(rb, p) + impulse.z);
        } else {
            let cdot = vb + cross_sv(wb, rb) - va - cross_sv(wa, ra);
            let impulse = self.solver.solve22(-cdot);
            self.impulse.x += impulse.x;
            self.impulse.y += impulse.y;
            va -= ma * impulse;
            wa -= ia * cross(ra, impulse);
            vb += mb * impulse;
            wb += ib * cross(rb, impulse);
        }
        store_vel(pv, ai, va, wa);
        store_vel(pv, bi, vb, wb);
    }

    pub fn solve_position_constraints(&self, pv: &mut [PosVel]) -> bool {
        let (ai, bi) = (self.a.index, self.b.index);
        let (mut ca, mut aa, mut cb, mut ab) = (pv[ai].c, pv[ai].a, pv[bi].c, pv[bi].a);
        let mut angular_error = 0.0f32;
        let (inv_ia, inv_ib) = (self.a.inv_i, self.b.inv_i);
        let fixed_rotation = inv_ia + inv_ib == 0.0;
        if self.def.enable_limit && self.limit_state != LimitState::Inactive && !fixed_rotation {
            let angle = ab - aa - self.def.reference_angle;
            let mut limit_impulse = 0.0f32;
            match self.limit_state {
                LimitState::Equal => {
                    let c = clamp(
                        angle - self.def.lower_angle,
                        -MAX_ANGULAR_CORRECTION,
                        MAX_ANGULAR_CORRECTION,
                    );
                    limit_impulse = -self.motor_mass * c;
                    angular_error = fabs(c);
                }
                LimitState::AtLower => {
                    let c = angle - self.def.lower_angle;
                    angular_error = -c;
                    let c = clamp(c + ANGULAR_SLOP, -MAX_ANGULAR_CORRECTION, 0.0);
                    limit_impulse = -self.motor_mass * c;
                }
                LimitState::AtUpper => {
                    let c = angle - self.def.upper_angle;
                    angular_error = c;
                    let c = clamp(c - ANGULAR_SLOP, 0.0, MAX_ANGULAR_CORRECTION);
                    limit_impulse = -self.motor_mass * c;
                }
                LimitState::Inactive => {}
            }
            aa -= inv_ia * limit_impulse;
            ab += inv_ib * limit_impulse;
        }
        let (qa, qb) = (Rot::new(aa), Rot::new(ab));
        let ra = qa.mul(self.local_anchor_a - self.a.local_center);
        let rb = qb.mul(self.local_anchor_b - self.b.local_center);
        let c = cb + rb - ca - ra;
        let position_error = c.length();
        let (ma, mb, ia, ib) = (self.a.inv_mass, self.b.inv_mass, inv_ia, inv_ib);
        let k = Mat22 {
            ex: Vec2::new(
                ma + mb + ia * ra.y * ra.y + ib * rb.y * rb.y,
                -ia * ra.x * ra.y - ib * rb.x * rb.y,
            ),
            ey: Vec2::new(
                -ia * ra.x * ra.y - ib * rb.x * rb.y,
                ma + mb + ia * ra.x * ra.x + ib * rb.x * rb.x,
            ),
        };
        let impulse = -solve22(&k, c);
        ca -= ma * impulse;
        aa -= ia * cross(ra, impulse);
        cb += mb * impulse;
        ab += ib * cross(rb, impulse);
        pv[ai].c = ca;
        pv[ai].a = aa;
        pv[bi].c = cb;
        pv[bi].a = ab;
        position_error <= LINEAR_SLOP && angular_error <= ANGULAR_SLOP
    }
}

/// `b2Mat22::Solve`.
fn solve22(k: &Mat22, b: Vec2) -> Vec2 {
    let (a11, a12, a21, a22) = (k.ex.x, k.ey.x, k.ex.y, k.ey.y);
    let mut det = a11 * a22 - a12 * a21;
    if det != 0.0 {
        det = 1.0 / det;
    }
    Vec2::new(det * (a22 * b.x - a12 * b.y), det * (a11 * b.y - a21 * b.x))
}

fn store_vel(pv: &mut [PosVel], i: usize, v: Vec2, w: f32) {
    pv[i].set_v(v);
    pv[i].w = w;
}
