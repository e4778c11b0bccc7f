//! GJK distance between two convex proxies: follows Box2D 2.3.1's `b2Distance`,
//! `b2Simplex` and `b2DistanceProxy` (zlib licence, Erin Catto).
//!
//! Used only by the time of impact. The simplex cache carries vertex indices and the
//! metric between calls, and `ReadCache`'s metric test decides whether the old simplex is
//! reused, so the barycentric solves (`Solve2`, `Solve3`) keep Box2D's expressions and
//! comparison order.

use super::math::{cross, cross_sv, cross_vs, dot, Transform, Vec2, EPSILON};

/// `b2DistanceProxy`: vertices of a convex shape and its radius.
#[derive(Clone, Copy)]
pub(crate) struct Proxy<'a> {
    pub vertices: &'a [Vec2],
    pub radius: f32,
}

impl Proxy<'_> {
    pub fn support(&self, d: Vec2) -> usize {
        let mut best_index = 0;
        let mut best_value = dot(self.vertices[0], d);
        for (i, &v) in self.vertices.iter().enumerate().skip(1) {
            let value = dot(v, d);
            if value > best_value {
                best_index = i;
                best_value = value;
            }
        }
        best_index
    }
}

/// `b2SimplexCache`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SimplexCache {
    pub metric: f32,
    pub count: usize,
    pub index_a: [usize; 3],
    pub index_b: [usize; 3],
}

#[derive(Debug, Clone, Copy, Default)]
struct SimplexVertex {
    w_a: Vec2,
    w_b: Vec2,
    w: Vec2,
    a: f32,
    index_a: usize,
    index_b: usize,
}

struct Simplex {
    v: [SimplexVertex; 3],
    count: usize,
}

fn make_vertex(
    pa: &Proxy,
    xa: &Transform,
    ia: usize,
    pb: &Proxy,
    xb: &Transform,
    ib: usize,
) -> SimplexVertex {
    let w_a = xa.mul(pa.vertices[ia]);
    let w_b = xb.mul(pb.vertices[ib]);
    SimplexVertex {
        w_a,
        w_b,
        w: w_b - w_a,
        a: 0.0,
        index_a: ia,
        index_b: ib,
    }
}

impl Simplex {
    fn read_cache(cache: &SimplexCache, pa: &Proxy, xa: &Transform, pb: &Proxy, xb: &Transform) -> Simplex {
        let mut s = Simplex {
            v: [SimplexVertex::default(); 3],
            count: cache.count,
        };
        for i in 0..s.count {
            s.v[i] = make_vertex(pa, xa, cache.index_a[i], pb, xb, cache.index_b[i]);
        }
        if s.count > 1 {
            let metric1 = cache.metric;
            let metric2 = s.metric();
            if metric2 < 0.5 * metric1 || 2.0 * metric1 < metric2 || metric2 < EPSILON {
                s.count = 0;
            }
        }
        if s.count == 0 {
            s.v[0] = make_vertex(pa, xa, 0, pb, xb, 0);
            s.v[0].a = 1.0;
            s.count = 1;
        }
        s
    }

    fn write_cache(&self, cache: &mut SimplexCache) {
        cache.metric = self.metric();
        cache.count = self.count;
        for i in 0..self.count {
            cache.index_a[i] = self.v[i].index_a;
            cache.index_b[i] = self.v[i].index_b;
        }
    }

    fn search_direction(&self) -> Vec2 {
        match self.count {
            1 => -self.v[0].w,
            2 => {
                let e12 = self.v[1].w - self.v[0].w;
                let sgn = cross(e12, -self.v[0].w);
                if sgn > 0.0 {
                    cross_sv(1.0, e12)
                } else {
                    cross_vs(e12, 1.0)
                }
            }
            _ => Vec2::ZERO,
        }
    }

    fn witness_points(&self) -> (Vec2, Vec2) {
        let [v1, v2, v3] = &self.v;
        match self.count {
            1 => (v1.w_a, v1.w_b),
            2 => (v1.a * v1.w_a + v2.a * v2.w_a, v1.a * v1.w_b + v2.a * v2.w_b),
            3 => {
                let p = v1.a * v1.w_a + v2.a * v2.w_a + v3.a * v3.w_a;
                (p, p)
            }
            _ => (Vec2::ZERO, Vec2::ZERO),
        }
    }

    fn metric(&self) -> f32 {
        let [v1, v2, v3] = &self.v;
        match self.count {
            2 => (v1.w - v2.w).length(),
            3 => cross(v2.w - v1.w, v3.w - v1.w),
            _ => 0.0,
        }
    }

