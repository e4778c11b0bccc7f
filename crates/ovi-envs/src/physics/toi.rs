//! Time of impact of two swept proxies: follows Box2D 2.3.1's `b2TimeOfImpact` and
//! `b2SeparationFunction` (zlib licence, Erin Catto).
//!
//! Conservative advancement with a GJK distance per outer iteration and a root finder
//! alternating bisection and the secant step `a1 + (target - s1) * (a2 - a1) / (s2 - s1)`
//! (evaluated left to right, as C++ does). Sweeps are interpolated by
//! [`Sweep::transform`], whose rounding is part of the result.

use super::distance::{distance, Proxy, SimplexCache};
use super::math::{cross_vs, dot, fabs, fmax, Sweep, Vec2, LINEAR_SLOP, MAX_POLYGON_VERTICES};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ToiState {
    Failed,
    Overlapped,
    Touching,
    Separated,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum SepType {
    Points,
    FaceA,
    FaceB,
}

struct SeparationFunction<'a> {
    pa: Proxy<'a>,
    pb: Proxy<'a>,
    sweep_a: Sweep,
    sweep_b: Sweep,
    kind: SepType,
    local_point: Vec2,
    axis: Vec2,
}

impl<'a> SeparationFunction<'a> {
    fn new(
        cache: &SimplexCache,
        pa: Proxy<'a>,
        sweep_a: Sweep,
        pb: Proxy<'a>,
        sweep_b: Sweep,
        t1: f32,
    ) -> Self {
        let xf_a = sweep_a.transform(t1);
        let xf_b = sweep_b.transform(t1);
        let mut f = SeparationFunction {
            pa,
            pb,
            sweep_a,
            sweep_b,
            kind: SepType::Points,
            local_point: Vec2::ZERO,
            axis: Vec2::ZERO,
        };
        if cache.count == 1 {
            let point_a = xf_a.mul(pa.vertices[cache.index_a[0]]);
            let point_b = xf_b.mul(pb.vertices[cache.index_b[0]]);
            f.axis = point_b - point_a;
            f.axis.normalize();
        } else if cache.index_a[0] == cache.index_a[1] {
            f.kind = SepType::FaceB;
            let b1 = pb.vertices[cache.index_b[0]];
            let b2 = pb.vertices[cache.index_b[1]];
            f.axis = cross_vs(b2 - b1, 1.0);
            f.axis.normalize();
            let normal = xf_b.q.mul(f.axis);
            f.local_point = 0.5 * (b1 + b2);
            let point_b = xf_b.mul(f.local_point);
            let point_a = xf_a.mul(pa.vertices[cache.index_a[0]]);
            if dot(point_a - point_b, normal) < 0.0 {
                f.axis = -f.axis;
            }
        } else {
            f.kind = SepType::FaceA;
            let a1 = pa.vertices[cache.index_a[0]];
            let a2 = pa.vertices[cache.index_a[1]];
            f.axis = cross_vs(a2 - a1, 1.0);
            f.axis.normalize();
            let normal = xf_a.q.mul(f.axis);
            f.local_point = 0.5 * (a1 + a2);
            let point_a = xf_a.mul(f.local_point);
            let point_b = xf_b.mul(pb.vertices[cache.index_b[0]]);
            if dot(point_b - point_a, normal) < 0.0 {
                f.axis = -f.axis;
            }
        }
        f
    }

    /// `FindMinSeparation`: the deepest support points at `t` and their separation.
    fn find_min_separation(&self, t: f32) -> (usize, usize, f32) {
        let xf_a = self.sweep_a.transform(t);
        let xf_b = self.sweep_b.transform(t);
        match self.kind {
            SepType::Points => {
                let ia = self.pa.support(xf_a.q.mul_t(self.axis));
                let ib = self.pb.support(xf_b.q.mul_t(-self.axis));
                let point_a = xf_a.mul(self.pa.vertices[ia]);
                let point_b = xf_b.mul(self.pb.vertices[ib]);
                (ia, ib, dot(point_b - point_a, self.axis))
            }
            SepType::FaceA => {
                let normal = xf_a.q.mul(self.axis);
                let point_a = xf_a.mul(self.local_point);
                let ib = self.pb.support(xf_b.q.mul_t(-normal));
                let point_b = xf_b.mul(self.pb.vertices[ib]);
                (usize::MAX, ib, dot(point_b - point_a, normal))
            }
            SepType::FaceB => {
                let normal = xf_b.q.mul(self.axis);
                let point_b = xf_b.mul(self.local_point);
                let ia = self.pa.support(xf_a.q.mul_t(-normal));
                let point_a = xf_a.mul(self.pa.vertices[ia]);
                (ia, usize::MAX, dot(point_a - point_b, normal))
            }
        }
    }

