//! Occlusion packets that share one origin: shadow rays traced from the light.
//!
//! A shadow ray is a segment between a surface point and a point light; which end it starts
//! from does not change whether something blocks it. Starting every ray of a packet at the
//! light makes the origin a scalar, so in the box test `plane − origin` is one scalar per
//! plane, and in Möller–Trumbore `s = o − v0`, `q = s × e1` and `e2 · q` are per-triangle
//! scalars: about 40 % fewer vector operations than [`super::packet::intersect`], with the same
//! inclusive, rounding-tolerant edge tests. Each lane tests t in (`t_min`, `t_max`): the
//! renderer passes the segment from the light, shortened at the light end by the offset rule.
//! A tree that is only ever traced from one point (a light's occluder tree) carries those
//! scalars, and its boxes' planes minus the point, computed once: [`PointTables`].

use glam::Vec3;

use super::lanes::{LaneMask, Lanes, answer_bits, arr3};
use super::packet::{
    ARRAY_STACK_DEPTH, ArrayStack, BOX_EXIT_SCALE, NodeStack, PacketBlocks, PacketQuery,
    direction_signs, safe_inverse, traverse,
};
use super::soa::TriGeom;
use super::{Accel, Node, RaySoa};

/// Rays from one point: per-lane direction and inverse, the active lanes.
struct FromPoint<L: Lanes> {
    o: Vec3,
    d: [L; 3],
    inv_d: [L; 3],
    active: L::Mask,
    /// The first active lane's [`direction_signs`].
    positive: u32,
}

/// What traversals from one point (`origin`) compute per packet from a tree's nodes and
/// triangles that does not depend on the rays' directions, computed once: per node its planes
/// minus the origin, per triangle `s = o − v0`, `q = s × e1`, `e2 · q` and the edge tolerance
/// `edge_tol · max |s|`. The same f32 operations as the packet kernels' `box_hit` and
/// `intersect` do, so the answers are the same to the bit. Built for the lights' occluder
/// trees, which are traced from their light only (a 48-triangle seed room's shadow rays spent
/// about a sixth of their instructions recomputing them).
#[derive(Clone, Debug)]
pub struct PointTables {
    pub origin: Vec3,
    /// (min − origin, max − origin) of each node's box.
    planes: Vec<[f32; 6]>,
    tris: Vec<PointTri>,
}

#[derive(Clone, Copy, Debug)]
struct PointTri {
    s: Vec3,
    q: Vec3,
    e2_dot_q: f32,
    tol: f32,
}

impl PointTables {
    pub fn new(accel: &Accel, origin: Vec3) -> Self {
        let planes = accel.nodes.iter().map(|n| planes_of(n, origin)).collect();
        let tris = accel
            .tris
            .geom
            .iter()
            .map(|g| point_terms(origin, g))
            .collect();
        PointTables {
            origin,
            planes,
            tris,
        }
    }

    pub fn bytes(&self) -> usize {
        self.planes.len() * std::mem::size_of::<[f32; 6]>()
            + self.tris.len() * std::mem::size_of::<PointTri>()
    }

    /// Whether these tables serve traversals from `from` (the same bits: −0 is not 0 here,
    /// since `o − v0` keeps the sign of a zero).
    fn serve(&self, from: Vec3) -> bool {
        (0..3).all(|k| self.origin[k].to_bits() == from[k].to_bits())
    }
}

/// The direction-free terms of Möller–Trumbore for rays from `o` against `g`: `s = o − v0`,
/// `q = s × e1`, `e2 · q` and the edge tolerance `edge_tol · max |s|`.
#[inline(always)]
fn point_terms(o: Vec3, g: &TriGeom) -> PointTri {
    let (e1, e2, v0) = (g.e1(), g.e2(), g.v0());
    let s = o - v0;
    let q = s.cross(e1);
    PointTri {
        s,
        q,
        e2_dot_q: e2.dot(q),
        tol: g.edge_tol * s.abs().max_element(),
    }
}

/// `node`'s box planes minus `o`: (min − o, max − o).
#[inline(always)]
fn planes_of(node: &Node, o: Vec3) -> [f32; 6] {
    let (lo, hi) = (node.min, node.max);
    [
        lo[0] - o[0],
        lo[1] - o[1],
        lo[2] - o[2],
        hi[0] - o[0],
        hi[1] - o[1],
        hi[2] - o[2],
    ]
}

#[inline(always)]
fn box_hit<L: Lanes>(
    p: &FromPoint<L>,
    node: &Node,
    t_min0: L,
    t_far: L,
    active: L::Mask,
) -> L::Mask {
    box_hit_planes(p, &planes_of(node, p.o), t_min0, t_far, active)
}

