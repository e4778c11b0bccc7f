//! Polygon and edge shapes: follows Box2D 2.3.1's `b2PolygonShape` (`Set`'s gift-wrap
//! hull, `SetAsBox`, `ComputeCentroid`, `ComputeMass`, `ComputeAABB`) and `b2EdgeShape`
//! (zlib licence, Erin Catto).
//!
//! Order matters in `ComputeMass` and the centroid: triangle fans are summed in vertex
//! order about the vertex mean `s` (mass) or the origin (centroid), with
//! `triangleArea * k_inv3` formed before it scales the vector, as in C++.

use super::math::{
    cross, cross_vs, distance_squared, dot, vmax, vmin, Aabb, Transform, Vec2, LINEAR_SLOP,
    MAX_POLYGON_VERTICES, POLYGON_RADIUS,
};

/// A convex polygon, counter-clockwise, with outward unit normals.
#[derive(Debug, Clone)]
pub(crate) struct Polygon {
    pub centroid: Vec2,
    pub vertices: Vec<Vec2>,
    pub normals: Vec<Vec2>,
    pub radius: f32,
}

/// A line segment without ghost vertices (pybox2d's `edgeShape(vertices=...)`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Edge {
    /// `m_vertex1`, `m_vertex2`.
    pub v: [Vec2; 2],
    pub radius: f32,
}

#[derive(Debug, Clone)]
pub(crate) enum Shape {
    Edge(Edge),
    Polygon(Polygon),
}

/// `b2MassData`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MassData {
    pub mass: f32,
    pub center: Vec2,
    pub i: f32,
}

impl Edge {
    pub fn new(v1: Vec2, v2: Vec2) -> Edge {
        Edge {
            v: [v1, v2],
            radius: POLYGON_RADIUS,
        }
    }
}

