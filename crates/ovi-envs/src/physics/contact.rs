//! Contacts and the contact manager: follows Box2D 2.3.1's `b2Contact` (`Update`),
//! `b2EdgeAndPolygonContact` and `b2ContactManager` (`AddPair`, `Collide`, `Destroy`)
//! (zlib licence, Erin Catto), with Gymnasium's `ContactDetector` as the listener.
//!
//! New contacts are prepended to the world's list and to both bodies' edge lists;
//! `Collide` walks the world list head first. A contact's fixture A is always the edge
//! (Box2D registers edge–polygon with the edge first), whatever order the broad phase
//! reported the pair in. Warm starting matches new manifold points to old ones by
//! contact id.

use super::body::Filter;
use super::collide::{collide_edge_and_polygon, Manifold};
use super::shapes::Shape;
use super::world::World;

/// A fixture: `(body index, fixture index within the body)`.
pub(crate) type FixtureRef = (usize, usize);

pub(crate) struct Contact {
    /// The edge fixture.
    pub a: FixtureRef,
    /// The polygon fixture.
    pub b: FixtureRef,
    pub manifold: Manifold,
    pub touching: bool,
    pub enabled: bool,
    pub island: bool,
    pub filter: bool,
    pub toi_flag: bool,
    pub toi_count: i32,
    pub toi: f32,
    pub friction: f32,
    pub restitution: f32,
}

/// The flags Gymnasium's `ContactDetector` keeps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactFlags {
    pub game_over: bool,
    pub legs: [bool; 2],
}

/// Body tags the listener understands (`physics::TAG_*`).
pub(crate) const TAG_LANDER: isize = 2;
pub(crate) const TAG_LEG0: isize = 3;
pub(crate) const TAG_LEG1: isize = 4;

impl ContactFlags {
    fn begin(&mut self, ta: isize, tb: isize) {
        if ta == TAG_LANDER || tb == TAG_LANDER {
            self.game_over = true;
        }
        self.set_legs(ta, tb, true);
    }

    fn end(&mut self, ta: isize, tb: isize) {
        self.set_legs(ta, tb, false);
    }

    fn set_legs(&mut self, ta: isize, tb: isize, v: bool) {
        if ta == TAG_LEG0 || tb == TAG_LEG0 {
            self.legs[0] = v;
        }
        if ta == TAG_LEG1 || tb == TAG_LEG1 {
            self.legs[1] = v;
        }
    }
}

/// `b2ContactFilter::ShouldCollide` with group index 0.
fn filters_collide(a: Filter, b: Filter) -> bool {
    (a.mask & b.category) != 0 && (a.category & b.mask) != 0
}

impl World {
    pub(crate) fn contact(&self, id: usize) -> &Contact {
        self.contacts[id].as_ref().expect("live contact")
    }

    pub(crate) fn contact_mut(&mut self, id: usize) -> &mut Contact {
        self.contacts[id].as_mut().expect("live contact")
    }

    /// `b2Contact::Update`: new manifold, warm-start impulses, wake, begin/end events.
    pub(crate) fn update_contact(&mut self, id: usize) {
        let c = self.contact(id);
        let (ba, fa) = c.a;
        let (bb, fb) = c.b;
        let old = c.manifold;
        let was_touching = c.touching;
        let (body_a, body_b) = (&self.bodies[ba], &self.bodies[bb]);
        let mut manifold = match (&body_a.fixtures[fa].shape, &body_b.fixtures[fb].shape) {
            (Shape::Edge(e), Shape::Polygon(p)) => collide_edge_and_polygon(e, &body_a.xf, p, &body_b.xf),
            _ => unreachable!("only edge-polygon contacts are created"),
        };
        let touching = manifold.point_count > 0;
        for mp2 in manifold.points.iter_mut().take(manifold.point_count) {
            mp2.normal_impulse = 0.0;
            mp2.tangent_impulse = 0.0;
            if let Some(mp1) = old.points[..old.point_count].iter().find(|p| p.id == mp2.id) {
                mp2.normal_impulse = mp1.normal_impulse;
                mp2.tangent_impulse = mp1.tangent_impulse;
            }
        }
        if touching != was_touching {
            self.bodies[ba].set_awake(true);
            self.bodies[bb].set_awake(true);
        }
        let (ta, tb) = (self.bodies[ba].tag, self.bodies[bb].tag);
        let c = self.contact_mut(id);
        c.enabled = true;
        c.manifold = manifold;
        c.touching = touching;
        if !was_touching && touching {
            self.flags.begin(ta, tb);
        }
        if was_touching && !touching {
            self.flags.end(ta, tb);
        }
    }