/// [`box_hit`] of a box given by its planes minus the origin.
#[inline(always)]
fn box_hit_planes<L: Lanes>(
    p: &FromPoint<L>,
    planes: &[f32; 6],
    t_min0: L,
    t_far: L,
    active: L::Mask,
) -> L::Mask {
    let mut t_min = t_min0;
    let mut t_max = t_far;
    for k in 0..3 {
        let t0 = L::splat(planes[k]) * p.inv_d[k];
        let t1 = L::splat(planes[3 + k]) * p.inv_d[k];
        t_min = t_min.max(t0.min(t1));
        t_max = t_max.min(t0.max(t1));
    }
    active & t_min.le(t_max * L::splat(BOX_EXIT_SCALE))
}

/// Möller–Trumbore of triangle `g` for rays from the common origin: lanes of `mask` hitting
/// it at `t_min` < t < `t_max`. The same formulas as `packet::intersect` (the scalar parts are
/// computed once instead of in every lane).
#[inline(always)]
fn intersect<L: Lanes>(
    p: &FromPoint<L>,
    g: &TriGeom,
    mask: L::Mask,
    t_min: L,
    t_max: L,
) -> L::Mask {
    intersect_terms(p, g, point_terms(p.o, g), mask, t_min, t_max)
}

/// [`intersect`] with the direction-free terms given.
#[inline(always)]
fn intersect_terms<L: Lanes>(
    p: &FromPoint<L>,
    g: &TriGeom,
    pt: PointTri,
    mask: L::Mask,
    t_min: L,
    t_max: L,
) -> L::Mask {
    let (e1, e2) = (g.e1(), g.e2());
    let (s, q, e2_dot_q) = (pt.s, pt.q, pt.e2_dot_q);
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
    let tol = splat(pt.tol);
    mask & u.ge(-tol) & v.ge(-tol) & (u + v).le(a + tol) & t.gt(t_min * a) & t.lt(t_max * a)
}

/// Which lanes of a common-origin packet are blocked at `t_min` < t < `t_max`: a lane retires
/// at its first hit, the packet when every lane has. Children are visited nearer-the-light
/// first along the first live lane's direction, as the closest-hit packets order them
/// (measured against a fixed order: seed room 0.95-0.99, the 1 M case 0.986, PERF.md).
struct OccludedFrom<'a, L: Lanes, const CUT: bool, const PRE: bool> {
    p: &'a FromPoint<L>,
    accel: &'a Accel,
    /// With `PRE`: the tables for this packet's origin, cut to the tree's node and triangle
    /// counts, so that a node's or leaf's lookup there shares the bounds check of its lookup
    /// in the tree (empty without `PRE`).
    planes: &'a [[f32; 6]],
    terms: &'a [PointTri],
    t_min: L,
    t_max: L,
    remaining: L::Mask,
    blocked: L::Mask,
}

