//! The dynamic AABB tree and the broad phase's move and pair buffers: follows Box2D
//! 2.3.1's `b2DynamicTree` and `b2BroadPhase` (zlib licence, Erin Catto).
//!
//! Exactness matters here through the proxy ids: a pair's order in the broad phase is
//! the order of `(min id, max id)`, contacts are created in that order and prepended to
//! the world's contact list, and the solver visits contacts in list order. So node
//! allocation is Box2D's: a free list threaded through a pool of 16 nodes that doubles
//! when empty, internal nodes taken from the same pool as leaves, and `InsertLeaf`'s
//! perimeter cost heuristic and `Balance`'s rotations performed exactly as in C++.

use super::math::{Aabb, Vec2, AABB_EXTENSION, AABB_MULTIPLIER};

const NULL: i32 = -1;

#[derive(Debug, Clone, Copy)]
struct Node {
    aabb: Aabb,
    /// The proxy's owner (a fixture proxy index), for leaves.
    user: usize,
    /// Parent, or the next free node while on the free list.
    parent: i32,
    child1: i32,
    child2: i32,
    height: i32,
}

impl Node {
    fn is_leaf(&self) -> bool {
        self.child1 == NULL
    }
}

const FREE: Node = Node {
    aabb: Aabb {
        lower: Vec2::ZERO,
        upper: Vec2::ZERO,
    },
    user: 0,
    parent: NULL,
    child1: NULL,
    child2: NULL,
    height: -1,
};

pub(crate) struct DynamicTree {
    root: i32,
    nodes: Vec<Node>,
    node_count: usize,
    free_list: i32,
}

impl DynamicTree {
    pub fn new() -> Self {
        let mut t = DynamicTree {
            root: NULL,
            nodes: Vec::new(),
            node_count: 0,
            free_list: 0,
        };
        t.grow(16);
        t
    }

    /// Extends the pool to `capacity`, chaining the new nodes into the free list.
    fn grow(&mut self, capacity: usize) {
        let start = self.nodes.len();
        self.nodes.resize(capacity, FREE);
        for i in start..capacity {
            self.nodes[i].parent = if i + 1 < capacity { i as i32 + 1 } else { NULL };
        }
        self.free_list = start as i32;
    }

    fn allocate_node(&mut self) -> i32 {
        if self.free_list == NULL {
            self.grow(self.nodes.len() * 2);
        }
        let id = self.free_list;
        let n = &mut self.nodes[id as usize];
        self.free_list = n.parent;
        n.parent = NULL;
        n.child1 = NULL;
        n.child2 = NULL;
        n.height = 0;
        n.user = 0;
        self.node_count += 1;
        id
    }

    fn free_node(&mut self, id: i32) {
        let n = &mut self.nodes[id as usize];
        n.parent = self.free_list;
        n.height = -1;
        self.free_list = id;
        self.node_count -= 1;
    }

    pub fn create_proxy(&mut self, aabb: &Aabb, user: usize) -> i32 {
        let id = self.allocate_node();
        let r = Vec2::new(AABB_EXTENSION, AABB_EXTENSION);
        let n = &mut self.nodes[id as usize];
        n.aabb.lower = aabb.lower - r;
        n.aabb.upper = aabb.upper + r;
        n.user = user;
        n.height = 0;
        self.insert_leaf(id);
        id
    }

    /// `b2DynamicTree::MoveProxy`: true when the fat AABB had to be re-inserted.
    pub fn move_proxy(&mut self, id: i32, aabb: &Aabb, displacement: Vec2) -> bool {
        if self.nodes[id as usize].aabb.contains(aabb) {
            return false;
        }
        self.remove_leaf(id);
        let mut b = *aabb;
        let r = Vec2::new(AABB_EXTENSION, AABB_EXTENSION);
        b.lower -= r;
        b.upper += r;
        let d = AABB_MULTIPLIER * displacement;
        if d.x < 0.0 {
            b.lower.x += d.x;
        } else {
            b.upper.x += d.x;
        }
        if d.y < 0.0 {
            b.lower.y += d.y;
        } else {
            b.upper.y += d.y;
        }
        self.nodes[id as usize].aabb = b;
        self.insert_leaf(id);
        true
    }

    pub fn fat_aabb(&self, id: i32) -> &Aabb {
        &self.nodes[id as usize].aabb
    }

    pub fn user(&self, id: i32) -> usize {
        self.nodes[id as usize].user
    }