    fn evaluate(&self, ia: usize, ib: usize, t: f32) -> f32 {
        let xf_a = self.sweep_a.transform(t);
        let xf_b = self.sweep_b.transform(t);
        match self.kind {
            SepType::Points => {
                let point_a = xf_a.mul(self.pa.vertices[ia]);
                let point_b = xf_b.mul(self.pb.vertices[ib]);
                dot(point_b - point_a, self.axis)
            }
            SepType::FaceA => {
                let normal = xf_a.q.mul(self.axis);
                let point_a = xf_a.mul(self.local_point);
                let point_b = xf_b.mul(self.pb.vertices[ib]);
                dot(point_b - point_a, normal)
            }
            SepType::FaceB => {
                let normal = xf_b.q.mul(self.axis);
                let point_b = xf_b.mul(self.local_point);
                let point_a = xf_a.mul(self.pa.vertices[ia]);
                dot(point_a - point_b, normal)
            }
        }
    }
}

/// `b2TimeOfImpact` with `tMax = 1`: the state and the time in [0, 1].
pub(crate) fn time_of_impact(pa: Proxy, sweep_a: Sweep, pb: Proxy, sweep_b: Sweep) -> (ToiState, f32) {
    let t_max = 1.0f32;
    let mut sweep_a = sweep_a;
    let mut sweep_b = sweep_b;
    sweep_a.normalize();
    sweep_b.normalize();
    let total_radius = pa.radius + pb.radius;
    let target = fmax(LINEAR_SLOP, total_radius - 3.0 * LINEAR_SLOP);
    let tolerance = 0.25 * LINEAR_SLOP;
    let mut t1 = 0.0f32;
    const K_MAX_ITERATIONS: i32 = 20;
    let mut iter = 0;
    let mut cache = SimplexCache::default();
    loop {
        let xf_a = sweep_a.transform(t1);
        let xf_b = sweep_b.transform(t1);
        let d = distance(&mut cache, &pa, &xf_a, &pb, &xf_b);
        if d <= 0.0 {
            return (ToiState::Overlapped, 0.0);
        }
        if d < target + tolerance {
            return (ToiState::Touching, t1);
        }
        let fcn = SeparationFunction::new(&cache, pa, sweep_a, pb, sweep_b, t1);
        let mut t2 = t_max;
        let mut push_back_iter = 0;
        loop {
            let (ia, ib, mut s2) = fcn.find_min_separation(t2);
            if s2 > target + tolerance {
                return (ToiState::Separated, t_max);
            }
            if s2 > target - tolerance {
                t1 = t2;
                break;
            }
            let mut s1 = fcn.evaluate(ia, ib, t1);
            if s1 < target - tolerance {
                return (ToiState::Failed, t1);
            }
            if s1 <= target + tolerance {
                return (ToiState::Touching, t1);
            }
            let mut root_iter_count = 0;
            let (mut a1, mut a2) = (t1, t2);
            loop {
                let t = if root_iter_count & 1 == 1 {
                    a1 + (target - s1) * (a2 - a1) / (s2 - s1)
                } else {
                    0.5 * (a1 + a2)
                };
                root_iter_count += 1;
                let s = fcn.evaluate(ia, ib, t);
                if fabs(s - target) < tolerance {
                    t2 = t;
                    break;
                }
                if s > target {
                    a1 = t;
                    s1 = s;
                } else {
                    a2 = t;
                    s2 = s;
                }
                if root_iter_count == 50 {
                    break;
                }
            }
            push_back_iter += 1;
            if push_back_iter == MAX_POLYGON_VERTICES {
                break;
            }
        }
        iter += 1;
        if iter == K_MAX_ITERATIONS {
            return (ToiState::Failed, t1);
        }
    }
}
