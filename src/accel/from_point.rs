//! Occlusion packets that share one origin: shadow rays traced from the light.
//!
//! A shadow ray is a segment between a surface point and a point light; which end it starts
//! from does not change whether something blocks it. Starting every ray of a packet at the
//! light makes the origin a scalar, so in the box test `plane − origin` is one scalar per
//! plane, and in Möller–Trumbore `s = o − v0`, `q = s × e1` and `e2 · q` are per-triangle
//! scalars: about 40 % fewer vector operations than [`super::packet::intersect`], with the same
//! inclusive, rounding-tolerant edge tests. Each lane tests t in (`t_min`, `t_max`): the
//! renderer passes the segment from the light, shortened at the light end by the offset rule.

use glam::Vec3;

use super::lanes::{Lanes, answer_bits, arr3};
use super::packet::{
    ARRAY_STACK_DEPTH, ArrayStack, BOX_EXIT_SCALE, NodeStack, PacketBlocks, PacketQuery,
    safe_inverse, traverse,
};
use super::soa::TriGeom;
use super::{Accel, Node, RaySoa};

/// Rays from one point: per-lane direction and inverse, the active lanes.
struct FromPoint<L: Lanes> {
    o: Vec3,
    d: [L; 3],
    inv_d: [L; 3],
    active: L,
    /// Bit k: whether the first active lane's direction is non-negative along axis k.
    positive: u32,
}

#[inline(always)]
fn box_hit<L: Lanes>(p: &FromPoint<L>, node: &Node, t_min0: L, t_far: L, active: L) -> L {
    let mut t_min = t_min0;
    let mut t_max = t_far;
    for k in 0..3 {
        let t0 = L::splat(node.min[k] - p.o[k]) * p.inv_d[k];
        let t1 = L::splat(node.max[k] - p.o[k]) * p.inv_d[k];
        t_min = t_min.max(t0.min(t1));
        t_max = t_max.min(t0.max(t1));
    }
    active & t_min.le(t_max * L::splat(BOX_EXIT_SCALE))
}

/// Möller–Trumbore of triangle `g` for rays from the common origin: lanes of `mask` hitting
/// it at `t_min` < t < `t_max`. The same formulas as `packet::intersect` (the scalar parts are
/// computed once instead of in every lane).
#[inline(always)]
fn intersect<L: Lanes>(p: &FromPoint<L>, g: &TriGeom, mask: L, t_min: L, t_max: L) -> L {
    let (e1, e2, v0) = (g.e1(), g.e2(), g.v0());
    let s = p.o - v0;
    let q = s.cross(e1);
    let e2_dot_q = e2.dot(q);
    let s_max = s.abs().max_element();
    let [dx, dy, dz] = p.d;
    let splat = |x: f32| L::splat(x);
    // pvec = d × e2
    let px = dy.mul_sub(splat(e2.z), dz * splat(e2.y));
    let py = dz.mul_sub(splat(e2.x), dx * splat(e2.z));
    let pz = dx.mul_sub(splat(e2.y), dy * splat(e2.x));
    let det = splat(e1.x).mul_add(px, splat(e1.y).mul_add(py, splat(e1.z) * pz));
    // Division-free, as in `packet::intersect`: everything scaled by |det|.
    let a = det.abs();
    let u = splat(s.x)
        .mul_add(px, splat(s.y).mul_add(py, splat(s.z) * pz))
        .flip_signs(det);
    let v = dx
        .mul_add(splat(q.x), dy.mul_add(splat(q.y), dz * splat(q.z)))
        .flip_signs(det);
    let t = splat(e2_dot_q).flip_signs(det);
    let tol = splat(g.edge_tol * s_max);
    mask & u.ge(-tol) & v.ge(-tol) & (u + v).le(a + tol) & t.gt(t_min * a) & t.lt(t_max * a)
}

/// Which lanes of a common-origin packet are blocked at `t_min` < t < `t_max`: a lane retires
/// at its first hit, the packet when every lane has. Children are visited nearer-the-light
/// first along the first live lane's direction, as the closest-hit packets order them
/// (measured against a fixed order: seed room 0.95-0.99, the 1 M case 0.986, PERF.md).
struct OccludedFrom<'a, L: Lanes, const CUT: bool> {
    p: &'a FromPoint<L>,
    accel: &'a Accel,
    t_min: L,
    t_max: L,
    remaining: L,
    blocked: L,
}

