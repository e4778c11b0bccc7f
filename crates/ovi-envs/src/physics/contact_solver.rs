//! The sequential-impulse contact solver: follows Box2D 2.3.1's `b2ContactSolver`
//! (zlib licence, Erin Catto): velocity constraints with warm starting, friction before
//! the normal rows, Box2D's 2-point block solver (`g_blockSolve`, with its four-case
//! LCP enumeration and the `k_maxConditionNumber` fallback to one point), the position
//! correction (Baumgarte 0.2, slop, capped linear correction) and the TOI variant.
//!
//! Each body's velocity is read once per constraint, updated in place through the
//! constraint's points in order, and written back; the vector expressions keep Box2D's
//! evaluation order (`vB + b2Cross(wB, rB) - vA - b2Cross(wA, rA)` is
//! `((vB + wB×rB) - vA) - wA×rA`).

use super::collide::{world_manifold, Manifold, ManifoldType};
use super::math::{
    clamp, cross, cross_sv, cross_vs, dot, fmax, fmin, Mat22, Rot, Transform, Vec2, BAUMGARTE, LINEAR_SLOP,
    MAX_LINEAR_CORRECTION, TOI_BAUMGARTE, VELOCITY_THRESHOLD,
};

/// `b2Position` and `b2Velocity` of one island body.
///
/// The velocity's components are kept apart (`vx`, `w`, `vy`): stored as an adjacent
/// pair, they seed LLVM's SLP vectorizer, which packs the solvers' velocity arithmetic
/// into 2-lane SIMD with shuffles on the critical dependency chain (measured on
/// LunarLander: 20.0k steps/s with the pair, 23.6k apart; same bits either way, since
/// packed lanes round like scalars).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PosVel {
    pub c: Vec2,
    pub a: f32,
    vx: f32,
    pub w: f32,
    vy: f32,
}

impl PosVel {
    pub fn new(c: Vec2, a: f32, v: Vec2, w: f32) -> PosVel {
        PosVel {
            c,
            a,
            vx: v.x,
            w,
            vy: v.y,
        }
    }

    pub fn v(&self) -> Vec2 {
        Vec2::new(self.vx, self.vy)
    }

    pub fn set_v(&mut self, v: Vec2) {
        self.vx = v.x;
        self.vy = v.y;
    }
}

/// What the solver needs from one body.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BodyMass {
    pub index: usize,
    pub inv_mass: f32,
    pub inv_i: f32,
    pub local_center: Vec2,
}

/// One contact's input: its bodies, radii, friction, restitution and manifold.
pub(crate) struct ContactInput {
    pub a: BodyMass,
    pub b: BodyMass,
    pub radius_a: f32,
    pub radius_b: f32,
    pub friction: f32,
    pub restitution: f32,
    pub manifold: Manifold,
}

#[derive(Debug, Clone, Copy, Default)]
struct VelocityPoint {
    r_a: Vec2,
    r_b: Vec2,
    normal_impulse: f32,
    tangent_impulse: f32,
    normal_mass: f32,
    tangent_mass: f32,
    velocity_bias: f32,
}

struct Constraint {
    input: ContactInput,
    points: [VelocityPoint; 2],
    normal: Vec2,
    normal_mass: Mat22,
    k: Mat22,
    /// The velocity point count (the block solver may drop to 1).
    point_count: usize,
}

pub(crate) struct ContactSolver {
    constraints: Vec<Constraint>,
}

fn transform_of(pv: &PosVel, local_center: Vec2) -> Transform {
    let q = Rot::new(pv.a);
    Transform {
        p: pv.c - q.mul(local_center),
        q,
    }
}

impl ContactSolver {
    pub fn new(inputs: Vec<ContactInput>, warm_starting: bool, dt_ratio: f32) -> ContactSolver {
        let constraints = inputs
            .into_iter()
            .map(|input| {
                let mut points = [VelocityPoint::default(); 2];
                for (vcp, cp) in points
                    .iter_mut()
                    .zip(&input.manifold.points)
                    .take(input.manifold.point_count)
                {
                    if warm_starting {
                        vcp.normal_impulse = dt_ratio * cp.normal_impulse;
                        vcp.tangent_impulse = dt_ratio * cp.tangent_impulse;
                    }
                }
                Constraint {
                    point_count: input.manifold.point_count,
                    input,
                    points,
                    normal: Vec2::ZERO,
                    normal_mass: Mat22::default(),
                    k: Mat22::default(),
                }
            })
            .collect();
        ContactSolver { constraints }
    }