impl<L: Lanes, const CUT: bool, const PRE: bool> PacketQuery<L> for OccludedFrom<'_, L, CUT, PRE> {
    #[inline(always)]
    fn live(&self) -> L::Mask {
        self.remaining
    }
    #[inline(always)]
    fn enter(&self, ni: u32, node: &Node, live: L::Mask) -> L::Mask {
        if PRE {
            box_hit_planes(
                self.p,
                &self.planes[ni as usize],
                self.t_min,
                self.t_max,
                live,
            )
        } else {
            box_hit(self.p, node, self.t_min, self.t_max, live)
        }
    }
    #[inline(always)]
    fn leaf(&mut self, first: usize, count: usize, mask: L::Mask) {
        let mut mask = mask;
        // The leaf's records sliced once: one bounds check per leaf, not per triangle.
        let geom = &self.accel.tris.geom[first..first + count];
        let terms = if PRE {
            &self.terms[first..first + count]
        } else {
            &[]
        };
        for (j, (i, g)) in (first..).zip(geom).enumerate() {
            let mut hit = if PRE {
                intersect_terms(self.p, g, terms[j], mask, self.t_min, self.t_max)
            } else {
                intersect(self.p, g, mask, self.t_min, self.t_max)
            };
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

/// [`trace_occluded_from_in`] of one packet (the depth-first renderer's shadow rays, traced as
/// each packet is shaded): which lanes of `live` (bits) are blocked at `t_min` < t < `t_max`
/// (lanes with `t_max <= 0` are inactive). The same query and the same first lane as the
/// batch version, so the same answers; no cut-outs.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn occluded_from_packet<L: Lanes>(
    accel: &Accel,
    root: u32,
    from: Vec3,
    d: [L; 3],
    t_min: L,
    t_max: L,
    live: u32,
    stack: &mut ArrayStack,
) -> u32 {
    let active = L::from_bitmask(live) & t_max.gt(L::splat(0.0));
    if active.none() {
        return 0;
    }
    let first = active.bitmask().trailing_zeros().min(L::N as u32 - 1);
    let p = FromPoint {
        o: from,
        d,
        inv_d: safe_inverse(d),
        active,
        positive: direction_signs(&d, first),
    };
    let ranges = (t_min, t_max);
    match accel.from_point.as_deref().filter(|t| t.serve(from)) {
        Some(t) => {
            let tables = (
                &t.planes[..accel.nodes.len()],
                &t.tris[..accel.tris.geom.len()],
            );
            packet_blocked::<L, true>(accel, root, &p, tables, ranges, stack)
        }
        None => packet_blocked::<L, false>(accel, root, &p, (&[], &[]), ranges, stack),
    }
}

/// The lanes of `p` blocked through the subtree at `root` within `(t_min, t_max)`; with
/// `PRE`, by the point tables' planes and triangle terms (cut to the tree's sizes).
#[inline(always)]
fn packet_blocked<L: Lanes, const PRE: bool>(
    accel: &Accel,
    root: u32,
    p: &FromPoint<L>,
    (planes, terms): (&[[f32; 6]], &[PointTri]),
    (t_min, t_max): (L, L),
    stack: &mut ArrayStack,
) -> u32 {
    let mut q = OccludedFrom::<L, false, PRE> {
        p,
        accel,
        planes,
        terms,
        t_min,
        t_max,
        remaining: p.active,
        blocked: L::from_bitmask(0),
    };
    traverse(accel, root, &mut q, stack);
    q.blocked.bitmask()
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
    // `more`, the cut-out test and the point tables as constants: the plain pass pays for
    // none of them. Tables exist only for the lights' occluder trees, traced in one pass.
    let tables = accel.from_point.as_deref().filter(|t| t.serve(from));
    let args: BatchArgs = (accel, root, from, rays, t_min, &mut blocked[..]);
    match (accel.cutouts.is_some(), more, tables.is_some()) {
        (true, true, _) => stacked::<L, true, true, false>(args, None),
        (true, false, false) => stacked::<L, true, false, false>(args, None),
        (true, false, true) => stacked::<L, true, false, true>(args, tables),
        (false, true, _) => stacked::<L, false, true, false>(args, None),
        (false, false, false) => stacked::<L, false, false, false>(args, None),
        (false, false, true) => stacked::<L, false, false, true>(args, tables),
    }
}

/// What [`stacked`] and [`batch`] trace: the tree, the root, the common origin, the rays, their
/// entry distances and the answers.
type BatchArgs<'a> = (&'a Accel, u32, Vec3, &'a RaySoa, &'a [f32], &'a mut [u8]);

/// [`batch`] with the stack the tree's depth needs.
#[inline(always)]
fn stacked<L: Lanes, const CUT: bool, const MORE: bool, const PRE: bool>(
    args: BatchArgs<'_>,
    tables: Option<&PointTables>,
) {
    if args.0.depth > ARRAY_STACK_DEPTH {
        let mut stack = Vec::with_capacity(args.0.depth + 2);
        batch::<L, _, CUT, MORE, PRE>(args, tables, &mut stack);
    } else {
        let stack = &mut ArrayStack::new();
        batch::<L, _, CUT, MORE, PRE>(args, tables, stack);
    }
}

#[inline(always)]
fn batch<L: Lanes, S: NodeStack, const CUT: bool, const MORE: bool, const PRE: bool>(
    (accel, root, from, rays, t_min, blocked): BatchArgs<'_>,
    tables: Option<&PointTables>,
    stack: &mut S,
) {
    // The rays' directions and ranges (their origins are `from`) as packet blocks.
    let packets = PacketBlocks::<L>::new(rays);
    let (planes, terms) = match tables {
        Some(t) if PRE => (
            &t.planes[..accel.nodes.len()],
            &t.tris[..accel.tris.geom.len()],
        ),
        _ => (&[][..], &[][..]),
    };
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
            positive: direction_signs(&d, first),
        };
        let bits = if p.active.none() {
            0
        } else {
            let mut q = OccludedFrom::<L, CUT, PRE> {
                p: &p,
                accel,
                planes,
                terms,
                t_min: L::load_block(&t_min_blocks[c]),
                t_max,
                remaining: p.active,
                blocked: L::from_bitmask(0),
            };
            traverse(accel, root, &mut q, stack);
            q.blocked.bitmask()
        } | before;
        for (lane, b) in out.iter_mut().enumerate() {
            *b = ((bits >> lane) & 1) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::AccelOptions;
    use crate::accel::lanes::F32x32;
    use wide::{f32x4, f32x8, f32x16};

    /// Small random triangles around the origin and rays from `from` in random directions
    /// with random ranges (xorshift, fixed seed).
    fn scene_and_rays(from: Vec3) -> (Accel, RaySoa, Vec<f32>) {
        let mut x = 0x2545_f491u32;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let triangles: Vec<[Vec3; 3]> = (0..300)
            .map(|_| {
                let c = Vec3::new(next(), next(), next()) * 3.0;
                let v = |c: Vec3, n: &mut dyn FnMut() -> f32| c + Vec3::new(n(), n(), n()) * 0.8;
                [v(c, &mut next), v(c, &mut next), v(c, &mut next)]
            })
            .collect();
        let accel = Accel::build(
            &triangles,
            &vec![0; triangles.len()],
            AccelOptions::default(),
        );
        let n = 1001;
        let mut rays = RaySoa::default();
        rays.reset(n, 32);
        let mut t_min = vec![0.0; n.next_multiple_of(32)];
        {
            let mut s = rays.slices();
            for (i, t0) in t_min.iter_mut().enumerate().take(n) {
                let d = Vec3::new(next(), next(), next()).normalize_or(Vec3::X);
                *t0 = (next() + 1.0) * 0.5;
                s.set(i, from, d, 1.0 + (next() + 1.0) * 4.0);
            }
        }
        rays.finish(n, 32);
        (accel, rays, t_min)
    }

    fn answers<L: Lanes>(accel: &Accel, from: Vec3, rays: &RaySoa, t_min: &[f32]) -> Vec<u8> {
        let mut blocked = Vec::new();
        trace_occluded_from::<L>(accel, from, rays, t_min, &mut blocked);
        blocked
    }

    /// A tree's point tables give the answers its plain traversal gives, at every width; tables
    /// for another origin are not used; and they are used where they serve (tables with a
    /// wrong origin's terms, labelled as this origin's, change answers).
    #[test]
    fn point_tables_answer_as_the_plain_traversal() {
        let from = Vec3::new(0.25, 0.5, -0.5);
        let (mut accel, rays, t_min) = scene_and_rays(from);
        let plain = [
            answers::<f32x4>(&accel, from, &rays, &t_min),
            answers::<f32x8>(&accel, from, &rays, &t_min),
            answers::<f32x16>(&accel, from, &rays, &t_min),
            answers::<F32x32>(&accel, from, &rays, &t_min),
        ];
        let blocked = plain[1].iter().filter(|&&b| b == 1).count();
        assert!(blocked > 50 && blocked < 950, "{blocked} of 1001 blocked");
        assert!(plain.iter().all(|a| *a == plain[1]));
        accel.from_point = Some(Box::new(PointTables::new(&accel, from)));
        assert_eq!(answers::<f32x4>(&accel, from, &rays, &t_min), plain[0]);
        assert_eq!(answers::<f32x8>(&accel, from, &rays, &t_min), plain[1]);
        assert_eq!(answers::<f32x16>(&accel, from, &rays, &t_min), plain[2]);
        assert_eq!(answers::<F32x32>(&accel, from, &rays, &t_min), plain[3]);
        // Tables of another point (here −0 against 0 in x) are left unused.
        let (zero_x, minus_zero_x) = (Vec3::new(0.0, 0.5, -0.5), Vec3::new(-0.0, 0.5, -0.5));
        accel.from_point = None;
        let at_zero = answers::<f32x8>(&accel, zero_x, &rays, &t_min);
        let tables = PointTables::new(&accel, minus_zero_x);
        assert!(!tables.serve(zero_x) && tables.serve(minus_zero_x));
        accel.from_point = Some(Box::new(tables));
        assert_eq!(answers::<f32x8>(&accel, zero_x, &rays, &t_min), at_zero);
        let mut wrong = PointTables::new(&accel, from + Vec3::new(0.5, 0.0, 0.0));
        wrong.origin = from;
        accel.from_point = Some(Box::new(wrong));
        assert_ne!(answers::<f32x8>(&accel, from, &rays, &t_min), plain[1]);
    }
}
