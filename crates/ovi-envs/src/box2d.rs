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

/// The flags Gymnasium's `ContactDetector` keeps, as the C++ listener updates them.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ContactFlags {
    pub game_over: u8,
    pub legs: [u8; 2],
}

/// A body's position, angle, velocities and awake flag, as Box2D stores them (`f32`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct BodyState {
    pub x: f32,
    pub y: f32,
    pub angle: f32,
    pub vx: f32,
    pub vy: f32,
    pub omega: f32,
    pub awake: u8,
}

/// Body tags understood by the contact listener (`OVI_TAG_*` in the C++ file).
pub(crate) const TAG_MOON: isize = 1;
pub(crate) const TAG_LANDER: isize = 2;
pub(crate) const TAG_LEG0: isize = 3;
pub(crate) const TAG_LEG1: isize = 4;

/// Fixture collision filter: `categoryBits` and `maskBits`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Filter {
    pub category: u16,
    pub mask: u16,
}

/// Material of a fixture.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Material {
    pub density: f32,
    pub friction: f32,
    pub restitution: f32,
}

/// A revolute joint definition (Box2D's `b2RevoluteJointDef` fields LunarLander sets).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Revolute {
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
pub(crate) struct Body(NonNull<RawBody>);

// SAFETY: a Body is only dereferenced inside its World's methods, which need that World
// borrowed; sending the handle without the world gives no access to anything.
unsafe impl Send for Body {}

/// An owned Box2D world with Gymnasium's contact listener attached.
pub(crate) struct World {
    ptr: NonNull<RawWorld>,
}

// SAFETY: the world and its bodies are reachable only through this owner (Body handles
// are only usable via `&World`/`&mut World`), so moving it to another thread moves all
// of it. Box2D 2.3 keeps no thread-local state; its only mutable globals are profiling
// counters (b2_gjkCalls, b2_toiCalls, ...) that the simulation never reads.
unsafe impl Send for World {}

impl World {
    pub fn new(gx: f32, gy: f32) -> Self {
        // SAFETY: plain constructor; `new` in C++ aborts rather than returning null.
        let ptr = unsafe { ovi_world_new(gx, gy) };
        World {
            ptr: NonNull::new(ptr).expect("Box2D world allocation failed"),
        }
    }

    pub fn create_body(&mut self, dynamic: bool, pos: (f32, f32), angle: f32, tag: isize) -> Body {
        // SAFETY: `self.ptr` is a live world; the world is not stepping (we hold &mut).
        let b = unsafe { ovi_body_new(self.ptr.as_ptr(), dynamic as i32, pos.0, pos.1, angle, tag) };
        Body(NonNull::new(b).expect("Box2D body allocation failed"))
    }

    /// An edge fixture with default restitution and filter (what pybox2d's
    /// `CreateEdgeFixture` and `shapes=edgeShape(...)` produce).
    pub fn add_edge(&mut self, body: Body, p1: (f32, f32), p2: (f32, f32), density: f32, friction: f32) {
        // SAFETY: `body` belongs to this live world (bodies are never destroyed early).
        unsafe { ovi_body_add_edge(body.0.as_ptr(), p1.0, p1.1, p2.0, p2.1, density, friction) }
    }

    pub fn add_polygon(&mut self, body: Body, verts: &[(f32, f32)], m: Material, f: Filter) {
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

    pub fn add_box(&mut self, body: Body, hw: f32, hh: f32, m: Material, f: Filter) {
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

    pub fn create_revolute(&mut self, a: Body, b: Body, j: &Revolute) {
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

    pub fn apply_force_to_center(&mut self, body: Body, force: (f32, f32), wake: bool) {
        // SAFETY: `body` is a live body of this world.
        unsafe { ovi_body_apply_force_to_center(body.0.as_ptr(), force.0, force.1, wake as i32) }
    }

    pub fn apply_linear_impulse(&mut self, body: Body, impulse: (f32, f32), point: (f32, f32), wake: bool) {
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

    pub fn step(&mut self, dt: f32, velocity_iterations: i32, position_iterations: i32) {
        // SAFETY: live world; the contact listener only writes flags inside the world.
        unsafe { ovi_world_step(self.ptr.as_ptr(), dt, velocity_iterations, position_iterations) }
    }

    pub fn contacts(&self) -> ContactFlags {
        // SAFETY: live world.
        unsafe { ovi_world_contacts(self.ptr.as_ptr()) }
    }

    pub fn state(&self, body: Body) -> BodyState {
        let mut s = BodyState::default();
        // SAFETY: `body` is a live body of this world; `s` is a valid out pointer.
        unsafe { ovi_body_state(body.0.as_ptr(), &mut s) };
        s
    }
}

impl Drop for World {
    fn drop(&mut self) {
        // SAFETY: we own the world; it is freed exactly once.
        unsafe { ovi_world_free(self.ptr.as_ptr()) }
    }
}