    fn solve2(&mut self) {
        let w1 = self.v[0].w;
        let w2 = self.v[1].w;
        let e12 = w2 - w1;
        let d12_2 = -dot(w1, e12);
        if d12_2 <= 0.0 {
            self.v[0].a = 1.0;
            self.count = 1;
            return;
        }
        let d12_1 = dot(w2, e12);
        if d12_1 <= 0.0 {
            self.v[1].a = 1.0;
            self.count = 1;
            self.v[0] = self.v[1];
            return;
        }
        let inv_d12 = 1.0 / (d12_1 + d12_2);
        self.v[0].a = d12_1 * inv_d12;
        self.v[1].a = d12_2 * inv_d12;
        self.count = 2;
    }

    fn solve3(&mut self) {
        let (w1, w2, w3) = (self.v[0].w, self.v[1].w, self.v[2].w);
        let e12 = w2 - w1;
        let d12_1 = dot(w2, e12);
        let d12_2 = -dot(w1, e12);
        let e13 = w3 - w1;
        let d13_1 = dot(w3, e13);
        let d13_2 = -dot(w1, e13);
        let e23 = w3 - w2;
        let d23_1 = dot(w3, e23);
        let d23_2 = -dot(w2, e23);
        let n123 = cross(e12, e13);
        let d123_1 = n123 * cross(w2, w3);
        let d123_2 = n123 * cross(w3, w1);
        let d123_3 = n123 * cross(w1, w2);
        if d12_2 <= 0.0 && d13_2 <= 0.0 {
            self.v[0].a = 1.0;
            self.count = 1;
            return;
        }
        if d12_1 > 0.0 && d12_2 > 0.0 && d123_3 <= 0.0 {
            let inv = 1.0 / (d12_1 + d12_2);
            self.v[0].a = d12_1 * inv;
            self.v[1].a = d12_2 * inv;
            self.count = 2;
            return;
        }
        if d13_1 > 0.0 && d13_2 > 0.0 && d123_2 <= 0.0 {
            let inv = 1.0 / (d13_1 + d13_2);
            self.v[0].a = d13_1 * inv;
            self.v[2].a = d13_2 * inv;
            self.count = 2;
            self.v[1] = self.v[2];
            return;
        }
        if d12_1 <= 0.0 && d23_2 <= 0.0 {
            self.v[1].a = 1.0;
            self.count = 1;
            self.v[0] = self.v[1];
            return;
        }
        if d13_1 <= 0.0 && d23_1 <= 0.0 {
            self.v[2].a = 1.0;
            self.count = 1;
            self.v[0] = self.v[2];
            return;
        }
        if d23_1 > 0.0 && d23_2 > 0.0 && d123_1 <= 0.0 {
            let inv = 1.0 / (d23_1 + d23_2);
            self.v[1].a = d23_1 * inv;
            self.v[2].a = d23_2 * inv;
            self.count = 2;
            self.v[0] = self.v[2];
            return;
        }
        let inv = 1.0 / (d123_1 + d123_2 + d123_3);
        self.v[0].a = d123_1 * inv;
        self.v[1].a = d123_2 * inv;
        self.v[2].a = d123_3 * inv;
        self.count = 3;
    }
}

/// `b2Distance` with `useRadii == false`: the distance between the core shapes.
pub(crate) fn distance(
    cache: &mut SimplexCache,
    pa: &Proxy,
    xa: &Transform,
    pb: &Proxy,
    xb: &Transform,
) -> f32 {
    let mut simplex = Simplex::read_cache(cache, pa, xa, pb, xb);
    const K_MAX_ITERS: usize = 20;
    let mut save_a = [0usize; 3];
    let mut save_b = [0usize; 3];
    let mut iter = 0;
    while iter < K_MAX_ITERS {
        let save_count = simplex.count;
        for i in 0..save_count {
            save_a[i] = simplex.v[i].index_a;
            save_b[i] = simplex.v[i].index_b;
        }
        match simplex.count {
            2 => simplex.solve2(),
            3 => simplex.solve3(),
            _ => {}
        }
        if simplex.count == 3 {
            break;
        }
        let d = simplex.search_direction();
        if d.length_squared() < EPSILON * EPSILON {
            break;
        }
        let ia = pa.support(xa.q.mul_t(-d));
        let ib = pb.support(xb.q.mul_t(d));
        let vertex = make_vertex(pa, xa, ia, pb, xb, ib);
        simplex.v[simplex.count] = SimplexVertex {
            a: simplex.v[simplex.count].a,
            ..vertex
        };
        iter += 1;
        if (0..save_count).any(|i| ia == save_a[i] && ib == save_b[i]) {
            break;
        }
        simplex.count += 1;
    }
    let (point_a, point_b) = simplex.witness_points();
    simplex.write_cache(cache);
    (point_a - point_b).length()
}