impl Polygon {
    /// `b2PolygonShape::SetAsBox(hx, hy)`.
    pub fn new_box(hx: f32, hy: f32) -> Polygon {
        Polygon {
            centroid: Vec2::ZERO,
            vertices: vec![
                Vec2::new(-hx, -hy),
                Vec2::new(hx, -hy),
                Vec2::new(hx, hy),
                Vec2::new(-hx, hy),
            ],
            normals: vec![
                Vec2::new(0.0, -1.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
                Vec2::new(-1.0, 0.0),
            ],
            radius: POLYGON_RADIUS,
        }
    }

    /// `b2PolygonShape::Set`: welds near-duplicate points, then gift-wraps the hull
    /// starting from the rightmost (then lowest) point.
    pub fn new_hull(points: &[Vec2]) -> Polygon {
        let n = points.len().min(MAX_POLYGON_VERTICES);
        let mut ps: Vec<Vec2> = Vec::with_capacity(n);
        for &v in &points[..n] {
            if ps.iter().all(|&p| distance_squared(v, p) >= 0.5 * LINEAR_SLOP) {
                ps.push(v);
            }
        }
        if ps.len() < 3 {
            return Polygon::new_box(1.0, 1.0);
        }
        let hull = gift_wrap(&ps);
        if hull.len() < 3 {
            return Polygon::new_box(1.0, 1.0);
        }
        let vertices: Vec<Vec2> = hull.iter().map(|&i| ps[i]).collect();
        let m = vertices.len();
        let normals = (0..m)
            .map(|i| {
                let edge = vertices[(i + 1) % m] - vertices[i];
                let mut nrm = cross_vs(edge, 1.0);
                nrm.normalize();
                nrm
            })
            .collect();
        Polygon {
            centroid: centroid(&vertices),
            vertices,
            normals,
            radius: POLYGON_RADIUS,
        }
    }

    pub fn compute_mass(&self, density: f32) -> MassData {
        let count = self.vertices.len();
        let mut center = Vec2::ZERO;
        let mut area = 0.0f32;
        let mut inertia = 0.0f32;
        let mut s = Vec2::ZERO;
        for &v in &self.vertices {
            s += v;
        }
        s *= 1.0 / count as f32;
        let k_inv3 = 1.0f32 / 3.0;
        for i in 0..count {
            let e1 = self.vertices[i] - s;
            let e2 = self.vertices[(i + 1) % count] - s;
            let d = cross(e1, e2);
            let triangle_area = 0.5 * d;
            area += triangle_area;
            center += (triangle_area * k_inv3) * (e1 + e2);
            let (ex1, ey1, ex2, ey2) = (e1.x, e1.y, e2.x, e2.y);
            let intx2 = ex1 * ex1 + ex2 * ex1 + ex2 * ex2;
            let inty2 = ey1 * ey1 + ey2 * ey1 + ey2 * ey2;
            inertia += (0.25 * k_inv3 * d) * (intx2 + inty2);
        }
        let mass = density * area;
        center *= 1.0 / area;
        let mc = center + s;
        let mut i = density * inertia;
        i += mass * (dot(mc, mc) - dot(center, center));
        MassData { mass, center: mc, i }
    }
}

/// The gift-wrapping loop of `b2PolygonShape::Set`: indices into `ps`, in hull order.
fn gift_wrap(ps: &[Vec2]) -> Vec<usize> {
    let n = ps.len();
    let mut i0 = 0;
    let mut x0 = ps[0].x;
    for (i, p) in ps.iter().enumerate().skip(1) {
        if p.x > x0 || (p.x == x0 && p.y < ps[i0].y) {
            i0 = i;
            x0 = p.x;
        }
    }
    let mut hull = Vec::new();
    let mut ih = i0;
    loop {
        hull.push(ih);
        let cur = ps[ih];
        let mut ie = 0;
        for j in 1..n {
            if ie == ih {
                ie = j;
                continue;
            }
            let r = ps[ie] - cur;
            let v = ps[j] - cur;
            let c = cross(r, v);
            if c < 0.0 {
                ie = j;
            }
            if c == 0.0 && v.length_squared() > r.length_squared() {
                ie = j;
            }
        }
        ih = ie;
        if ie == i0 || hull.len() > MAX_POLYGON_VERTICES {
            break;
        }
    }
    hull
}

/// `ComputeCentroid` (triangle fan about the origin).
fn centroid(vs: &[Vec2]) -> Vec2 {
    let mut c = Vec2::ZERO;
    let mut area = 0.0f32;
    let p_ref = Vec2::ZERO;
    let inv3 = 1.0f32 / 3.0;
    for i in 0..vs.len() {
        let p1 = p_ref;
        let p2 = vs[i];
        let p3 = vs[(i + 1) % vs.len()];
        let d = cross(p2 - p1, p3 - p1);
        let triangle_area = 0.5 * d;
        area += triangle_area;
        c += (triangle_area * inv3) * (p1 + p2 + p3);
    }
    c *= 1.0 / area;
    c
}

impl Shape {
    pub fn radius(&self) -> f32 {
        match self {
            Shape::Edge(e) => e.radius,
            Shape::Polygon(p) => p.radius,
        }
    }

    pub fn compute_aabb(&self, xf: &Transform) -> Aabb {
        let (lower, upper, r) = match self {
            Shape::Edge(e) => {
                let v1 = xf.mul(e.v[0]);
                let v2 = xf.mul(e.v[1]);
                (vmin(v1, v2), vmax(v1, v2), e.radius)
            }
            Shape::Polygon(p) => {
                let mut lower = xf.mul(p.vertices[0]);
                let mut upper = lower;
                for &v in &p.vertices[1..] {
                    let v = xf.mul(v);
                    lower = vmin(lower, v);
                    upper = vmax(upper, v);
                }
                (lower, upper, p.radius)
            }
        };
        let r = Vec2::new(r, r);
        Aabb {
            lower: lower - r,
            upper: upper + r,
        }
    }

    /// `b2DistanceProxy::Set`: the shape's vertices and radius.
    pub fn proxy(&self) -> (&[Vec2], f32) {
        match self {
            Shape::Edge(e) => (&e.v[..], e.radius),
            Shape::Polygon(p) => (&p.vertices[..], p.radius),
        }
    }
}
