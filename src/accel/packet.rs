//! Packet kernels: `L::N` rays at once against boxes and triangles.
//!
//! A [`Packet`] holds one ray per lane. Traversal is depth-first over the flattened BVH with an
//! explicit fixed-size stack (one per batch, so no allocation per ray): a popped node's box is
//! tested against every active lane whose current nearest hit lies beyond the box's entry, and
//! the node is skipped when no lane is left. In a leaf each triangle is broadcast to all lanes
//! and Möller–Trumbore runs on all of them at once. Shadow packets retire a lane at its first
//! hit and stop when every lane is retired. One loop, `traverse`, serves every query: what
//! differs (box test, leaf test, child order, when to stop) is a `PacketQuery`.
//!
//! Numerics: a zero direction component is replaced by ±1e-30 before inverting, so the slab
//! test never computes 0 × ∞ (a ray starting on a slab plane counts as inside it); the exit
//! distance is scaled by 1 + 2γ₃ (pbrt's bound on the slab test's rounding) so the box test is
//! conservative; Möller–Trumbore's edge tests allow for their own rounding error (see
//! [`intersect`]), so rays cannot slip between triangles that share an edge.

use super::cutout::Cutouts;
use super::lanes::{LaneMask, Lanes, arr3};
use super::soa::TriGeom;
use super::{Accel, HitSoa, NO_HIT, Node, RaySoa, TriangleSoa};

/// 1 + 2γ₃ with γₙ = nε/(1 − nε), ε = 2⁻²⁴, rounded up: pbrt's bound on the slab test's
/// rounding, by which box exit distances are scaled.
pub(crate) const BOX_EXIT_SCALE: f32 = 1.000_000_4;

/// 1/d per lane, with zero (and tiny) components replaced by ±1e-30 first, so that slab tests
/// never compute 0 × ∞; the sign follows `d >= 0`, so −0 counts as positive.
#[inline(always)]
pub(crate) fn safe_inverse<L: Lanes>(d: [L; 3]) -> [L; 3] {
    let tiny = L::splat(1e-30);
    arr3(|k| {
        let c = d[k];
        let safe = c
            .abs()
            .lt(tiny)
            .select(c.ge(L::splat(0.0)).select(tiny, -tiny), c);
        L::splat(1.0) / safe
    })
}

/// Bit k: whether lane `first`'s direction is non-negative along axis k (the packets' child
/// order, tested as `(bits >> axis) & 1`: a `[bool; 3]` indexed by the axis made a bounds check
/// and a load per inner node).
#[inline(always)]
pub(crate) fn direction_signs<L: Lanes>(d: &[L; 3], first: u32) -> u32 {
    (0..3).fold(0, |bits, k| {
        bits | ((d[k].ge(L::splat(0.0)).bitmask() >> first) & 1) << k
    })
}

/// Rays in lanes: origin, direction, inverse direction, which lanes are real rays.
#[derive(Clone, Copy)]
pub struct Packet<L: Lanes> {
    pub o: [L; 3],
    pub d: [L; 3],
    pub inv_d: [L; 3],
    pub active: L::Mask,
    /// The first active lane's [`direction_signs`], which order a node's children.
    positive: u32,
}

impl<L: Lanes> Packet<L> {
    /// Lanes `start..start + N` of `rays`; lanes past `rays.len` and lanes with `t_max <= 0`
    /// are inactive.
    #[inline(always)]
    pub fn load(rays: &RaySoa, start: usize) -> Self {
        let o = arr3(|k| L::load(&rays.o[k][start..]));
        let d = arr3(|k| L::load(&rays.d[k][start..]));
        let t_max = L::load(&rays.t_max[start..]);
        Self::from_lanes(o, d, t_max, rays.len().saturating_sub(start).min(L::N))
    }