    /// The cost of descending into `child` when inserting `leaf_aabb`.
    fn descend_cost(&self, child: i32, leaf_aabb: &Aabb, inheritance_cost: f32) -> f32 {
        let c = &self.nodes[child as usize];
        let aabb = Aabb::combine(leaf_aabb, &c.aabb);
        if c.is_leaf() {
            aabb.perimeter() + inheritance_cost
        } else {
            let old_area = c.aabb.perimeter();
            let new_area = aabb.perimeter();
            (new_area - old_area) + inheritance_cost
        }
    }

    fn insert_leaf(&mut self, leaf: i32) {
        if self.root == NULL {
            self.root = leaf;
            self.nodes[leaf as usize].parent = NULL;
            return;
        }
        let leaf_aabb = self.nodes[leaf as usize].aabb;
        let mut index = self.root;
        while !self.nodes[index as usize].is_leaf() {
            let n = self.nodes[index as usize];
            let area = n.aabb.perimeter();
            let combined_area = Aabb::combine(&n.aabb, &leaf_aabb).perimeter();
            let cost = 2.0 * combined_area;
            let inheritance_cost = 2.0 * (combined_area - area);
            let cost1 = self.descend_cost(n.child1, &leaf_aabb, inheritance_cost);
            let cost2 = self.descend_cost(n.child2, &leaf_aabb, inheritance_cost);
            if cost < cost1 && cost < cost2 {
                break;
            }
            index = if cost1 < cost2 { n.child1 } else { n.child2 };
        }
        let sibling = index;
        let old_parent = self.nodes[sibling as usize].parent;
        let new_parent = self.allocate_node();
        let sib = self.nodes[sibling as usize];
        {
            let np = &mut self.nodes[new_parent as usize];
            np.parent = old_parent;
            np.user = 0;
            np.aabb = Aabb::combine(&leaf_aabb, &sib.aabb);
            np.height = sib.height + 1;
            np.child1 = sibling;
            np.child2 = leaf;
        }
        if old_parent != NULL {
            let op = &mut self.nodes[old_parent as usize];
            if op.child1 == sibling {
                op.child1 = new_parent;
            } else {
                op.child2 = new_parent;
            }
        } else {
            self.root = new_parent;
        }
        self.nodes[sibling as usize].parent = new_parent;
        self.nodes[leaf as usize].parent = new_parent;
        let start = self.nodes[leaf as usize].parent;
        self.refit_upwards(start);
    }

    /// Walks from `index` to the root, balancing and refitting each ancestor.
    fn refit_upwards(&mut self, mut index: i32) {
        while index != NULL {
            index = self.balance(index);
            let n = self.nodes[index as usize];
            let (c1, c2) = (self.nodes[n.child1 as usize], self.nodes[n.child2 as usize]);
            let node = &mut self.nodes[index as usize];
            node.height = 1 + c1.height.max(c2.height);
            node.aabb = Aabb::combine(&c1.aabb, &c2.aabb);
            index = node.parent;
        }
    }

    fn remove_leaf(&mut self, leaf: i32) {
        if leaf == self.root {
            self.root = NULL;
            return;
        }
        let parent = self.nodes[leaf as usize].parent;
        let grand_parent = self.nodes[parent as usize].parent;
        let p = self.nodes[parent as usize];
        let sibling = if p.child1 == leaf { p.child2 } else { p.child1 };
        if grand_parent != NULL {
            let gp = &mut self.nodes[grand_parent as usize];
            if gp.child1 == parent {
                gp.child1 = sibling;
            } else {
                gp.child2 = sibling;
            }
            self.nodes[sibling as usize].parent = grand_parent;
            self.free_node(parent);
            self.refit_upwards(grand_parent);
        } else {
            self.root = sibling;
            self.nodes[sibling as usize].parent = NULL;
            self.free_node(parent);
        }
    }

    /// `b2DynamicTree::Balance`: one left or right rotation if `ia` is imbalanced.
    fn balance(&mut self, ia: i32) -> i32 {
        let a = self.nodes[ia as usize];
        if a.is_leaf() || a.height < 2 {
            return ia;
        }
        let (ib, ic) = (a.child1, a.child2);
        let balance = self.nodes[ic as usize].height - self.nodes[ib as usize].height;
        if balance > 1 {
            self.rotate(ia, ic, ib, false);
            return ic;
        }
        if balance < -1 {
            self.rotate(ia, ib, ic, true);
            return ib;
        }
        ia
    }

