//! A small safe layer over `box2d/ovi_box2d.cpp`, the C interface to the vendored
//! Box2D 2.3.1 (patched to round like pybox2d; see `box2d/README.md`). It exposes only
//! what LunarLander needs. Bodies are plain handles that stay valid for as long as the
//! [`World`] that made them: this module never destroys a body on its own, and every
//! body dies with its world.

use std::ptr::NonNull;

#[repr(C)]
struct RawWorld {
    _private: [u8; 0],
}

#[repr(C)]
struct RawBody {
    _private: [u8; 0],
}

use crate::physics::{BodyState, ContactFlags, Filter, Material, PhysicsWorld, Revolute};

extern "C" {
    fn ovi_world_new(gx: f32, gy: f32) -> *mut RawWorld;
    fn ovi_world_free(w: *mut RawWorld);
    fn ovi_world_step(w: *mut RawWorld, dt: f32, velocity_iterations: i32, position_iterations: i32);
    fn ovi_world_contacts(w: *const RawWorld) -> ContactFlags;
    fn ovi_body_new(w: *mut RawWorld, dynamic: i32, x: f32, y: f32, angle: f32, tag: isize) -> *mut RawBody;
    fn ovi_body_add_edge(b: *mut RawBody, x1: f32, y1: f32, x2: f32, y2: f32, density: f32, friction: f32);
    fn ovi_body_add_polygon(
        b: *mut RawBody,
        xy: *const f32,
        n: i32,
        density: f32,
        friction: f32,
        restitution: f32,
        category: u16,
        mask: u16,
    );
    fn ovi_body_add_box(
        b: *mut RawBody,
        hw: f32,
        hh: f32,
        density: f32,
        friction: f32,
        restitution: f32,
        category: u16,
        mask: u16,
    );
    #[allow(clippy::too_many_arguments)]
    fn ovi_revolute_new(
        w: *mut RawWorld,
        a: *mut RawBody,
        b: *mut RawBody,
        anchor_ax: f32,
        anchor_ay: f32,
        anchor_bx: f32,
        anchor_by: f32,
        reference_angle: f32,
        enable_motor: i32,
        enable_limit: i32,
        max_motor_torque: f32,
        motor_speed: f32,
        lower_angle: f32,
        upper_angle: f32,
    );
    fn ovi_body_apply_force_to_center(b: *mut RawBody, fx: f32, fy: f32, wake: i32);
    fn ovi_body_apply_linear_impulse(b: *mut RawBody, ix: f32, iy: f32, px: f32, py: f32, wake: i32);
    fn ovi_body_state(b: *const RawBody, out: *mut BodyState);
}

/// A body of one [`World`]; only that world's methods accept it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Body(NonNull<RawBody>);

// SAFETY: a Body is only dereferenced inside its World's methods, which need that World
// borrowed; sending the handle without the world gives no access to anything.
unsafe impl Send for Body {}

/// An owned Box2D world with Gymnasium's contact listener attached.
pub(crate) struct World {
    ptr: NonNull<RawWorld>,
    /// The bodies by creation index (the [`PhysicsWorld`] handles).
    bodies: Vec<Body>,
}

// SAFETY: the world and its bodies are reachable only through this owner (Body handles
// are only usable via `&World`/`&mut World`), so moving it to another thread moves all
// of it. Box2D 2.3 keeps no thread-local state; its only mutable globals are profiling
// counters (b2_gjkCalls, b2_toiCalls, ...) that the simulation never reads.
unsafe impl Send for World {}

impl World {
    pub(crate) fn new(gx: f32, gy: f32) -> Self {
        // SAFETY: plain constructor; `new` in C++ aborts rather than returning null.
        let ptr = unsafe { ovi_world_new(gx, gy) };
        World {
            ptr: NonNull::new(ptr).expect("Box2D world allocation failed"),
            bodies: Vec::new(),
        }
    }

    /// An edge fixture with default restitution and filter (what pybox2d's
    /// `CreateEdgeFixture` and `shapes=edgeShape(...)` produce).
    fn add_edge(&mut self, body: Body, p1: (f32, f32), p2: (f32, f32), density: f32, friction: f32) {
        // SAFETY: `body` belongs to this live world (bodies are never destroyed early).
        unsafe { ovi_body_add_edge(body.0.as_ptr(), p1.0, p1.1, p2.0, p2.1, density, friction) }
    }

    fn add_polygon(&mut self, body: Body, verts: &[(f32, f32)], m: Material, f: Filter) {
        let xy: Vec<f32> = verts.iter().flat_map(|&(x, y)| [x, y]).collect();
        // SAFETY: `xy` holds verts.len() pairs and outlives the call; `body` is live.
        unsafe {
            ovi_body_add_polygon(
                body.0.as_ptr(),
                xy.as_ptr(),
                verts.len() as i32,
                m.density,
                m.friction,
                m.restitution,
                f.category,
                f.mask,
            )
        }
    }