    /// A packet of `live` rays (the first lanes; the others are padding) from their lanes;
    /// lanes with `t_max <= 0` are inactive too.
    #[inline(always)]
    pub fn from_lanes(o: [L; 3], d: [L; 3], t_max: L, live: usize) -> Self {
        let inv_d = safe_inverse(d);
        let live = L::first_lanes(live);
        let active = live & t_max.gt(L::splat(0.0));
        let first = active.bitmask().trailing_zeros().min(L::N as u32 - 1);
        let positive = direction_signs(&d, first);
        Packet {
            o,
            d,
            inv_d,
            active,
            positive,
        }
    }
}

/// Möller–Trumbore of triangle `i` against the lanes of `mask`: the mask of lanes that hit it
/// at 0 < t < `t_limit`, and those distances.
///
/// The edge tests are conservative: in f32, u = (s·p)/det carries a rounding error of about
/// ε·|s|·|e2|/|det| (and v likewise with |e1|), which for a ray from far away can exceed the
/// true distance to an edge, so two triangles sharing an edge could both reject a ray that
/// passes between them (a crack: the seed room showed one at a wall corner). Each test
/// therefore accepts barycentrics down to −τ (and u + v up to 1 + τ) with
/// τ = 2 ε · max(|e1|, |e2|) · max|s| / |det|, twice the first-order size of that error: an
/// overlap of a few 1e-7 radians seen from the ray origin (more at grazing incidence, where
/// |det| is small and the error grows alike), far below a pixel. On the seed room, K = 0
/// leaves one crack pixel, K = 1 and 2 none with no primary hit beyond shared-edge ties, and
/// K = 4 and 8 let 2 and 6 silhouette pixels hit a cube the reference misses.
#[inline(always)]
pub fn intersect<L: Lanes>(
    p: &Packet<L>,
    tris: &TriangleSoa,
    i: usize,
    mask: L::Mask,
    t_limit: L,
) -> (L::Mask, L) {
    intersect_geom(p, &tris.geom[i], mask, t_limit)
}

/// [`intersect`] of the triangle record `g`.
#[inline(always)]
pub fn intersect_geom<L: Lanes>(
    p: &Packet<L>,
    g: &TriGeom,
    mask: L::Mask,
    t_limit: L,
) -> (L::Mask, L) {
    let e1 = arr3(|k| L::splat(g.e1[k]));
    let e2 = arr3(|k| L::splat(g.e2[k]));
    let v0 = arr3(|k| L::splat(g.v0[k]));
    let [dx, dy, dz] = p.d;
    // Fused multiply-adds: fewer instructions and one rounding less per term.
    let dot = |a: [L; 3], b: [L; 3]| a[0].mul_add(b[0], a[1].mul_add(b[1], a[2] * b[2]));
    // pvec = d × e2
    let px = dy.mul_sub(e2[2], dz * e2[1]);
    let py = dz.mul_sub(e2[0], dx * e2[2]);
    let pz = dx.mul_sub(e2[1], dy * e2[0]);
    let det = dot(e1, [px, py, pz]);
    let s = [p.o[0] - v0[0], p.o[1] - v0[1], p.o[2] - v0[2]];
    // qvec = s × e1
    let qx = s[1].mul_sub(e1[2], s[2] * e1[1]);
    let qy = s[2].mul_sub(e1[0], s[0] * e1[2]);
    let qz = s[0].mul_sub(e1[1], s[1] * e1[0]);
    // Division-free tests: u, v and t scaled by |det| (their signs flipped with det's), so the
    // division is paid only by lanes that hit; the tolerance scales alike, τ·|det| needing no
    // division either.
    let a = det.abs();
    let u = dot(s, [px, py, pz]).flip_signs(det);
    let v = dot(p.d, [qx, qy, qz]).flip_signs(det);
    let t_scaled = dot(e2, [qx, qy, qz]).flip_signs(det);
    let s_max = s[0].abs().max(s[1].abs()).max(s[2].abs());
    let tol = L::splat(g.edge_tol) * s_max;
    let zero = L::splat(0.0);
    // det = 0 makes `a` zero and `t_limit · a` zero or NaN: `t_scaled < t_limit · a` then fails.
    let hit = mask
        & u.ge(-tol)
        & v.ge(-tol)
        & (u + v).le(a + tol)
        & t_scaled.gt(zero)
        & t_scaled.lt(t_limit * a);
    let t = if hit.any() { t_scaled / a } else { zero };
    (hit, t)
}

