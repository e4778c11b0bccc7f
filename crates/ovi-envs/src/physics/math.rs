//! Vectors, rotations, transforms and sweeps: follows Box2D 2.3.1's `b2Math.h` /
//! `b2Math.cpp` (zlib licence, Erin Catto).
//!
//! Every operator performs exactly the single-precision operations of its C++
//! counterpart in the same order (`a + b` component-wise, `b2Mul(T, v)` as
//! `(c*x - s*y) + p.x`, `b2Cross(s, v)` as `(-s*v.y, s*v.x)`, ...). Rust never fuses
//! `a*b + c` into an FMA, matching the C++ built with `-ffp-contract=off`. `sinf`,
//! `cosf`, `atan2f`, `sqrtf`, `floorf` are Rust's `f32::sin`, `cos`, `atan2`, `sqrt`,
//! `floor`, which call the same libm (or are the correctly rounded instruction).
//!
//! `Sweep::advance` is pybox2d 2.3.10's form, `c0 = (1-β)·c0 + β·c`, not 2.3.1's
//! `c0 += β·(c - c0)`: the two round differently, and Gymnasium's trajectories are the
//! former's (see `README.md` beside this file).

use std::ops::{Add, AddAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// `b2_pi` (`3.14159265359f`) rounds to the same `f32` as π.
pub(crate) const PI: f32 = std::f32::consts::PI;
pub(crate) const EPSILON: f32 = f32::EPSILON;
pub(crate) const AABB_EXTENSION: f32 = 0.1;
pub(crate) const AABB_MULTIPLIER: f32 = 2.0;
pub(crate) const LINEAR_SLOP: f32 = 0.005;
pub(crate) const ANGULAR_SLOP: f32 = 2.0 / 180.0 * PI;
pub(crate) const POLYGON_RADIUS: f32 = 2.0 * LINEAR_SLOP;
pub(crate) const MAX_SUB_STEPS: i32 = 8;
pub(crate) const MAX_TOI_CONTACTS: usize = 32;
pub(crate) const VELOCITY_THRESHOLD: f32 = 1.0;
pub(crate) const MAX_LINEAR_CORRECTION: f32 = 0.2;
pub(crate) const MAX_ANGULAR_CORRECTION: f32 = 8.0 / 180.0 * PI;
pub(crate) const MAX_TRANSLATION: f32 = 2.0;
pub(crate) const MAX_TRANSLATION_SQUARED: f32 = MAX_TRANSLATION * MAX_TRANSLATION;
pub(crate) const MAX_ROTATION: f32 = 0.5 * PI;
pub(crate) const MAX_ROTATION_SQUARED: f32 = MAX_ROTATION * MAX_ROTATION;
pub(crate) const BAUMGARTE: f32 = 0.2;
pub(crate) const TOI_BAUMGARTE: f32 = 0.75;
pub(crate) const TIME_TO_SLEEP: f32 = 0.5;
pub(crate) const LINEAR_SLEEP_TOLERANCE: f32 = 0.01;
pub(crate) const ANGULAR_SLEEP_TOLERANCE: f32 = 2.0 / 180.0 * PI;
pub(crate) const MAX_POLYGON_VERTICES: usize = 8;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Vec2 {
    pub x: f32,
    pub y: f32,
}

impl Vec2 {
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    pub const fn new(x: f32, y: f32) -> Vec2 {
        Vec2 { x, y }
    }

    pub fn length(self) -> f32 {
        (self.x * self.x + self.y * self.y).sqrt()
    }

    pub fn length_squared(self) -> f32 {
        self.x * self.x + self.y * self.y
    }

    /// `b2Vec2::Normalize`: returns the length, leaves tiny vectors unchanged.
    pub fn normalize(&mut self) -> f32 {
        let length = self.length();
        if length < EPSILON {
            return 0.0;
        }
        let inv_length = 1.0 / length;
        self.x *= inv_length;
        self.y *= inv_length;
        length
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, b: Vec2) -> Vec2 {
        Vec2::new(self.x + b.x, self.y + b.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, b: Vec2) -> Vec2 {
        Vec2::new(self.x - b.x, self.y - b.y)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

impl Mul<Vec2> for f32 {
    type Output = Vec2;
    fn mul(self, a: Vec2) -> Vec2 {
        Vec2::new(self * a.x, self * a.y)
    }
}

impl AddAssign for Vec2 {
    fn add_assign(&mut self, v: Vec2) {
        self.x += v.x;
        self.y += v.y;
    }
}

impl SubAssign for Vec2 {
    fn sub_assign(&mut self, v: Vec2) {
        self.x -= v.x;
        self.y -= v.y;
    }
}

impl MulAssign<f32> for Vec2 {
    fn mul_assign(&mut self, a: f32) {
        self.x *= a;
        self.y *= a;
    }
}

pub(crate) fn dot(a: Vec2, b: Vec2) -> f32 {
    a.x * b.x + a.y * b.y
}

pub(crate) fn cross(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

/// `b2Cross(v, s)`.
pub(crate) fn cross_vs(a: Vec2, s: f32) -> Vec2 {
    Vec2::new(s * a.y, -s * a.x)
}

/// `b2Cross(s, v)`.
pub(crate) fn cross_sv(s: f32, a: Vec2) -> Vec2 {
    Vec2::new(-s * a.y, s * a.x)
}

pub(crate) fn distance_squared(a: Vec2, b: Vec2) -> f32 {
    let c = a - b;
    dot(c, c)
}

pub(crate) fn vmin(a: Vec2, b: Vec2) -> Vec2 {
    Vec2::new(fmin(a.x, b.x), fmin(a.y, b.y))
}

pub(crate) fn vmax(a: Vec2, b: Vec2) -> Vec2 {
    Vec2::new(fmax(a.x, b.x), fmax(a.y, b.y))
}

/// `b2Min`: `a < b ? a : b` (NaN and signed-zero behaviour as in C++).
pub(crate) fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `b2Max`: `a > b ? a : b`.
pub(crate) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `b2Clamp(a, low, high)` = `b2Max(low, b2Min(a, high))`.
pub(crate) fn clamp(a: f32, low: f32, high: f32) -> f32 {
    fmax(low, fmin(a, high))
}

/// `b2Abs`: `a > 0 ? a : -a`.
pub(crate) fn fabs(a: f32) -> f32 {
    if a > 0.0 {
        a
    } else {
        -a
    }
}

/// A 2×2 matrix by columns (`b2Mat22`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Mat22 {
    pub ex: Vec2,
    pub ey: Vec2,
}

impl Mat22 {
    pub fn inverse(&self) -> Mat22 {
        let (a, b, c, d) = (self.ex.x, self.ey.x, self.ex.y, self.ey.y);
        let mut det = a * d - b * c;
        if det != 0.0 {
            det = 1.0 / det;
        }
        Mat22 {
            ex: Vec2::new(det * d, -det * c),
            ey: Vec2::new(-det * b, det * a),
        }
    }

    pub fn mul(&self, v: Vec2) -> Vec2 {
        Vec2::new(
            self.ex.x * v.x + self.ey.x * v.y,
            self.ex.y * v.x + self.ey.y * v.y,
        )
    }
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Vec3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

impl Vec3 {
    pub const fn new(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3 { x, y, z }
    }
    pub fn add(self, b: Vec3) -> Vec3 {
        Vec3::new(self.x + b.x, self.y + b.y, self.z + b.z)
    }
}

fn dot3(a: Vec3, b: Vec3) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

fn cross3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// A 3×3 matrix by columns (`b2Mat33`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Mat33 {
    pub ex: Vec3,
    pub ey: Vec3,
    pub ez: Vec3,
}

/// `b2Mat33::Solve33` and `Solve22` for one matrix solved against many right-hand
/// sides: the parts that do not depend on `b` (`ey × ez`, both determinants and their
/// reciprocals) are computed once, by the same operations, so every solve gives the
/// bits Box2D's per-call computation gives.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Mat33Solver {
    m: Mat33,
    ey_x_ez: Vec3,
    inv_det33: f32,
    inv_det22: f32,
}

impl Mat33Solver {
    pub fn new(m: Mat33) -> Self {
        let ey_x_ez = cross3(m.ey, m.ez);
        let mut inv_det33 = dot3(m.ex, ey_x_ez);
        if inv_det33 != 0.0 {
            inv_det33 = 1.0 / inv_det33;
        }
        let (a11, a12, a21, a22) = (m.ex.x, m.ey.x, m.ex.y, m.ey.y);
        let mut inv_det22 = a11 * a22 - a12 * a21;
        if inv_det22 != 0.0 {
            inv_det22 = 1.0 / inv_det22;
        }
        Mat33Solver {
            m,
            ey_x_ez,
            inv_det33,
            inv_det22,
        }
    }

    pub fn solve33(&self, b: Vec3) -> Vec3 {
        let (m, det) = (&self.m, self.inv_det33);
        Vec3::new(
            det * dot3(b, self.ey_x_ez),
            det * dot3(m.ex, cross3(b, m.ez)),
            det * dot3(m.ex, cross3(m.ey, b)),
        )
    }

    pub fn solve22(&self, b: Vec2) -> Vec2 {
        let m = &self.m;
        let (a11, a12, a21, a22) = (m.ex.x, m.ey.x, m.ex.y, m.ey.y);
        let det = self.inv_det22;
        Vec2::new(det * (a22 * b.x - a12 * b.y), det * (a11 * b.y - a21 * b.x))
    }
}

/// `b2Rot`: sine and cosine of an angle.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rot {
    pub s: f32,
    pub c: f32,
}

impl Rot {
    pub fn new(angle: f32) -> Rot {
        Rot {
            s: angle.sin(),
            c: angle.cos(),
        }
    }

    pub fn mul(&self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x - self.s * v.y, self.s * v.x + self.c * v.y)
    }

    pub fn mul_t(&self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x + self.s * v.y, -self.s * v.x + self.c * v.y)
    }
}