    /// Lifts `iup` (a child of `ia`) above `ia`; `iother` is `ia`'s other child.
    /// `up_is_child1` says whether `iup` was `ia.child1` (Box2D's `balance < -1` case).
    fn rotate(&mut self, ia: i32, iup: i32, iother: i32, up_is_child1: bool) {
        let up = self.nodes[iup as usize];
        let (i1, i2) = (up.child1, up.child2);
        let a_parent = self.nodes[ia as usize].parent;
        self.nodes[iup as usize].child1 = ia;
        self.nodes[iup as usize].parent = a_parent;
        self.nodes[ia as usize].parent = iup;
        if a_parent != NULL {
            let p = &mut self.nodes[a_parent as usize];
            if p.child1 == ia {
                p.child1 = iup;
            } else {
                p.child2 = iup;
            }
        } else {
            self.root = iup;
        }
        let (h1, h2) = (self.nodes[i1 as usize].height, self.nodes[i2 as usize].height);
        // The taller grandchild stays under `iup`, the other moves to `ia`.
        let (keep, give) = if h1 > h2 { (i1, i2) } else { (i2, i1) };
        self.nodes[iup as usize].child2 = keep;
        if up_is_child1 {
            self.nodes[ia as usize].child1 = give;
        } else {
            self.nodes[ia as usize].child2 = give;
        }
        self.nodes[give as usize].parent = ia;
        let other = self.nodes[iother as usize];
        let g = self.nodes[give as usize];
        let k = self.nodes[keep as usize];
        let a_aabb = Aabb::combine(&other.aabb, &g.aabb);
        let a_height = 1 + other.height.max(g.height);
        self.nodes[ia as usize].aabb = a_aabb;
        self.nodes[ia as usize].height = a_height;
        self.nodes[iup as usize].aabb = Aabb::combine(&a_aabb, &k.aabb);
        self.nodes[iup as usize].height = 1 + a_height.max(k.height);
    }

    /// Calls `f` with every leaf whose fat AABB overlaps `aabb` (Box2D's stack order).
    pub fn query(&self, aabb: &Aabb, mut f: impl FnMut(i32)) {
        let mut stack = vec![self.root];
        while let Some(id) = stack.pop() {
            if id == NULL {
                continue;
            }
            let n = &self.nodes[id as usize];
            if n.aabb.overlaps(aabb) {
                if n.is_leaf() {
                    f(id);
                } else {
                    stack.push(n.child1);
                    stack.push(n.child2);
                }
            }
        }
    }
}

/// `b2BroadPhase`: the tree plus the buffer of proxies moved since the last pair update.
pub(crate) struct BroadPhase {
    pub tree: DynamicTree,
    move_buffer: Vec<i32>,
    pairs: Vec<(i32, i32)>,
}

impl BroadPhase {
    pub fn new() -> Self {
        BroadPhase {
            tree: DynamicTree::new(),
            move_buffer: Vec::new(),
            pairs: Vec::new(),
        }
    }

    pub fn create_proxy(&mut self, aabb: &Aabb, user: usize) -> i32 {
        let id = self.tree.create_proxy(aabb, user);
        self.move_buffer.push(id);
        id
    }

    pub fn move_proxy(&mut self, id: i32, aabb: &Aabb, displacement: Vec2) {
        if self.tree.move_proxy(id, aabb, displacement) {
            self.move_buffer.push(id);
        }
    }

    pub fn test_overlap(&self, a: i32, b: i32) -> bool {
        self.tree.fat_aabb(a).overlaps(self.tree.fat_aabb(b))
    }

    /// `b2BroadPhase::UpdatePairs`: the new overlapping pairs as proxy owners, sorted by
    /// `(min id, max id)` with duplicates dropped, exactly Box2D's callback order.
    pub fn update_pairs(&mut self) -> Vec<(usize, usize)> {
        self.pairs.clear();
        for &query_id in &self.move_buffer {
            if query_id == NULL {
                continue;
            }
            let fat = *self.tree.fat_aabb(query_id);
            let pairs = &mut self.pairs;
            self.tree.query(&fat, |id| {
                if id != query_id {
                    pairs.push((id.min(query_id), id.max(query_id)));
                }
            });
        }
        self.move_buffer.clear();
        self.pairs.sort_unstable();
        self.pairs.dedup();
        self.pairs
            .iter()
            .map(|&(a, b)| (self.tree.user(a), self.tree.user(b)))
            .collect()
    }
}