/// A traversal stack. Fixed-size arrays serve trees up to [`ARRAY_STACK_DEPTH`] deep without
/// capacity checks; deeper trees (only from pathological input) use a `Vec`.
pub trait NodeStack {
    fn clear(&mut self);
    fn push(&mut self, node: u32);
    fn pop(&mut self) -> Option<u32>;
}

/// Deepest tree the fixed-size stack serves: traversal holds at most one entry per level.
pub const ARRAY_STACK_DEPTH: usize = 126;

/// Entries of the fixed-size stack: a power of two above `ARRAY_STACK_DEPTH + 1`, so that an
/// index masked with `ARRAY_STACK_LEN - 1` needs no bounds check (the mask changes nothing
/// while the tree is no deeper than `ARRAY_STACK_DEPTH`, which `ArrayStack`'s users check).
const ARRAY_STACK_LEN: usize = 128;
const _: () = assert!(ARRAY_STACK_LEN.is_power_of_two() && ARRAY_STACK_LEN > ARRAY_STACK_DEPTH + 1);

/// A fixed-size stack on the call stack.
pub struct ArrayStack {
    items: [u32; ARRAY_STACK_LEN],
    len: usize,
}

impl ArrayStack {
    #[inline(always)]
    pub fn new() -> Self {
        ArrayStack {
            items: [0; ARRAY_STACK_LEN],
            len: 0,
        }
    }
}

impl Default for ArrayStack {
    fn default() -> Self {
        Self::new()
    }
}

impl NodeStack for ArrayStack {
    #[inline(always)]
    fn clear(&mut self) {
        self.len = 0;
    }
    #[inline(always)]
    fn push(&mut self, node: u32) {
        self.items[self.len & (ARRAY_STACK_LEN - 1)] = node;
        self.len += 1;
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.items[self.len & (ARRAY_STACK_LEN - 1)])
    }
}