/// `b2MulT(q, r)`.
pub(crate) fn rot_mul_t(q: Rot, r: Rot) -> Rot {
    Rot {
        s: q.c * r.s - q.s * r.c,
        c: q.c * r.c + q.s * r.s,
    }
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Transform {
    pub p: Vec2,
    pub q: Rot,
}

impl Transform {
    pub fn new(p: Vec2, angle: f32) -> Transform {
        Transform {
            p,
            q: Rot::new(angle),
        }
    }

    pub fn mul(&self, v: Vec2) -> Vec2 {
        let x = (self.q.c * v.x - self.q.s * v.y) + self.p.x;
        let y = (self.q.s * v.x + self.q.c * v.y) + self.p.y;
        Vec2::new(x, y)
    }

    pub fn mul_t(&self, v: Vec2) -> Vec2 {
        let px = v.x - self.p.x;
        let py = v.y - self.p.y;
        Vec2::new(self.q.c * px + self.q.s * py, -self.q.s * px + self.q.c * py)
    }
}

/// `b2MulT(A, B)` for transforms.
pub(crate) fn xf_mul_t(a: &Transform, b: &Transform) -> Transform {
    Transform {
        q: rot_mul_t(a.q, b.q),
        p: a.q.mul_t(b.p - a.p),
    }
}

/// `b2Sweep`: a body's motion over a step, about its centre of mass.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sweep {
    pub local_center: Vec2,
    pub c0: Vec2,
    pub c: Vec2,
    pub a0: f32,
    pub a: f32,
    pub alpha0: f32,
}

