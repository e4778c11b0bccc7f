//! Contact manifolds: the edge–polygon collider (follows Box2D 2.3.1's `b2EPCollider` in
//! `b2CollideEdge.cpp`), `b2ClipSegmentToLine` and `b2WorldManifold::Initialize` from
//! `b2Collision.cpp` (zlib licence, Erin Catto).
//!
//! Only what LunarLander reaches: its terrain edges have no ghost vertices
//! (`m_hasVertex0 == m_hasVertex3 == false`), so only that branch of `b2EPCollider` is
//! here; the lander and legs never collide with each other (their filters exclude it),
//! so polygon–polygon manifolds are never computed. Circle manifolds do not occur.
//! The axis choice (`k_relativeTol * edge + k_absoluteTol`) and the clipping order decide
//! which points and ids the solver sees, so they are kept literally.

use super::math::xf_mul_t;
use super::math::{dot, Transform, Vec2, ANGULAR_SLOP, POLYGON_RADIUS};
use super::shapes::{Edge, Polygon};

const VERTEX: u8 = 0;
const FACE: u8 = 1;

/// `b2ContactFeature`; equality is `b2ContactID::key` equality.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ContactId {
    pub index_a: u8,
    pub index_b: u8,
    pub type_a: u8,
    pub type_b: u8,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ManifoldPoint {
    pub local_point: Vec2,
    pub normal_impulse: f32,
    pub tangent_impulse: f32,
    pub id: ContactId,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum ManifoldType {
    #[default]
    FaceA,
    FaceB,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Manifold {
    pub points: [ManifoldPoint; 2],
    pub local_normal: Vec2,
    pub local_point: Vec2,
    pub kind: ManifoldType,
    pub point_count: usize,
}

#[derive(Debug, Clone, Copy, Default)]
struct ClipVertex {
    v: Vec2,
    id: ContactId,
}

/// `b2ClipSegmentToLine`.
fn clip_segment_to_line(
    v_in: &[ClipVertex; 2],
    normal: Vec2,
    offset: f32,
    vertex_index_a: usize,
) -> ([ClipVertex; 2], usize) {
    let mut v_out = [ClipVertex::default(); 2];
    let mut num = 0;
    let distance0 = dot(normal, v_in[0].v) - offset;
    let distance1 = dot(normal, v_in[1].v) - offset;
    if distance0 <= 0.0 {
        v_out[num] = v_in[0];
        num += 1;
    }
    if distance1 <= 0.0 {
        v_out[num] = v_in[1];
        num += 1;
    }
    if distance0 * distance1 < 0.0 {
        let interp = distance0 / (distance0 - distance1);
        v_out[num].v = v_in[0].v + interp * (v_in[1].v - v_in[0].v);
        v_out[num].id = ContactId {
            index_a: vertex_index_a as u8,
            index_b: v_in[0].id.index_b,
            type_a: VERTEX,
            type_b: FACE,
        };
        num += 1;
    }
    (v_out, num)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum AxisType {
    Unknown,
    EdgeA,
    EdgeB,
}

struct EpAxis {
    kind: AxisType,
    index: usize,
    separation: f32,
}

/// `b2CollideEdgeAndPolygon` for an edge without ghost vertices.
pub(crate) fn collide_edge_and_polygon(
    edge: &Edge,
    xf_a: &Transform,
    polygon: &Polygon,
    xf_b: &Transform,
) -> Manifold {
    let mut manifold = Manifold::default();
    let xf = xf_mul_t(xf_a, xf_b);
    let centroid_b = xf.mul(polygon.centroid);
    let (v1, v2) = (edge.v[0], edge.v[1]);
    let mut edge1 = v2 - v1;
    edge1.normalize();
    let normal1 = Vec2::new(edge1.y, -edge1.x);
    let offset1 = dot(normal1, centroid_b - v1);
    let front = offset1 >= 0.0;
    // No ghost vertices: both limits are -normal1 (front) or normal1 (back).
    let (normal, lower_limit, upper_limit) = if front {
        (normal1, -normal1, -normal1)
    } else {
        (-normal1, normal1, normal1)
    };
    let vertices: Vec<Vec2> = polygon.vertices.iter().map(|&v| xf.mul(v)).collect();
    let normals: Vec<Vec2> = polygon.normals.iter().map(|&n| xf.q.mul(n)).collect();
    let count = vertices.len();
    let radius = 2.0 * POLYGON_RADIUS;

    // ComputeEdgeSeparation.
    let mut edge_axis = EpAxis {
        kind: AxisType::EdgeA,
        index: if front { 0 } else { 1 },
        separation: f32::MAX,
    };
    for &v in &vertices {
        let s = dot(normal, v - v1);
        if s < edge_axis.separation {
            edge_axis.separation = s;
        }
    }
    if edge_axis.separation > radius {
        return manifold;
    }
    let polygon_axis = polygon_separation(
        &vertices,
        &normals,
        v1,
        v2,
        normal,
        lower_limit,
        upper_limit,
        radius,
    );
    if polygon_axis.kind != AxisType::Unknown && polygon_axis.separation > radius {
        return manifold;
    }
    let k_relative_tol = 0.98f32;
    let k_absolute_tol = 0.001f32;
    let primary = if polygon_axis.kind == AxisType::Unknown {
        edge_axis
    } else if polygon_axis.separation > k_relative_tol * edge_axis.separation + k_absolute_tol {
        polygon_axis
    } else {
        edge_axis
    };

    let mut ie = [ClipVertex::default(); 2];
    let (rf_i1, rf_i2, rf_v1, rf_v2, rf_normal);
    if primary.kind == AxisType::EdgeA {
        manifold.kind = ManifoldType::FaceA;
        let mut best_index = 0;
        let mut best_value = dot(normal, normals[0]);
        for (i, &n) in normals.iter().enumerate().skip(1) {
            let value = dot(normal, n);
            if value < best_value {
                best_value = value;
                best_index = i;
            }
        }
        let i1 = best_index;
        let i2 = if i1 + 1 < count { i1 + 1 } else { 0 };
        for (k, i) in [i1, i2].into_iter().enumerate() {
            ie[k] = ClipVertex {
                v: vertices[i],
                id: ContactId {
                    index_a: 0,
                    index_b: i as u8,
                    type_a: FACE,
                    type_b: VERTEX,
                },
            };
        }
        if front {
            (rf_i1, rf_i2, rf_v1, rf_v2, rf_normal) = (0, 1, v1, v2, normal1);
        } else {
            (rf_i1, rf_i2, rf_v1, rf_v2, rf_normal) = (1, 0, v2, v1, -normal1);
        }
    } else {
        manifold.kind = ManifoldType::FaceB;
        for (k, v) in [v1, v2].into_iter().enumerate() {
            ie[k] = ClipVertex {
                v,
                id: ContactId {
                    index_a: 0,
                    index_b: primary.index as u8,
                    type_a: VERTEX,
                    type_b: FACE,
                },
            };
        }
        rf_i1 = primary.index;
        rf_i2 = if rf_i1 + 1 < count { rf_i1 + 1 } else { 0 };
        rf_v1 = vertices[rf_i1];
        rf_v2 = vertices[rf_i2];
        rf_normal = normals[rf_i1];
    }
    let side_normal1 = Vec2::new(rf_normal.y, -rf_normal.x);
    let side_normal2 = -side_normal1;
    let side_offset1 = dot(side_normal1, rf_v1);
    let side_offset2 = dot(side_normal2, rf_v2);
    let (clip1, np) = clip_segment_to_line(&ie, side_normal1, side_offset1, rf_i1);
    if np < 2 {
        return manifold;
    }
    let (clip2, np) = clip_segment_to_line(&clip1, side_normal2, side_offset2, rf_i2);
    if np < 2 {
        return manifold;
    }
    if primary.kind == AxisType::EdgeA {
        manifold.local_normal = rf_normal;
        manifold.local_point = rf_v1;
    } else {
        manifold.local_normal = polygon.normals[rf_i1];
        manifold.local_point = polygon.vertices[rf_i1];
    }
    let mut point_count = 0;
    for cv in &clip2 {
        let separation = dot(rf_normal, cv.v - rf_v1);
        if separation <= radius {
            let cp = &mut manifold.points[point_count];
            if primary.kind == AxisType::EdgeA {
                cp.local_point = xf.mul_t(cv.v);
                cp.id = cv.id;
            } else {
                cp.local_point = cv.v;
                cp.id = ContactId {
                    type_a: cv.id.type_b,
                    type_b: cv.id.type_a,
                    index_a: cv.id.index_b,
                    index_b: cv.id.index_a,
                };
            }
            point_count += 1;
        }
    }
    manifold.point_count = point_count;
    manifold
}

/// `b2EPCollider::ComputePolygonSeparation`.
#[allow(clippy::too_many_arguments)]
fn polygon_separation(
    vertices: &[Vec2],
    normals: &[Vec2],
    v1: Vec2,
    v2: Vec2,
    normal: Vec2,
    lower_limit: Vec2,
    upper_limit: Vec2,
    radius: f32,
) -> EpAxis {
    let mut axis = EpAxis {
        kind: AxisType::Unknown,
        index: usize::MAX,
        separation: -f32::MAX,
    };
    let perp = Vec2::new(-normal.y, normal.x);
    for (i, (&v, &nb)) in vertices.iter().zip(normals).enumerate() {
        let n = -nb;
        let s1 = dot(n, v - v1);
        let s2 = dot(n, v - v2);
        let s = super::math::fmin(s1, s2);
        if s > radius {
            return EpAxis {
                kind: AxisType::EdgeB,
                index: i,
                separation: s,
            };
        }
        let limit = if dot(n, perp) >= 0.0 {
            upper_limit
        } else {
            lower_limit
        };
        if dot(n - limit, normal) < -ANGULAR_SLOP {
            continue;
        }
        if s > axis.separation {
            axis = EpAxis {
                kind: AxisType::EdgeB,
                index: i,
                separation: s,
            };
        }
    }
    axis
}

/// `b2WorldManifold::Initialize` for face manifolds: the world normal and points.
pub(crate) fn world_manifold(
    m: &Manifold,
    xf_a: &Transform,
    radius_a: f32,
    xf_b: &Transform,
    radius_b: f32,
) -> (Vec2, [Vec2; 2]) {
    let mut points = [Vec2::ZERO; 2];
    if m.point_count == 0 {
        return (Vec2::ZERO, points);
    }
    match m.kind {
        ManifoldType::FaceA => {
            let normal = xf_a.q.mul(m.local_normal);
            let plane_point = xf_a.mul(m.local_point);
            for (i, p) in points.iter_mut().enumerate().take(m.point_count) {
                let clip_point = xf_b.mul(m.points[i].local_point);
                let c_a = clip_point + (radius_a - dot(clip_point - plane_point, normal)) * normal;
                let c_b = clip_point - radius_b * normal;
                *p = 0.5 * (c_a + c_b);
            }
            (normal, points)
        }
        ManifoldType::FaceB => {
            let normal = xf_b.q.mul(m.local_normal);
            let plane_point = xf_b.mul(m.local_point);
            for (i, p) in points.iter_mut().enumerate().take(m.point_count) {
                let clip_point = xf_a.mul(m.points[i].local_point);
                let c_b = clip_point + (radius_b - dot(clip_point - plane_point, normal)) * normal;
                let c_a = clip_point - radius_a * normal;
                *p = 0.5 * (c_a + c_b);
            }
            (-normal, points)
        }
    }
}