impl NodeStack for Vec<u32> {
    #[inline(always)]
    fn clear(&mut self) {
        Vec::clear(self);
    }
    #[inline(always)]
    fn push(&mut self, node: u32) {
        Vec::push(self, node);
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<u32> {
        Vec::pop(self)
    }
}

/// The lanes of `active` whose ray enters `node`'s box before `t_far` (a mask: the entry
/// distance itself is not needed, and returning it cost a select and a compare per visit).
#[inline(always)]
fn box_hit<L: Lanes>(p: &Packet<L>, node: &Node, t_far: L, active: L::Mask) -> L::Mask {
    let mut t_min = L::splat(0.0);
    let mut t_max = t_far;
    for k in 0..3 {
        let t0 = (L::splat(node.min[k]) - p.o[k]) * p.inv_d[k];
        let t1 = (L::splat(node.max[k]) - p.o[k]) * p.inv_d[k];
        t_min = t_min.max(t0.min(t1));
        t_max = t_max.min(t0.max(t1));
    }
    active & t_min.le(t_max * L::splat(BOX_EXIT_SCALE))
}

/// What a depth-first packet traversal asks at each node: the closest-hit and occlusion
/// queries here and the common-origin occlusion query of `from_point` share [`traverse`].
pub(crate) trait PacketQuery<L: Lanes> {
    /// Lanes still looking for a hit.
    fn live(&self) -> L::Mask;
    /// The lanes of `live` whose ray enters `node`'s box (node `ni` of the tree) within their
    /// current range.
    fn enter(&self, ni: u32, node: &Node, live: L::Mask) -> L::Mask;
    /// Tests triangles `first..first + count` against the lanes of `mask`.
    fn leaf(&mut self, first: usize, count: usize, mask: L::Mask);
    /// Whether a node's first child is visited first when the children split along `axis`.
    fn first_child_first(&self, axis: u8) -> bool;
    /// Whether the query is answered for every lane (the traversal stops).
    fn done(&self) -> bool;
}

/// Depth first over the flattened tree from node `root` (0, or a subtree's root; a sweep of
/// every triangle when there is no tree): a popped node's box is tested against the live
/// lanes (unless it equals its parent's) and skipped when none enters it.
#[inline(always)]
pub(crate) fn traverse<L: Lanes, Q: PacketQuery<L>, S: NodeStack>(
    accel: &Accel,
    root: u32,
    q: &mut Q,
    stack: &mut S,
) {
    if accel.nodes.is_empty() {
        let live = q.live();
        q.leaf(0, accel.tris.len(), live);
        return;
    }
    stack.clear();
    // The node to visit next: an entered inner node's nearer child goes straight here and only
    // the farther one onto the stack (the order of a push of both and a pop, without the
    // pop).
    // A subtree's root that shares its parent's box goes untested, which only culls less.
    let mut ni = root;
    loop {
        let node = &accel.nodes[ni as usize];
        let live = q.live();
        let mask = if node.same_box_as_parent {
            live
        } else {
            q.enter(ni, node, live)
        };
        #[cfg(feature = "lane-stats")]
        super::lane_stats::visit(mask.bitmask().count_ones(), L::N);
        if mask.any() {
            if node.count > 0 {
                q.leaf(node.first as usize, node.count as usize, mask);
                if q.done() {
                    break;
                }
            } else {
                let (near, far) = if q.first_child_first(node.axis) {
                    (node.first, node.first + 1)
                } else {
                    (node.first + 1, node.first)
                };
                stack.push(far);
                ni = near;
                continue;
            }
        }
        match stack.pop() {
            Some(next) => ni = next,
            None => break,
        }
    }
}

/// Nearest hits of one packet: `t_best` and `id_best` (leaf-order triangle ids as lane bits)
/// are updated where a lane finds a closer triangle. Children are visited in the order the
/// first active lane's direction gives along the axis that separates them.
struct Closest<'a, L: Lanes, const CUT: bool> {
    p: &'a Packet<L>,
    tris: &'a TriangleSoa,
    /// With `CUT`: the accel's cut-out triangles, whose candidate hits are alpha-tested.
    cut: Option<&'a Cutouts>,
    t_best: L,
    id_best: L,
}

impl<L: Lanes, const CUT: bool> PacketQuery<L> for Closest<'_, L, CUT> {
    #[inline(always)]
    fn live(&self) -> L::Mask {
        self.p.active
    }
    #[inline(always)]
    fn enter(&self, _ni: u32, node: &Node, live: L::Mask) -> L::Mask {
        box_hit(self.p, node, self.t_best, live)
    }
    #[inline(always)]
    fn leaf(&mut self, first: usize, count: usize, mask: L::Mask) {
        // The leaf's records sliced once: one bounds check per leaf, not per triangle.
        for (i, g) in (first..).zip(&self.tris.geom[first..first + count]) {
            let (mut hit, t) = intersect_geom(self.p, g, mask, self.t_best);
            if hit.any() {
                if CUT && let Some(cut) = self.cut {
                    hit = cut.keep(self.tris, i, hit, self.p.o, self.p.d);
                    if hit.none() {
                        continue;
                    }
                }
                self.t_best = hit.select(t, self.t_best);
                self.id_best = hit.select(L::splat_bits(i as u32), self.id_best);
            }
        }
    }
    #[inline(always)]
    fn first_child_first(&self, axis: u8) -> bool {
        (self.p.positive >> axis) & 1 != 0
    }
    #[inline(always)]
    fn done(&self) -> bool {
        false
    }
}

/// Which lanes of a packet are blocked strictly between 0 and `t_max`: a lane retires at its
/// first hit, the packet when every lane has.
struct Occluded<'a, L: Lanes, const CUT: bool> {
    p: &'a Packet<L>,
    tris: &'a TriangleSoa,
    cut: Option<&'a Cutouts>,
    t_max: L,
    remaining: L::Mask,
    blocked: L::Mask,
}