    pub fn initialize_velocity_constraints(&mut self, pv: &[PosVel]) {
        for vc in &mut self.constraints {
            let inp = &vc.input;
            let (ma, mb, ia, ib) = (inp.a.inv_mass, inp.b.inv_mass, inp.a.inv_i, inp.b.inv_i);
            let (sa, sb) = (pv[inp.a.index], pv[inp.b.index]);
            let xf_a = transform_of(&sa, inp.a.local_center);
            let xf_b = transform_of(&sb, inp.b.local_center);
            let (normal, wpoints) = world_manifold(&inp.manifold, &xf_a, inp.radius_a, &xf_b, inp.radius_b);
            vc.normal = normal;
            for (j, vcp) in vc.points.iter_mut().enumerate().take(vc.point_count) {
                vcp.r_a = wpoints[j] - sa.c;
                vcp.r_b = wpoints[j] - sb.c;
                let rn_a = cross(vcp.r_a, normal);
                let rn_b = cross(vcp.r_b, normal);
                let k_normal = ma + mb + ia * rn_a * rn_a + ib * rn_b * rn_b;
                vcp.normal_mass = if k_normal > 0.0 { 1.0 / k_normal } else { 0.0 };
                let tangent = cross_vs(normal, 1.0);
                let rt_a = cross(vcp.r_a, tangent);
                let rt_b = cross(vcp.r_b, tangent);
                let k_tangent = ma + mb + ia * rt_a * rt_a + ib * rt_b * rt_b;
                vcp.tangent_mass = if k_tangent > 0.0 { 1.0 / k_tangent } else { 0.0 };
                vcp.velocity_bias = 0.0;
                let v_rel = dot(
                    normal,
                    sb.v() + cross_sv(sb.w, vcp.r_b) - sa.v() - cross_sv(sa.w, vcp.r_a),
                );
                if v_rel < -VELOCITY_THRESHOLD {
                    vcp.velocity_bias = -inp.restitution * v_rel;
                }
            }
            if vc.point_count == 2 {
                let (p1, p2) = (vc.points[0], vc.points[1]);
                let rn1_a = cross(p1.r_a, normal);
                let rn1_b = cross(p1.r_b, normal);
                let rn2_a = cross(p2.r_a, normal);
                let rn2_b = cross(p2.r_b, normal);
                let k11 = ma + mb + ia * rn1_a * rn1_a + ib * rn1_b * rn1_b;
                let k22 = ma + mb + ia * rn2_a * rn2_a + ib * rn2_b * rn2_b;
                let k12 = ma + mb + ia * rn1_a * rn2_a + ib * rn1_b * rn2_b;
                let k_max_condition_number = 1000.0f32;
                if k11 * k11 < k_max_condition_number * (k11 * k22 - k12 * k12) {
                    vc.k = Mat22 {
                        ex: Vec2::new(k11, k12),
                        ey: Vec2::new(k12, k22),
                    };
                    vc.normal_mass = vc.k.inverse();
                } else {
                    vc.point_count = 1;
                }
            }
        }
    }

    pub fn warm_start(&mut self, pv: &mut [PosVel]) {
        for vc in &self.constraints {
            let inp = &vc.input;
            let (ma, mb, ia, ib) = (inp.a.inv_mass, inp.b.inv_mass, inp.a.inv_i, inp.b.inv_i);
            let (mut va, mut wa) = (pv[inp.a.index].v(), pv[inp.a.index].w);
            let (mut vb, mut wb) = (pv[inp.b.index].v(), pv[inp.b.index].w);
            let normal = vc.normal;
            let tangent = cross_vs(normal, 1.0);
            for vcp in &vc.points[..vc.point_count] {
                let p = vcp.normal_impulse * normal + vcp.tangent_impulse * tangent;
                wa -= ia * cross(vcp.r_a, p);
                va -= ma * p;
                wb += ib * cross(vcp.r_b, p);
                vb += mb * p;
            }
            store(pv, inp.a.index, va, wa);
            store(pv, inp.b.index, vb, wb);
        }
    }