    /// `b2ContactManager::Destroy`.
    fn destroy_contact(&mut self, id: usize) {
        let c = self.contacts[id].take().expect("live contact");
        if c.touching {
            self.flags.end(self.bodies[c.a.0].tag, self.bodies[c.b.0].tag);
        }
        self.contact_list.retain(|&x| x != id);
        for body in [c.a.0, c.b.0] {
            self.bodies[body].contact_edges.retain(|&(x, _)| x != id);
        }
        self.free_contacts.push(id);
    }

    /// `b2ContactManager::Collide`: updates every contact whose proxies still overlap.
    pub(crate) fn collide(&mut self) {
        let ids = self.contact_list.clone();
        for id in ids {
            let c = self.contact(id);
            let (ba, fa) = c.a;
            let (bb, fb) = c.b;
            if c.filter {
                let (a, b) = (&self.bodies[ba], &self.bodies[bb]);
                let ok = b.should_collide(a.dynamic, ba)
                    && filters_collide(a.fixtures[fa].filter, b.fixtures[fb].filter);
                if !ok {
                    self.destroy_contact(id);
                    continue;
                }
                self.contact_mut(id).filter = false;
            }
            let (a, b) = (&self.bodies[ba], &self.bodies[bb]);
            let active_a = a.awake && a.dynamic;
            let active_b = b.awake && b.dynamic;
            if !active_a && !active_b {
                continue;
            }
            let (pa, pb) = (a.fixtures[fa].proxy_id, b.fixtures[fb].proxy_id);
            if !self.broad_phase.test_overlap(pa, pb) {
                self.destroy_contact(id);
                continue;
            }
            self.update_contact(id);
        }
    }

    /// `b2ContactManager::FindNewContacts`.
    pub(crate) fn find_new_contacts(&mut self) {
        for (ua, ub) in self.broad_phase.update_pairs() {
            let (fa, fb) = (self.proxies[ua], self.proxies[ub]);
            self.add_pair(fa, fb);
        }
    }

    /// `b2ContactManager::AddPair`.
    fn add_pair(&mut self, fixture_a: FixtureRef, fixture_b: FixtureRef) {
        let (ba, bb) = (fixture_a.0, fixture_b.0);
        if ba == bb {
            return;
        }
        let exists = self.bodies[bb].contact_edges.iter().any(|&(cid, other)| {
            let c = self.contact(cid);
            other == ba && ((c.a == fixture_a && c.b == fixture_b) || (c.a == fixture_b && c.b == fixture_a))
        });
        if exists {
            return;
        }
        let (a, b) = (&self.bodies[ba], &self.bodies[bb]);
        if !b.should_collide(a.dynamic, ba) {
            return;
        }
        let (fxa, fxb) = (&a.fixtures[fixture_a.1], &b.fixtures[fixture_b.1]);
        if !filters_collide(fxa.filter, fxb.filter) {
            return;
        }
        // b2Contact::Create: the edge–polygon contact takes the edge as fixture A.
        let (ea, pb) = match (&fxa.shape, &fxb.shape) {
            (Shape::Edge(_), Shape::Polygon(_)) => (fixture_a, fixture_b),
            (Shape::Polygon(_), Shape::Edge(_)) => (fixture_b, fixture_a),
            // Polygon–polygon and edge–edge contacts are not part of this subset.
            _ => return,
        };
        let fe = &self.bodies[ea.0].fixtures[ea.1];
        let fp = &self.bodies[pb.0].fixtures[pb.1];
        let contact = Contact {
            a: ea,
            b: pb,
            manifold: Manifold::default(),
            touching: false,
            enabled: true,
            island: false,
            filter: false,
            toi_flag: false,
            toi_count: 0,
            toi: 0.0,
            friction: (fe.friction * fp.friction).sqrt(),
            restitution: if fe.restitution > fp.restitution {
                fe.restitution
            } else {
                fp.restitution
            },
        };
        let id = match self.free_contacts.pop() {
            Some(id) => {
                self.contacts[id] = Some(contact);
                id
            }
            None => {
                self.contacts.push(Some(contact));
                self.contacts.len() - 1
            }
        };
        self.contact_list.insert(0, id);
        self.bodies[ea.0].contact_edges.insert(0, (id, pb.0));
        self.bodies[pb.0].contact_edges.insert(0, (id, ea.0));
        self.bodies[ea.0].set_awake(true);
        self.bodies[pb.0].set_awake(true);
    }
}