impl<L: Lanes, const CUT: bool> PacketQuery<L> for Occluded<'_, L, CUT> {
    #[inline(always)]
    fn live(&self) -> L::Mask {
        self.remaining
    }
    #[inline(always)]
    fn enter(&self, _ni: u32, node: &Node, live: L::Mask) -> L::Mask {
        box_hit(self.p, node, self.t_max, live)
    }
    #[inline(always)]
    fn leaf(&mut self, first: usize, count: usize, mask: L::Mask) {
        let mut mask = mask;
        for (i, g) in (first..).zip(&self.tris.geom[first..first + count]) {
            let (mut hit, _) = intersect_geom(self.p, g, mask, self.t_max);
            if hit.any() {
                if CUT && let Some(cut) = self.cut {
                    hit = cut.keep(self.tris, i, hit, self.p.o, self.p.d);
                    if hit.none() {
                        continue;
                    }
                }
                self.blocked = self.blocked | hit;
                self.remaining = self.remaining & !hit;
                mask = mask & !hit;
                if mask.none() {
                    break;
                }
            }
        }
    }
    #[inline(always)]
    fn first_child_first(&self, axis: u8) -> bool {
        (self.p.positive >> axis) & 1 != 0
    }
    #[inline(always)]
    fn done(&self) -> bool {
        self.remaining.none()
    }
}

/// One packet's nearest hits through the whole tree, from its lanes' `t_max`: the distances
/// and the leaf-order triangle ids as lane bits ([`NO_HIT`] where none), as
/// [`trace_closest`] gives them for the same packet. No cut-outs.
#[inline(always)]
pub(crate) fn closest_packet<L: Lanes>(
    accel: &Accel,
    p: &Packet<L>,
    t_max: L,
    stack: &mut ArrayStack,
) -> (L, L) {
    let mut q = Closest::<L, false> {
        p,
        tris: &accel.tris,
        cut: None,
        t_best: t_max,
        id_best: L::splat_bits(NO_HIT),
    };
    traverse(accel, 0, &mut q, stack);
    (q.t_best, q.id_best)
}

/// Nearest hit of every ray of `rays` (padded to a multiple of `L::N`) into `hits`.
#[inline(never)]
pub fn trace_closest<L: Lanes>(accel: &Accel, rays: &RaySoa, hits: &mut HitSoa) {
    let n = rays.padded_len();
    assert!(
        n.is_multiple_of(L::N),
        "ray batch not padded to the packet width"
    );
    hits.ensure(n);
    match (accel.depth > ARRAY_STACK_DEPTH, accel.cutouts.is_some()) {
        (true, cut) => {
            let mut stack = Vec::with_capacity(accel.depth + 2);
            if cut {
                closest_batch::<L, _, true>(accel, rays, hits, &mut stack);
            } else {
                closest_batch::<L, _, false>(accel, rays, hits, &mut stack);
            }
        }
        (false, true) => closest_batch::<L, _, true>(accel, rays, hits, &mut ArrayStack::new()),
        (false, false) => closest_batch::<L, _, false>(accel, rays, hits, &mut ArrayStack::new()),
    }
}

/// For every ray of `rays` (padded to a multiple of `L::N`), whether something blocks it
/// before its `t_max`: written to `blocked` as 0 or 1.
#[inline(never)]
pub fn trace_occluded<L: Lanes>(accel: &Accel, rays: &RaySoa, blocked: &mut Vec<u8>) {
    let n = rays.padded_len();
    assert!(
        n.is_multiple_of(L::N),
        "ray batch not padded to the packet width"
    );
    if blocked.len() < n {
        blocked.resize(n, 0);
    }
    match (accel.depth > ARRAY_STACK_DEPTH, accel.cutouts.is_some()) {
        (true, cut) => {
            let mut stack = Vec::with_capacity(accel.depth + 2);
            if cut {
                occluded_batch::<L, _, true>(accel, rays, blocked, &mut stack);
            } else {
                occluded_batch::<L, _, false>(accel, rays, blocked, &mut stack);
            }
        }
        (false, true) => occluded_batch::<L, _, true>(accel, rays, blocked, &mut ArrayStack::new()),
        (false, false) => {
            occluded_batch::<L, _, false>(accel, rays, blocked, &mut ArrayStack::new())
        }
    }
}