    pub fn solve_velocity_constraints(&mut self, pv: &mut [PosVel]) {
        for vc in &mut self.constraints {
            let inp = &vc.input;
            let (ma, mb, ia, ib) = (inp.a.inv_mass, inp.b.inv_mass, inp.a.inv_i, inp.b.inv_i);
            let mut s = Vel {
                va: pv[inp.a.index].v(),
                wa: pv[inp.a.index].w,
                vb: pv[inp.b.index].v(),
                wb: pv[inp.b.index].w,
            };
            let normal = vc.normal;
            let tangent = cross_vs(normal, 1.0);
            let friction = inp.friction;
            for vcp in vc.points[..vc.point_count].iter_mut() {
                let dv = s.dv(vcp);
                // `- vc->tangentSpeed`, which is 0 (no conveyor belts).
                let vt = dot(dv, tangent) - 0.0;
                let mut lambda = vcp.tangent_mass * (-vt);
                let max_friction = friction * vcp.normal_impulse;
                let new_impulse = clamp(vcp.tangent_impulse + lambda, -max_friction, max_friction);
                lambda = new_impulse - vcp.tangent_impulse;
                vcp.tangent_impulse = new_impulse;
                let p = lambda * tangent;
                s.va -= ma * p;
                s.wa -= ia * cross(vcp.r_a, p);
                s.vb += mb * p;
                s.wb += ib * cross(vcp.r_b, p);
            }
            if vc.point_count == 1 {
                let vcp = &mut vc.points[0];
                let vn = dot(s.dv(vcp), normal);
                let mut lambda = -vcp.normal_mass * (vn - vcp.velocity_bias);
                let new_impulse = fmax(vcp.normal_impulse + lambda, 0.0);
                lambda = new_impulse - vcp.normal_impulse;
                vcp.normal_impulse = new_impulse;
                let p = lambda * normal;
                s.va -= ma * p;
                s.wa -= ia * cross(vcp.r_a, p);
                s.vb += mb * p;
                s.wb += ib * cross(vcp.r_b, p);
            } else if vc.point_count == 2 {
                block_solve(vc, &mut s, ma, mb, ia, ib);
            }
            store(pv, vc.input.a.index, s.va, s.wa);
            store(pv, vc.input.b.index, s.vb, s.wb);
        }
    }

    /// `StoreImpulses` for constraint `i`: its accumulated impulses, kept in the
    /// contact's manifold for the next step's warm start.
    pub fn store_impulses(&self, i: usize, m: &mut Manifold) {
        let vc = &self.constraints[i];
        for j in 0..vc.point_count {
            m.points[j].normal_impulse = vc.points[j].normal_impulse;
            m.points[j].tangent_impulse = vc.points[j].tangent_impulse;
        }
    }

    /// `SolvePositionConstraints` (`toi == None`) or `SolveTOIPositionConstraints`
    /// (only the two TOI bodies move): true when the worst separation is acceptable.
    pub fn solve_position_constraints(&self, pv: &mut [PosVel], toi: Option<(usize, usize)>) -> bool {
        let mut min_separation = 0.0f32;
        let baumgarte = if toi.is_some() { TOI_BAUMGARTE } else { BAUMGARTE };
        for vc in &self.constraints {
            let inp = &vc.input;
            let moves = |i: usize| toi.is_none_or(|(ta, tb)| i == ta || i == tb);
            let (ma, ia) = if moves(inp.a.index) {
                (inp.a.inv_mass, inp.a.inv_i)
            } else {
                (0.0, 0.0)
            };
            let (mb, ib) = if moves(inp.b.index) {
                (inp.b.inv_mass, inp.b.inv_i)
            } else {
                (0.0, 0.0)
            };
            let mut sa = pv[inp.a.index];
            let mut sb = pv[inp.b.index];
            let m = &inp.manifold;
            for j in 0..m.point_count {
                let xf_a = transform_of(&sa, inp.a.local_center);
                let xf_b = transform_of(&sb, inp.b.local_center);
                let (normal, point, separation) =
                    position_manifold(m, &xf_a, &xf_b, inp.radius_a, inp.radius_b, j);
                let r_a = point - sa.c;
                let r_b = point - sb.c;
                min_separation = fmin(min_separation, separation);
                let c = clamp(
                    baumgarte * (separation + LINEAR_SLOP),
                    -MAX_LINEAR_CORRECTION,
                    0.0,
                );
                let rn_a = cross(r_a, normal);
                let rn_b = cross(r_b, normal);
                let k = ma + mb + ia * rn_a * rn_a + ib * rn_b * rn_b;
                let impulse = if k > 0.0 { -c / k } else { 0.0 };
                let p = impulse * normal;
                sa.c -= ma * p;
                sa.a -= ia * cross(r_a, p);
                sb.c += mb * p;
                sb.a += ib * cross(r_b, p);
            }
            pv[inp.a.index].c = sa.c;
            pv[inp.a.index].a = sa.a;
            pv[inp.b.index].c = sb.c;
            pv[inp.b.index].a = sb.a;
        }
        let tol = if toi.is_some() {
            -1.5 * LINEAR_SLOP
        } else {
            -3.0 * LINEAR_SLOP
        };
        min_separation >= tol
    }
}