    fn add_box(&mut self, body: Body, hw: f32, hh: f32, m: Material, f: Filter) {
        // SAFETY: `body` is a live body of this world.
        unsafe {
            ovi_body_add_box(
                body.0.as_ptr(),
                hw,
                hh,
                m.density,
                m.friction,
                m.restitution,
                f.category,
                f.mask,
            )
        }
    }

    fn create_revolute(&mut self, a: Body, b: Body, j: &Revolute) {
        // SAFETY: both bodies are live bodies of this world.
        unsafe {
            ovi_revolute_new(
                self.ptr.as_ptr(),
                a.0.as_ptr(),
                b.0.as_ptr(),
                j.local_anchor_a.0,
                j.local_anchor_a.1,
                j.local_anchor_b.0,
                j.local_anchor_b.1,
                j.reference_angle,
                j.enable_motor as i32,
                j.enable_limit as i32,
                j.max_motor_torque,
                j.motor_speed,
                j.lower_angle,
                j.upper_angle,
            )
        }
    }

    fn apply_force_to_center(&mut self, body: Body, force: (f32, f32), wake: bool) {
        // SAFETY: `body` is a live body of this world.
        unsafe { ovi_body_apply_force_to_center(body.0.as_ptr(), force.0, force.1, wake as i32) }
    }

    fn apply_linear_impulse(&mut self, body: Body, impulse: (f32, f32), point: (f32, f32), wake: bool) {
        // SAFETY: `body` is a live body of this world.
        unsafe {
            ovi_body_apply_linear_impulse(
                body.0.as_ptr(),
                impulse.0,
                impulse.1,
                point.0,
                point.1,
                wake as i32,
            )
        }
    }

    fn step(&mut self, dt: f32, velocity_iterations: i32, position_iterations: i32) {
        // SAFETY: live world; the contact listener only writes flags inside the world.
        unsafe { ovi_world_step(self.ptr.as_ptr(), dt, velocity_iterations, position_iterations) }
    }

    fn contacts(&self) -> ContactFlags {
        // SAFETY: live world.
        unsafe { ovi_world_contacts(self.ptr.as_ptr()) }
    }

    fn state(&self, body: Body) -> BodyState {
        let mut s = BodyState::default();
        // SAFETY: `body` is a live body of this world; `s` is a valid out pointer.
        unsafe { ovi_body_state(body.0.as_ptr(), &mut s) };
        s
    }
}

impl PhysicsWorld for World {
    fn create_body(&mut self, dynamic: bool, pos: (f32, f32), angle: f32, tag: isize) -> usize {
        // SAFETY: `self.ptr` is a live world; the world is not stepping (we hold &mut).
        let b = unsafe { ovi_body_new(self.ptr.as_ptr(), dynamic as i32, pos.0, pos.1, angle, tag) };
        self.bodies
            .push(Body(NonNull::new(b).expect("Box2D body allocation failed")));
        self.bodies.len() - 1
    }
    fn add_edge(&mut self, body: usize, p1: (f32, f32), p2: (f32, f32), density: f32, friction: f32) {
        World::add_edge(self, self.bodies[body], p1, p2, density, friction)
    }
    fn add_polygon(&mut self, body: usize, verts: &[(f32, f32)], m: Material, f: Filter) {
        World::add_polygon(self, self.bodies[body], verts, m, f)
    }
    fn add_box(&mut self, body: usize, hw: f32, hh: f32, m: Material, f: Filter) {
        World::add_box(self, self.bodies[body], hw, hh, m, f)
    }
    fn create_revolute(&mut self, a: usize, b: usize, j: &Revolute) {
        World::create_revolute(self, self.bodies[a], self.bodies[b], j)
    }
    fn apply_force_to_center(&mut self, body: usize, force: (f32, f32), wake: bool) {
        World::apply_force_to_center(self, self.bodies[body], force, wake)
    }
    fn apply_linear_impulse(&mut self, body: usize, impulse: (f32, f32), point: (f32, f32), wake: bool) {
        World::apply_linear_impulse(self, self.bodies[body], impulse, point, wake)
    }
    fn step(&mut self, dt: f32, velocity_iterations: i32, position_iterations: i32) {
        World::step(self, dt, velocity_iterations, position_iterations)
    }
    fn contacts(&self) -> ContactFlags {
        World::contacts(self)
    }
    fn state(&self, body: usize) -> BodyState {
        World::state(self, self.bodies[body])
    }
}

impl Drop for World {
    fn drop(&mut self) {
        // SAFETY: we own the world; it is freed exactly once.
        unsafe { ovi_world_free(self.ptr.as_ptr()) }
    }
}