/// A batch's rays as blocks of one packet, cut to its packets (one bounds check each, which
/// a loop over `0..count()` drops: `Lanes::blocks`). Serves the packet loops here and the
/// common-origin one of `from_point`.
pub(crate) struct PacketBlocks<'a, L: Lanes> {
    pub(crate) o: [&'a [L::Block]; 3],
    pub(crate) d: [&'a [L::Block]; 3],
    pub(crate) t_max: &'a [L::Block],
    len: usize,
    pub(crate) padded: usize,
}

impl<'a, L: Lanes> PacketBlocks<'a, L> {
    #[inline(always)]
    pub(crate) fn new(rays: &'a RaySoa) -> Self {
        let len = rays.len();
        let padded = len.next_multiple_of(L::N);
        PacketBlocks {
            o: arr3(|k| L::blocks(&rays.o[k][..padded])),
            d: arr3(|k| L::blocks(&rays.d[k][..padded])),
            t_max: L::blocks(&rays.t_max[..padded]),
            len,
            padded,
        }
    }

    #[inline(always)]
    pub(crate) fn count(&self) -> usize {
        self.padded / L::N
    }

    /// Rays in packet `c` (its first lanes; the rest are padding).
    #[inline(always)]
    pub(crate) fn live(&self, c: usize) -> usize {
        (self.len - c * L::N).min(L::N)
    }

    /// Packet `c` and its lanes' `t_max`.
    #[inline(always)]
    fn packet(&self, c: usize) -> (Packet<L>, L) {
        let t_max = L::load_block(&self.t_max[c]);
        let p = Packet::from_lanes(
            arr3(|k| L::load_block(&self.o[k][c])),
            arr3(|k| L::load_block(&self.d[k][c])),
            t_max,
            self.live(c),
        );
        (p, t_max)
    }
}

#[inline(always)]
fn closest_batch<L: Lanes, S: NodeStack, const CUT: bool>(
    accel: &Accel,
    rays: &RaySoa,
    hits: &mut HitSoa,
    stack: &mut S,
) {
    let packets = PacketBlocks::<L>::new(rays);
    let t_out = L::blocks_mut(&mut hits.t[..packets.padded]);
    let tri_out = hits.tri[..packets.padded].chunks_exact_mut(L::N);
    for ((c, t_out), tri_out) in (0..packets.count()).zip(t_out).zip(tri_out) {
        let (p, t_max) = packets.packet(c);
        let mut q = Closest::<L, CUT> {
            p: &p,
            tris: &accel.tris,
            cut: accel.cutouts.as_deref(),
            t_best: t_max,
            id_best: L::splat_bits(NO_HIT),
        };
        traverse(accel, 0, &mut q, stack);
        q.t_best.store_block(t_out);
        q.id_best.store_bits(tri_out);
    }
}

#[inline(always)]
fn occluded_batch<L: Lanes, S: NodeStack, const CUT: bool>(
    accel: &Accel,
    rays: &RaySoa,
    blocked: &mut [u8],
    stack: &mut S,
) {
    let packets = PacketBlocks::<L>::new(rays);
    let out = blocked[..packets.padded].chunks_exact_mut(L::N);
    for (c, out) in (0..packets.count()).zip(out) {
        let (p, t_max) = packets.packet(c);
        let mut q = Occluded::<L, CUT> {
            p: &p,
            tris: &accel.tris,
            cut: accel.cutouts.as_deref(),
            t_max,
            remaining: p.active,
            blocked: L::splat(0.0).gt(L::splat(1.0)), // all false
        };
        traverse(accel, 0, &mut q, stack);
        let bits = q.blocked.bitmask();
        for (lane, b) in out.iter_mut().enumerate() {
            *b = ((bits >> lane) & 1) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::TriangleSoa;
    use glam::Vec3;
    use wide::f32x8;

    /// A degenerate tree deeper than the fixed-size stack: a chain in which every inner node
    /// has one leaf child. Traversal must then take the `Vec` stack, and agree with a flat sweep.
    #[test]
    fn deep_tree_uses_the_vec_stack_and_agrees_with_a_flat_sweep() {
        let depth = ARRAY_STACK_DEPTH + 40;
        // Triangle k: a small triangle at z = -k, offset so rays see several of them.
        let triangles: Vec<[Vec3; 3]> = (0..depth)
            .map(|k| {
                let z = -(k as f32) - 1.0;
                let x = (k % 7) as f32 * 0.1;
                [
                    Vec3::new(x - 3.0, -1.0, z),
                    Vec3::new(x + 3.0, -1.0, z),
                    Vec3::new(x, 3.0, z),
                ]
            })
            .collect();
        let order: Vec<u32> = (0..depth as u32).collect();
        let tris = TriangleSoa::gather(&triangles, &vec![0; depth], &order);
        let whole = Node {
            min: [-4.0, -2.0, -(depth as f32) - 2.0],
            first: 0,
            max: [4.0, 4.0, 0.0],
            count: 0,
            axis: 2,
            same_box_as_parent: false,
        };
        let mut nodes = vec![whole];
        // Inner node i sits at index 2i - 1 (i >= 1) or 0; its children follow at the end.
        let mut inner = 0usize;
        for k in 0..depth {
            let first = nodes.len() as u32;
            nodes[inner].first = first;
            nodes.push(Node {
                min: [-4.0, -2.0, -(k as f32) - 1.5],
                first: k as u32,
                max: [4.0, 4.0, -(k as f32) - 0.5],
                count: 1,
                axis: 0,
                same_box_as_parent: false,
            });
            nodes.push(Node { count: 0, ..whole });
            inner = first as usize + 1;
        }
        // The last inner node holds one more copy of the last triangle's leaf.
        nodes[inner] = Node {
            count: 1,
            first: depth as u32 - 1,
            ..whole
        };
        let deep = Accel {
            tris: tris.clone(),
            nodes,
            depth: depth + 1,
            cutouts: None,
            rest_root: None,
            from_point: None,
        };
        let flat = Accel {
            tris,
            nodes: Vec::new(),
            depth: 0,
            cutouts: None,
            rest_root: None,
            from_point: None,
        };
        assert!(deep.depth > ARRAY_STACK_DEPTH);
        let mut rays = RaySoa::default();
        rays.reset(64, 8);
        {
            let mut s = rays.slices();
            for i in 0..64 {
                let x = (i as f32 / 64.0) * 1.6 - 0.8;
                s.set(
                    i,
                    Vec3::new(x, 0.0, 1.0),
                    Vec3::new(0.001 * i as f32, 0.0, -1.0).normalize(),
                    f32::INFINITY,
                );
            }
        }
        rays.finish(64, 8);
        let (mut a, mut b) = (HitSoa::default(), HitSoa::default());
        trace_closest::<f32x8>(&deep, &rays, &mut a);
        trace_closest::<f32x8>(&flat, &rays, &mut b);
        assert_eq!(&a.tri[..64], &b.tri[..64]);
        assert!(a.tri[..64].iter().all(|&t| t != NO_HIT));
        let (mut oa, mut ob) = (Vec::new(), Vec::new());
        trace_occluded::<f32x8>(&deep, &rays, &mut oa);
        trace_occluded::<f32x8>(&flat, &rays, &mut ob);
        assert_eq!(&oa[..64], &ob[..64]);
        let from = Vec3::new(0.0, 0.0, 1.0);
        let t_min = vec![0.0; rays.padded_len()];
        let (mut fa, mut fb) = (Vec::new(), Vec::new());
        crate::accel::from_point::trace_occluded_from::<f32x8>(&deep, from, &rays, &t_min, &mut fa);
        crate::accel::from_point::trace_occluded_from::<f32x8>(&flat, from, &rays, &t_min, &mut fb);
        assert_eq!(&fa[..64], &fb[..64]);
        assert!(fa[..64].iter().all(|&b| b == 1));
    }
}