fn store(pv: &mut [PosVel], i: usize, v: Vec2, w: f32) {
    pv[i].set_v(v);
    pv[i].w = w;
}

/// The two bodies' velocities while one constraint is solved.
struct Vel {
    va: Vec2,
    wa: f32,
    vb: Vec2,
    wb: f32,
}

impl Vel {
    fn dv(&self, p: &VelocityPoint) -> Vec2 {
        self.vb + cross_sv(self.wb, p.r_b) - self.va - cross_sv(self.wa, p.r_a)
    }

    /// Applies the normal impulse increments `d` at the two points.
    #[allow(clippy::too_many_arguments)]
    fn apply2(
        &mut self,
        d: Vec2,
        normal: Vec2,
        c1: &VelocityPoint,
        c2: &VelocityPoint,
        ma: f32,
        mb: f32,
        ia: f32,
        ib: f32,
    ) {
        let p1 = d.x * normal;
        let p2 = d.y * normal;
        self.va -= ma * (p1 + p2);
        self.wa -= ia * (cross(c1.r_a, p1) + cross(c2.r_a, p2));
        self.vb += mb * (p1 + p2);
        self.wb += ib * (cross(c1.r_b, p1) + cross(c2.r_b, p2));
    }
}

/// The block solver's LCP: try both points active, then each alone, then neither.
fn block_solve(vc: &mut Constraint, s: &mut Vel, ma: f32, mb: f32, ia: f32, ib: f32) {
    let normal = vc.normal;
    let (cp1, cp2) = (vc.points[0], vc.points[1]);
    let a = Vec2::new(cp1.normal_impulse, cp2.normal_impulse);
    let vn1 = dot(s.dv(&cp1), normal);
    let vn2 = dot(s.dv(&cp2), normal);
    let mut b = Vec2::new(vn1 - cp1.velocity_bias, vn2 - cp2.velocity_bias);
    b -= vc.k.mul(a);
    let x = -vc.normal_mass.mul(b);
    let chosen = if x.x >= 0.0 && x.y >= 0.0 {
        Some(x)
    } else {
        let x = Vec2::new(-cp1.normal_mass * b.x, 0.0);
        let vn2 = vc.k.ex.y * x.x + b.y;
        if x.x >= 0.0 && vn2 >= 0.0 {
            Some(x)
        } else {
            let x = Vec2::new(0.0, -cp2.normal_mass * b.y);
            let vn1 = vc.k.ey.x * x.y + b.x;
            if x.y >= 0.0 && vn1 >= 0.0 {
                Some(x)
            } else if b.x >= 0.0 && b.y >= 0.0 {
                Some(Vec2::ZERO)
            } else {
                None
            }
        }
    };
    if let Some(x) = chosen {
        let d = x - a;
        s.apply2(d, normal, &cp1, &cp2, ma, mb, ia, ib);
        vc.points[0].normal_impulse = x.x;
        vc.points[1].normal_impulse = x.y;
    }
}

/// `b2PositionSolverManifold::Initialize` for face manifolds: normal, point, separation.
fn position_manifold(
    m: &Manifold,
    xf_a: &Transform,
    xf_b: &Transform,
    radius_a: f32,
    radius_b: f32,
    index: usize,
) -> (Vec2, Vec2, f32) {
    match m.kind {
        ManifoldType::FaceA => {
            let normal = xf_a.q.mul(m.local_normal);
            let plane_point = xf_a.mul(m.local_point);
            let clip_point = xf_b.mul(m.points[index].local_point);
            let separation = dot(clip_point - plane_point, normal) - radius_a - radius_b;
            (normal, clip_point, separation)
        }
        ManifoldType::FaceB => {
            let normal = xf_b.q.mul(m.local_normal);
            let plane_point = xf_b.mul(m.local_point);
            let clip_point = xf_a.mul(m.points[index].local_point);
            let separation = dot(clip_point - plane_point, normal) - radius_a - radius_b;
            (-normal, clip_point, separation)
        }
    }
}