impl Sweep {
    pub fn transform(&self, beta: f32) -> Transform {
        let p = (1.0 - beta) * self.c0 + beta * self.c;
        let angle = (1.0 - beta) * self.a0 + beta * self.a;
        let mut xf = Transform::new(p, angle);
        xf.p -= xf.q.mul(self.local_center);
        xf
    }

    /// pybox2d 2.3.10's `b2Sweep::Advance` (see the module docs).
    pub fn advance(&mut self, alpha: f32) {
        let beta = (alpha - self.alpha0) / (1.0 - self.alpha0);
        self.c0 = (1.0 - beta) * self.c0 + beta * self.c;
        self.a0 = (1.0 - beta) * self.a0 + beta * self.a;
        self.alpha0 = alpha;
    }

    pub fn normalize(&mut self) {
        let two_pi = 2.0 * PI;
        let d = two_pi * (self.a0 / two_pi).floor();
        self.a0 -= d;
        self.a -= d;
    }
}

/// `b2AABB`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Aabb {
    pub lower: Vec2,
    pub upper: Vec2,
}

impl Aabb {
    pub fn perimeter(&self) -> f32 {
        let wx = self.upper.x - self.lower.x;
        let wy = self.upper.y - self.lower.y;
        2.0 * (wx + wy)
    }

    pub fn combine(a: &Aabb, b: &Aabb) -> Aabb {
        Aabb {
            lower: vmin(a.lower, b.lower),
            upper: vmax(a.upper, b.upper),
        }
    }

    pub fn contains(&self, aabb: &Aabb) -> bool {
        self.lower.x <= aabb.lower.x
            && self.lower.y <= aabb.lower.y
            && aabb.upper.x <= self.upper.x
            && aabb.upper.y <= self.upper.y
    }

    pub fn overlaps(&self, b: &Aabb) -> bool {
        let d1 = b.lower - self.upper;
        let d2 = self.lower - b.upper;
        !(d1.x > 0.0 || d1.y > 0.0 || d2.x > 0.0 || d2.y > 0.0)
    }
}