impl<L: Lanes, const CUT: bool> PacketQuery<L> for OccludedFrom<'_, L, CUT> {
    #[inline(always)]
    fn live(&self) -> L {
        self.remaining
    }
    #[inline(always)]
    fn enter(&self, node: &Node, live: L) -> L {
        box_hit(self.p, node, self.t_min, self.t_max, live)
    }
    #[inline(always)]
    fn leaf(&mut self, first: usize, count: usize, mask: L) {
        let mut mask = mask;
        // The leaf's records sliced once: one bounds check per leaf, not per triangle.
        for (i, g) in (first..).zip(&self.accel.tris.geom[first..first + count]) {
            let mut hit = intersect(self.p, g, mask, self.t_min, self.t_max);
            if hit.any() {
                if CUT && let Some(cut) = &self.accel.cutouts {
                    let o = arr3(|k| L::splat(self.p.o[k]));
                    hit = cut.keep(&self.accel.tris, i, hit, o, self.p.d);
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

/// For every ray of `rays` (directions and `t_max`; the origins are ignored: every ray starts
/// at `from`), whether something lies along it at `t_min[i]` < t < `t_max[i]`: written to
/// `blocked` as 0 or 1. Rays with `t_max <= 0` are inactive.
#[inline(never)]
pub fn trace_occluded_from<L: Lanes>(
    accel: &Accel,
    from: Vec3,
    rays: &RaySoa,
    t_min: &[f32],
    blocked: &mut Vec<u8>,
) {
    trace_occluded_from_in::<L>(accel, 0, from, rays, t_min, blocked, false);
}

/// [`trace_occluded_from`] through the subtree at node `root` only; with `more`, the rays
/// `blocked` already marks stay marked and are not traced (a second set of occluders after a
/// first).
#[inline(never)]
pub fn trace_occluded_from_in<L: Lanes>(
    accel: &Accel,
    root: u32,
    from: Vec3,
    rays: &RaySoa,
    t_min: &[f32],
    blocked: &mut Vec<u8>,
    more: bool,
) {
    let n = rays.padded_len();
    assert!(
        n.is_multiple_of(L::N),
        "ray batch not padded to the packet width"
    );
    assert!(t_min.len() >= n);
    assert!(!more || blocked.len() >= n, "no earlier answers to add to");
    if blocked.len() < n {
        blocked.resize(n, 0);
    }
    // `more` and the cut-out test as constants: the plain pass pays for neither.
    match (accel.cutouts.is_some(), more) {
        (true, true) => stacked::<L, true, true>(accel, root, from, rays, t_min, blocked),
        (true, false) => stacked::<L, true, false>(accel, root, from, rays, t_min, blocked),
        (false, true) => stacked::<L, false, true>(accel, root, from, rays, t_min, blocked),
        (false, false) => stacked::<L, false, false>(accel, root, from, rays, t_min, blocked),
    }
}

/// [`batch`] with the stack the tree's depth needs.
#[inline(always)]
fn stacked<L: Lanes, const CUT: bool, const MORE: bool>(
    accel: &Accel,
    root: u32,
    from: Vec3,
    rays: &RaySoa,
    t_min: &[f32],
    blocked: &mut [u8],
) {
    if accel.depth > ARRAY_STACK_DEPTH {
        let mut stack = Vec::with_capacity(accel.depth + 2);
        batch::<L, _, CUT, MORE>(accel, root, from, rays, t_min, blocked, &mut stack);
    } else {
        let stack = &mut ArrayStack::new();
        batch::<L, _, CUT, MORE>(accel, root, from, rays, t_min, blocked, stack);
    }
}

#[inline(always)]
fn batch<L: Lanes, S: NodeStack, const CUT: bool, const MORE: bool>(
    accel: &Accel,
    root: u32,
    from: Vec3,
    rays: &RaySoa,
    t_min: &[f32],
    blocked: &mut [u8],
    stack: &mut S,
) {
    // The rays' directions and ranges (their origins are `from`) as packet blocks.
    let packets = PacketBlocks::<L>::new(rays);
    let t_min_blocks = L::blocks(&t_min[..packets.padded]);
    let out = blocked[..packets.padded].chunks_exact_mut(L::N);
    for (c, out) in (0..packets.count()).zip(out) {
        let d = arr3(|k| L::load_block(&packets.d[k][c]));
        let inv_d = safe_inverse(d);
        let t_max = L::load_block(&packets.t_max[c]);
        let live = L::first_lanes(packets.live(c));
        let mut active = live & t_max.gt(L::splat(0.0));
        // Rays an earlier set of occluders blocked: answered.
        let before = if MORE {
            let b = answer_bits(out);
            active = active & !L::from_bitmask(b);
            b
        } else {
            0
        };
        let first = active.bitmask().trailing_zeros().min(L::N as u32 - 1);
        let p = FromPoint {
            o: from,
            d,
            inv_d,
            active,
            positive: (0..3).fold(0, |bits, k| {
                bits | ((d[k].ge(L::splat(0.0)).bitmask() >> first) & 1) << k
            }),
        };
        let bits = if p.active.none() {
            0
        } else {
            let mut q = OccludedFrom::<L, CUT> {
                p: &p,
                accel,
                t_min: L::load_block(&t_min_blocks[c]),
                t_max,
                remaining: p.active,
                blocked: L::splat(0.0).gt(L::splat(1.0)), // all false
            };
            traverse(accel, root, &mut q, stack);
            q.blocked.bitmask()
        } | before;
        for (lane, b) in out.iter_mut().enumerate() {
            *b = ((bits >> lane) & 1) as u8;
        }
    }
}
