//! The packet engine's BVH builder: top-down binned SAH over triangle boxes, written straight
//! into the flattened [`Node`] layout (depth-first, the two children of a node adjacent, the
//! child on the split axis' negative side first), with the leaves' triangles contiguous.
//!
//! Data enters as the triangle list and leaves as nodes plus the triangle order the leaves
//! index. Ranges larger than a task (n / 64 triangles, at least 4096) are split with both
//! halves built in parallel (`rayon::join`; large ranges are also binned on every core); each
//! smaller range is built by one thread into its own node array, and the arrays are joined
//! once at the end.
//!
//! Bounded cost whatever the input (hostile scenes included): every level of the tree costs at
//! most one pass over its triangles, and the SAH is used only down to [`SAH_DEPTH_LIMIT`];
//! deeper ranges are split at the median, so no input takes more than
//! (`SAH_DEPTH_LIMIT` + log₂ n) passes. Triangles whose centroids coincide (a mesh of copies of
//! one triangle) are split in halves by position. [`Built::work`] counts the triangles visited,
//! so tests can check that bound without timing anything.

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::bvh::Node;

/// Bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Below this depth the SAH chooses splits; from it on, the centroid median does (which
/// bounds the depth by this plus log₂ n, and the work by as many passes over the input).
pub const SAH_DEPTH_LIMIT: u32 = 48;
/// Ranges of at least this many triangles are binned on every core.
const PARALLEL_BINNING_MIN: usize = 1 << 16;
/// Smallest range handed to a parallel task (larger scenes: n / 64).
const TASK_MIN: usize = 4096;

/// A triangle's box, as the builder moves it around: 24 bytes (packed `Vec3`, not the
/// 32 of `Vec3A`), since the build holds one per triangle beside the scene's own list (on
/// the 1 M-triangle sphere the difference is most of the margin under its memory bound).
#[derive(Clone, Copy, Debug)]
struct Prim {
    lo: Vec3,
    hi: Vec3,
}

impl Prim {
    #[inline(always)]
    fn lo(&self) -> Vec3A {
        self.lo.into()
    }

    #[inline(always)]
    fn hi(&self) -> Vec3A {
        self.hi.into()
    }

    /// Twice the centroid (the builder only compares centroids).
    #[inline(always)]
    fn centroid2(&self) -> Vec3A {
        self.lo() + self.hi()
    }
}

#[derive(Clone, Copy, Debug)]
struct Bounds {
    lo: Vec3A,
    hi: Vec3A,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: Vec3A::splat(f32::INFINITY),
        hi: Vec3A::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn grow(&mut self, lo: Vec3A, hi: Vec3A) {
        self.lo = self.lo.min(lo);
        self.hi = self.hi.max(hi);
    }

    #[inline(always)]
    fn union(self, o: Bounds) -> Bounds {
        Bounds {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// Half the surface area (0 for an empty box).
    fn half_area(&self) -> f32 {
        let e = (self.hi - self.lo).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// What a range of triangles needs to be split: its box and its centroids' (doubled) box.
#[derive(Clone, Copy, Debug)]
struct RangeGeom {
    bounds: Bounds,
    centroids: Bounds,
}

impl RangeGeom {
    const EMPTY: RangeGeom = RangeGeom {
        bounds: Bounds::EMPTY,
        centroids: Bounds::EMPTY,
    };

    #[inline(always)]
    fn add(&mut self, p: &Prim) {
        self.bounds.grow(p.lo(), p.hi());
        let c = p.centroid2();
        self.centroids.grow(c, c);
    }

    fn union(self, o: RangeGeom) -> RangeGeom {
        RangeGeom {
            bounds: self.bounds.union(o.bounds),
            centroids: self.centroids.union(o.centroids),
        }
    }

    /// Whether `g`'s box is this one (a child that cannot reject a lane its parent let pass).
    fn same_box(&self, g: &RangeGeom) -> bool {
        g.bounds.lo == self.bounds.lo && g.bounds.hi == self.bounds.hi
    }
}

fn geom_of(prims: &[Prim]) -> RangeGeom {
    let fold = |prims: &[Prim]| {
        let mut g = RangeGeom::EMPTY;
        prims.iter().for_each(|p| g.add(p));
        g
    };
    if prims.len() >= PARALLEL_BINNING_MIN {
        prims
            .par_chunks(PARALLEL_BINNING_MIN / 4)
            .map(fold)
            .reduce(|| RangeGeom::EMPTY, RangeGeom::union)
    } else {
        fold(prims)
    }
}

/// The tree: nodes in the layout of [`Node`], the triangle order its leaves index, the depth
/// (for traversal stacks) and the triangles visited while building.
#[derive(Clone, Debug)]
pub struct Built {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
    pub depth: usize,
    pub work: u64,
}

/// Builds the tree over `triangles` (finite coordinates, at least one triangle), with at most
/// `max_leaf` triangles per leaf.
pub fn build(triangles: &[[Vec3; 3]], max_leaf: u32) -> Built {
    build_subset(triangles, (0..triangles.len() as u32).collect(), max_leaf)
}

/// [`build`] over the triangles `ids` of `triangles` only (at least one); the order the leaves
/// index holds indices into `triangles`.
pub fn build_subset(triangles: &[[Vec3; 3]], mut ids: Vec<u32>, max_leaf: u32) -> Built {
    let n = ids.len();
    assert!(n > 0, "a tree needs a triangle");
    let mut prims: Vec<Prim> = ids
        .par_iter()
        .map(|&i| {
            let t = &triangles[i as usize];
            let (a, b, c) = (Vec3A::from(t[0]), Vec3A::from(t[1]), Vec3A::from(t[2]));
            Prim {
                lo: a.min(b).min(c).into(),
                hi: a.max(b).max(c).into(),
            }
        })
        .collect();
    let geom = geom_of(&prims);
    let ctx = Ctx {
        max_leaf: max_leaf.clamp(1, u16::MAX as u32) as usize,
        task_min: (n / 64).max(TASK_MIN),
    };
    let top = ctx.top(&mut prims, &mut ids, 0, geom, 1, false);
    drop(prims);

    // Each subtree's root goes into the slot the top left for it; its descendants follow the
    // top nodes, their child indices moved by where they land.
    let total = top.nodes.len()
        + top
            .chunks
            .iter()
            .map(|(_, w)| w.nodes.len() - 1)
            .sum::<usize>();
    let mut nodes = top.nodes;
    nodes.reserve_exact(total - nodes.len());
    let (mut depth, mut work) = (1, top.work);
    for (slot, w) in top.chunks {
        let shift = nodes.len() as u32 - 1;
        nodes[slot] = shifted(w.nodes[0], shift);
        nodes.extend(w.nodes[1..].iter().map(|&node| shifted(node, shift)));
        depth = depth.max(w.depth);
        work += w.work;
    }
    Built {
        nodes,
        order: ids,
        depth: depth as usize,
        work,
    }
}

/// `b`'s tree grafted into `a`'s (`a` is meant to be the small one): below the deepest node
/// of `a` whose box holds `b`'s box (the root when none does), that node and `b`'s root become
/// the two children of a new node, in the order their centres take along the axis that
/// separates them most. Nearest hits then meet `b`'s box only where `a`'s boxes lead them to
/// it. `b`'s triangles come first in the order, then `a`'s; `b`'s nodes and order are moved in
/// place, not copied. Returns the tree and the index of `b`'s root in it (where a traversal of
/// `b`'s triangles alone starts). The layout stays the builders' (depth-first, siblings at
/// `2k + 1`, `2k + 2`, children after their parent): `a`'s nodes laid out again with the new
/// node, then `b`'s.
pub fn graft(a: Built, b: Built) -> (Built, u32) {
    let lo = |n: &Node| Vec3::from(n.min);
    let hi = |n: &Node| Vec3::from(n.max);
    let rb = b.nodes[0];
    let holds = |n: &Node| lo(n).cmple(lo(&rb)).all() && hi(n).cmpge(hi(&rb)).all();
    // The graft point and its depth (the root at 1).
    let (mut at, mut at_depth) = (0usize, 1usize);
    loop {
        let n = &a.nodes[at];
        if n.count > 0 {
            break;
        }
        let c = n.first as usize;
        match [c, c + 1].into_iter().find(|&k| holds(&a.nodes[k])) {
            Some(k) => (at, at_depth) = (k, at_depth + 1),
            None => break,
        }
    }
    let b_tris = b.order.len() as u32;
    let x = a.nodes[at];
    let (min, max) = (lo(&x).min(lo(&rb)), hi(&x).max(hi(&rb)));
    let grown = min != lo(&x) || max != hi(&x);
    let centre = |n: &Node| (lo(n) + hi(n)) * 0.5;
    let axis = (centre(&rb) - centre(&x)).abs().max_position();
    let x_first = centre(&x)[axis] <= centre(&rb)[axis];
    let b_same = rb.min == <[f32; 3]>::from(min) && rb.max == <[f32; 3]>::from(max);
    // What the new node's box is to its parent's: the graft point's, unless `b` grew it.
    let new_same = x.same_box_as_parent && !grown;
    // `a` laid out again depth first, the new node in the graft point's place. Work items:
    // what goes into a slot, and whether its box equals its parent's.
    enum Put {
        A(usize),
        New,
        B,
    }
    let (mut prefix, mut rest_slot) = (vec![Node::default()], 0);
    let start = if at == 0 { Put::New } else { Put::A(0) };
    let mut work = vec![(start, 0usize, at == 0 && new_same)];
    while let Some((put, slot, same_box_as_parent)) = work.pop() {
        let pair = prefix.len();
        prefix[slot] = match put {
            Put::B => {
                // Placed once `b`'s shift is known, below.
                rest_slot = slot;
                continue;
            }
            Put::New => {
                prefix.extend([Node::default(), Node::default()]);
                let (slot_x, slot_b) = if x_first {
                    (pair, pair + 1)
                } else {
                    (pair + 1, pair)
                };
                work.push((Put::B, slot_b, b_same));
                work.push((Put::A(at), slot_x, !grown));
                Node {
                    min: min.into(),
                    first: pair as u32,
                    max: max.into(),
                    count: 0,
                    axis: axis as u8,
                    same_box_as_parent,
                }
            }
            Put::A(i) => {
                let mut n = a.nodes[i];
                if n.count > 0 {
                    n.first += b_tris;
                } else {
                    prefix.extend([Node::default(), Node::default()]);
                    for (k, c) in [(1, n.first as usize + 1), (0, n.first as usize)] {
                        work.push(if c == at {
                            (Put::New, pair + k, new_same)
                        } else {
                            (Put::A(c), pair + k, a.nodes[c].same_box_as_parent)
                        });
                    }
                    n.first = pair as u32;
                }
                Node {
                    same_box_as_parent,
                    ..n
                }
            }
        };
    }
    // `b`'s node k >= 1 lands at k + prefix.len() - 1.
    let shift_b = prefix.len() as u32 - 1;
    prefix[rest_slot] = Node {
        same_box_as_parent: b_same,
        ..shifted(rb, shift_b)
    };
    let mut nodes = b.nodes;
    let tail = prefix.len();
    nodes.splice(0..1, prefix);
    nodes[tail..]
        .par_iter_mut()
        .for_each(|n| *n = shifted(*n, shift_b));
    let mut order = b.order;
    order.extend(a.order);
    let built = Built {
        nodes,
        order,
        depth: (a.depth + 1).max(at_depth + b.depth),
        work: a.work + b.work,
    };
    (built, rest_slot as u32)
}

/// `node` with its child index moved by `shift` (leaves index triangles: unchanged).
fn shifted(mut node: Node, shift: u32) -> Node {
    if node.count == 0 {
        node.first += shift;
    }
    node
}

struct Ctx {
    max_leaf: usize,
    /// Ranges of at most this many triangles are built by one thread.
    task_min: usize,
}

/// The top of the tree over one range: its nodes (root first, child indices local), and the
/// subtrees built below it, each with the index in `nodes` its root belongs at.
struct Top {
    nodes: Vec<Node>,
    chunks: Vec<(usize, Writer)>,
    work: u64,
}

impl Ctx {
    /// Splits ranges larger than `task_min`, the two halves in parallel, and builds smaller
    /// ones on one thread. `start` is the range's place in the whole triangle order.
    fn top(
        &self,
        prims: &mut [Prim],
        ids: &mut [u32],
        start: usize,
        geom: RangeGeom,
        depth: u32,
        same_box_as_parent: bool,
    ) -> Top {
        let n = prims.len();
        if n <= self.task_min {
            let mut w = Writer {
                max_leaf: self.max_leaf,
                start,
                nodes: vec![Node::default()],
                depth: 0,
                work: 0,
            };
            w.nodes[0].same_box_as_parent = same_box_as_parent;
            w.subtree(prims, ids, 0, geom, 0, depth);
            return Top {
                nodes: vec![Node::default()],
                chunks: vec![(0, w)],
                work: 0,
            };
        }
        let (mid, axis, left, right) = split(prims, ids, geom, depth);
        let (pl, pr) = prims.split_at_mut(mid);
        let (il, ir) = ids.split_at_mut(mid);
        let (l, r) = rayon::join(
            || self.top(pl, il, start, left, depth + 1, geom.same_box(&left)),
            || self.top(pr, ir, start + mid, right, depth + 1, geom.same_box(&right)),
        );
        // Layout: root, the two children, the left child's descendants, the right's.
        let l_base = 3;
        let r_base = l_base + l.nodes.len() - 1;
        let mut nodes = Vec::with_capacity(1 + l.nodes.len() + r.nodes.len());
        nodes.push(Node {
            min: geom.bounds.lo.into(),
            first: 1,
            max: geom.bounds.hi.into(),
            count: 0,
            axis: axis as u8,
            same_box_as_parent,
        });
        nodes.extend([Node::default(), Node::default()]);
        let mut chunks = Vec::with_capacity(l.chunks.len() + r.chunks.len());
        let work = n as u64 + l.work + r.work;
        for (side, base, child) in [(l, l_base, 1), (r, r_base, 2)] {
            let at = |k: usize| if k == 0 { child } else { base + k - 1 };
            for (k, mut node) in side.nodes.into_iter().enumerate() {
                // Inner nodes of the top (chunk roots are filled in later).
                if node.count == 0 && node.first != 0 {
                    node.first = at(node.first as usize) as u32;
                }
                if k == 0 {
                    nodes[child] = node;
                } else {
                    nodes.push(node);
                }
            }
            chunks.extend(side.chunks.into_iter().map(|(slot, w)| (at(slot), w)));
        }
        Top {
            nodes,
            chunks,
            work,
        }
    }
}

/// One thread's subtree, in its own node array (root first, child indices local).
struct Writer {
    max_leaf: usize,
    /// Where its triangles start in the whole order (leaves index the whole order).
    start: usize,
    nodes: Vec<Node>,
    depth: u32,
    work: u64,
}

impl Writer {
    /// Writes the subtree over `prims` (at `self.start + offset` in the whole order) with its
    /// root at `nodes[slot]`, whose `same_box_as_parent` is already set.
    fn subtree(
        &mut self,
        prims: &mut [Prim],
        ids: &mut [u32],
        offset: usize,
        geom: RangeGeom,
        slot: usize,
        depth: u32,
    ) {
        self.depth = self.depth.max(depth);
        let n = prims.len();
        let parent_same = self.nodes[slot].same_box_as_parent;
        if n <= self.max_leaf {
            self.nodes[slot] = leaf(geom.bounds, self.start + offset, n, parent_same);
            return;
        }
        self.work += n as u64;
        let (mid, axis, left, right) = split(prims, ids, geom, depth);
        let first = self.nodes.len();
        self.nodes[slot] = Node {
            min: geom.bounds.lo.into(),
            first: first as u32,
            max: geom.bounds.hi.into(),
            count: 0,
            axis: axis as u8,
            same_box_as_parent: parent_same,
        };
        for g in [&left, &right] {
            self.nodes.push(Node {
                same_box_as_parent: geom.same_box(g),
                ..Node::default()
            });
        }
        let (pl, pr) = prims.split_at_mut(mid);
        let (il, ir) = ids.split_at_mut(mid);
        self.subtree(pl, il, offset, left, first, depth + 1);
        self.subtree(pr, ir, offset + mid, right, first + 1, depth + 1);
    }
}

fn leaf(bounds: Bounds, first: usize, count: usize, same_box_as_parent: bool) -> Node {
    Node {
        min: bounds.lo.into(),
        first: first as u32,
        max: bounds.hi.into(),
        count: count as u16,
        axis: 0,
        same_box_as_parent,
    }
}

/// Splits a range of more than one triangle in two non-empty parts, reordering it so the
/// first part comes first; returns the first part's length, the split axis and both parts'
/// geometry.
fn split(
    prims: &mut [Prim],
    ids: &mut [u32],
    geom: RangeGeom,
    depth: u32,
) -> (usize, usize, RangeGeom, RangeGeom) {
    let n = prims.len();
    let extent = geom.centroids.hi - geom.centroids.lo;
    let axis = extent.max_position();
    if extent[axis] <= 0.0 {
        // Every centroid equal: halves by position (any split is as good as another).
        let mid = n / 2;
        return (mid, axis, geom_of(&prims[..mid]), geom_of(&prims[mid..]));
    }
    if depth < SAH_DEPTH_LIMIT
        && let Some((axis, bin)) = best_sah_split(prims, geom)
    {
        let scale = bin_scale(extent)[axis];
        let lo = geom.centroids.lo[axis];
        let (mid, left, right) = partition_with_geom(prims, ids, |p| {
            in_first_bins(p.centroid2()[axis], lo, scale, bin)
        });
        if mid > 0 && mid < n {
            return (mid, axis, left, right);
        }
    }
    // The median centroid on the widest axis; ties are dealt out so both halves are equal.
    let mut keys: Vec<f32> = prims.iter().map(|p| p.centroid2()[axis]).collect();
    let half = n / 2;
    let (_, &mut median, _) = keys.select_nth_unstable_by(half, f32::total_cmp);
    let below = partition(prims, ids, |p| p.centroid2()[axis] < median);
    let equal = partition(&mut prims[below..], &mut ids[below..], |p| {
        p.centroid2()[axis] == median
    });
    // `below` keys are smaller than the median and `equal` equal to it, so the split at
    // `half` (≥ 1, ≤ n − 1) falls inside the run of equal keys: both halves are ordered.
    debug_assert!(below <= half && half < below + equal);
    let mid = half;
    (mid, axis, geom_of(&prims[..mid]), geom_of(&prims[mid..]))
}

/// Per axis, the factor that maps a centroid's offset from the range's smallest to its bin
/// (0 on an axis of no extent): binning and partitioning both take it from here, so a
/// triangle lands on the same side of a boundary in both.
fn bin_scale(extent: Vec3A) -> Vec3A {
    Vec3A::select(
        extent.cmpgt(Vec3A::ZERO),
        Vec3A::splat(BINS as f32 * (1.0 - 1e-6)) / extent,
        Vec3A::ZERO,
    )
}

/// The bin of a centroid `c` (the partition's reference: [`in_first_bins`] is tested against it).
#[cfg(test)]
fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// `bin_of(c, lo, scale) <= bin` for `bin < BINS - 1`, without the conversion (a dozen
/// instructions where the CPU has no unsigned one): `x = (c - lo) * scale` is never negative
/// (`lo` is the least centroid), and its truncation is at most `bin` exactly when `x` is below
/// `bin + 1`; NaN (0 × ∞ on a vanishing extent) converts to bin 0, and fails the comparison.
#[inline(always)]
// The negation is the point: NaN must answer true, as its bin (0) would.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn in_first_bins(c: f32, lo: f32, scale: f32, bin: usize) -> bool {
    debug_assert!(bin < BINS - 1);
    !((c - lo) * scale >= (bin + 1) as f32)
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Bounds,
    count: u32,
}

type Bins = [[Bin; BINS]; 3];

const EMPTY_BINS: Bins = [[Bin {
    bounds: Bounds::EMPTY,
    count: 0,
}; BINS]; 3];

/// Ranges of at least this many triangles are binned into two alternating sets.
const TWO_SETS_MIN: usize = 64;

/// `b`'s triangles added to `a`'s bins (unions of boxes and sums of counts: exact, so the
/// bins do not depend on how a range was cut).
fn merge_bins(a: &mut Bins, b: &Bins) {
    for (x, y) in a.iter_mut().flatten().zip(b.iter().flatten()) {
        x.bounds = x.bounds.union(y.bounds);
        x.count += y.count;
    }
}

/// The SAH's best (axis, last bin of the first part), or `None` if no bin boundary separates
/// the triangles.
fn best_sah_split(prims: &[Prim], geom: RangeGeom) -> Option<(usize, usize)> {
    let extent = geom.centroids.hi - geom.centroids.lo;
    let scale = bin_scale(extent);
    let lo = geom.centroids.lo;
    let add = |bins: &mut Bins, p: &Prim| {
        let k = ((p.centroid2() - lo) * scale).as_uvec3();
        for (a, axis_bins) in bins.iter_mut().enumerate() {
            let b = &mut axis_bins[(k[a] as usize).min(BINS - 1)];
            b.bounds.grow(p.lo(), p.hi());
            b.count += 1;
        }
    };
    // Bins are filled and merged in place: a set is 2.3 KB, and copying sets by value (as
    // folds and returns do) cost more than binning the small ranges near the leaves, which
    // are most of the calls.
    let fill = |bins: &mut Bins, prims: &[Prim]| {
        if prims.len() < TWO_SETS_MIN {
            prims.iter().for_each(|p| add(bins, p));
            return;
        }
        // Two sets taking alternate triangles: neighbours in the order usually fall into
        // the same bin, and one set would make each update wait for the one before.
        let mut odd = EMPTY_BINS;
        let mut pairs = prims.chunks_exact(2);
        for pair in &mut pairs {
            add(bins, &pair[0]);
            add(&mut odd, &pair[1]);
        }
        if let [p] = pairs.remainder() {
            add(bins, p);
        }
        merge_bins(bins, &odd);
    };
    let mut bins = EMPTY_BINS;
    if prims.len() >= PARALLEL_BINNING_MIN {
        let parts: Vec<Bins> = prims
            .par_chunks(PARALLEL_BINNING_MIN / 4)
            .map(|chunk| {
                let mut part = EMPTY_BINS;
                fill(&mut part, chunk);
                part
            })
            .collect();
        parts.iter().for_each(|part| merge_bins(&mut bins, part));
    } else {
        fill(&mut bins, prims);
    }
    let mut best: Option<(f32, usize, usize)> = None;
    for (axis, bins) in bins.iter().enumerate() {
        if extent[axis] <= 0.0 {
            continue;
        }
        // Cost of the first part for every boundary, then sweep the second part back.
        let mut left_cost = [0.0f32; BINS];
        let (mut acc, mut count) = (Bounds::EMPTY, 0u32);
        for b in 0..BINS - 1 {
            acc = acc.union(bins[b].bounds);
            count += bins[b].count;
            left_cost[b] = if count == 0 {
                f32::INFINITY
            } else {
                acc.half_area() * count as f32
            };
        }
        let (mut acc, mut count) = (Bounds::EMPTY, 0u32);
        for b in (0..BINS - 1).rev() {
            acc = acc.union(bins[b + 1].bounds);
            count += bins[b + 1].count;
            if count == 0 {
                continue;
            }
            let cost = left_cost[b] + acc.half_area() * count as f32;
            if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    best.map(|(_, axis, bin)| (axis, bin))
}

/// Moves the triangles for which `first` holds to the front (keeping `ids` in step); returns
/// how many there are.
fn partition(prims: &mut [Prim], ids: &mut [u32], first: impl Fn(&Prim) -> bool) -> usize {
    partition_with_geom(prims, ids, first).0
}

/// [`partition`], also returning both parts' geometry (gathered as each triangle is placed,
/// which saves a pass over the range).
fn partition_with_geom(
    prims: &mut [Prim],
    ids: &mut [u32],
    first: impl Fn(&Prim) -> bool,
) -> (usize, RangeGeom, RangeGeom) {
    let (mut left, mut right) = (RangeGeom::EMPTY, RangeGeom::EMPTY);
    let (mut i, mut j) = (0, prims.len());
    loop {
        while i < j && first(&prims[i]) {
            left.add(&prims[i]);
            i += 1;
        }
        while i < j && !first(&prims[j - 1]) {
            right.add(&prims[j - 1]);
            j -= 1;
        }
        if i >= j {
            return (i, left, right);
        }
        prims.swap(i, j - 1);
        ids.swap(i, j - 1);
        left.add(&prims[i]);
        right.add(&prims[j - 1]);
        i += 1;
        j -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle in exactly one leaf, every box holding its children and triangles,
    /// children adjacent and after their parent.
    fn check_tree(triangles: &[[Vec3; 3]], built: &Built) {
        let mut seen = vec![false; triangles.len()];
        let mut stack = vec![(0usize, 1usize)];
        let contains = |outer: &Node, lo: Vec3, hi: Vec3| {
            Vec3::from(outer.min).cmple(lo).all() && Vec3::from(outer.max).cmpge(hi).all()
        };
        while let Some((i, d)) = stack.pop() {
            assert!(d <= built.depth, "depth {d} beyond {}", built.depth);
            let node = &built.nodes[i];
            if node.count > 0 {
                for k in node.first..node.first + node.count as u32 {
                    let t = built.order[k as usize] as usize;
                    assert!(!seen[t], "triangle {t} in two leaves");
                    seen[t] = true;
                    let tri = triangles[t];
                    let (lo, hi) = (
                        tri[0].min(tri[1]).min(tri[2]),
                        tri[0].max(tri[1]).max(tri[2]),
                    );
                    assert!(
                        contains(node, lo, hi),
                        "leaf {i} does not hold triangle {t}"
                    );
                }
            } else {
                let c = node.first as usize;
                assert!(c > i && c + 1 < built.nodes.len());
                for child in [c, c + 1] {
                    let b = &built.nodes[child];
                    assert!(contains(node, b.min.into(), b.max.into()));
                    assert_eq!(b.same_box_as_parent, b.min == node.min && b.max == node.max);
                    stack.push((child, d + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a triangle is in no leaf");
    }

    fn grid(n: usize) -> Vec<[Vec3; 3]> {
        (0..n)
            .map(|i| {
                let p = Vec3::new((i % 97) as f32, (i / 97 % 89) as f32, (i / 8633) as f32);
                [p, p + Vec3::X * 0.5, p + Vec3::Y * 0.5]
            })
            .collect()
    }

    /// The partition's side test agrees with the bin it stands for, at bin boundaries, on
    /// both sides of them, for huge and vanishing extents (infinite scale, NaN products).
    #[test]
    fn first_bins_test_matches_the_bin_index() {
        let mut values = vec![0.0f32, 1e-45, 1e-38, 0.5, 1.0, 15.0, 16.0, 1e30, f32::MAX];
        for k in 0..=BINS {
            let b = k as f32;
            values.extend([b, b.next_down(), b.next_up()]);
        }
        let scales = [1.0f32, 0.37, 15.999984, 3.0e-39, 1e38, f32::INFINITY];
        for lo in [0.0f32, -3.5, 1e-30, 7.25] {
            for &scale in &scales {
                for &v in &values {
                    // Centroids at and above the least, so that c - lo is never negative.
                    for c in [lo, lo + v / scale.max(1e-30), lo + v] {
                        if !c.is_finite() || c < lo {
                            continue;
                        }
                        for bin in 0..BINS - 1 {
                            assert_eq!(
                                in_first_bins(c, lo, scale, bin),
                                bin_of(c, lo, scale) <= bin,
                                "c {c:e} lo {lo:e} scale {scale:e} bin {bin}"
                            );
                        }
                    }
                }
            }
        }
        // 0 × ∞ is NaN, which converts to bin 0.
        assert!((0.0f32 * f32::INFINITY).is_nan());
        assert!(in_first_bins(1.0, 1.0, f32::INFINITY, 0));
    }

    #[test]
    fn trees_are_valid_sequential_and_parallel() {
        for n in [1, 2, 3, 5, 100, 5000, 300_000] {
            let tris = grid(n);
            let built = build(&tris, 2);
            check_tree(&tris, &built);
        }
    }

    /// A tree grafted into another is valid (at the root or deeper, whichever comes first
    /// along the axis), and the grafted subtree holds exactly its triangles.
    #[test]
    fn grafted_trees_are_valid_and_the_rest_root_holds_the_rest() {
        let tris = grid(5000);
        // (small set, moved by, around the rest): a row beside the rest, three triangles far
        // off along +x, and large triangles whose boxes each hold the rest.
        let cases = [
            ((0..40).collect::<Vec<u32>>(), 0.0, false),
            ((4000..4003).collect::<Vec<u32>>(), 200.0, false),
            ((0..40).collect::<Vec<u32>>(), 0.0, true),
        ];
        for (small, shift, around) in cases {
            let mut tris = tris.clone();
            for &i in &small {
                let t = &mut tris[i as usize];
                if around {
                    let f = i as f32;
                    *t = [
                        Vec3::new(-100.0 - f, -100.0, 0.0),
                        Vec3::new(300.0 + f, -100.0, 0.0),
                        Vec3::new(-100.0, 300.0 + f, 0.0),
                    ];
                }
                for v in t.iter_mut() {
                    v.x += shift;
                }
            }
            let rest: Vec<u32> = (0..5000).filter(|i| !small.contains(i)).collect();
            let (a, b) = (
                build_subset(&tris, small.clone(), 2),
                build_subset(&tris, rest.clone(), 2),
            );
            let (joined, rest_root) = graft(a, b);
            check_tree(&tris, &joined);
            assert_eq!(joined.nodes[0].first, 1);
            if !around {
                // The small set's box does not hold the rest's: grafted at the root.
                assert!(rest_root == 1 || rest_root == 2);
            } else {
                // Large triangles around the rest: grafted below the root.
                assert!(rest_root > 2, "grafted at {rest_root}");
            }
            // The rest's subtree: every leaf below `rest_root` holds rest triangles only.
            let mut found: Vec<u32> = Vec::new();
            let mut stack = vec![rest_root as usize];
            while let Some(i) = stack.pop() {
                let n = &joined.nodes[i];
                if n.count > 0 {
                    found.extend(
                        &joined.order[n.first as usize..(n.first + n.count as u32) as usize],
                    );
                } else {
                    stack.extend([n.first as usize, n.first as usize + 1]);
                }
            }
            found.sort_unstable();
            assert_eq!(found, rest);
        }
    }

    #[test]
    fn copies_of_one_triangle_cost_n_log_n() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        for n in [20_000usize, 200_000] {
            let tris = vec![t; n];
            let built = build(&tris, 2);
            check_tree(&tris, &built);
            let bound = n as f64 * (n as f64).log2();
            // Each level halves the copies: the work is n·log₂(n/2) exactly.
            assert!(
                (built.work as f64) <= bound,
                "{n}: work {} > {bound}",
                built.work
            );
            assert!(built.depth <= 2 + (n as f64).log2() as usize);
        }
    }

    #[test]
    fn a_fan_of_a_huge_polygon_costs_n_log_n() {
        // One polygon of 100 k vertices on a circle, fan-triangulated: every triangle shares
        // the first vertex and their boxes all overlap near it.
        let n = 100_000;
        let p = |i: usize| {
            let a = std::f32::consts::TAU * i as f32 / n as f32;
            Vec3::new(a.cos(), a.sin(), 0.0)
        };
        let tris: Vec<[Vec3; 3]> = (1..n - 1).map(|i| [p(0), p(i), p(i + 1)]).collect();
        let built = build(&tris, 2);
        check_tree(&tris, &built);
        let bound = (SAH_DEPTH_LIMIT as f64 + (n as f64).log2()) * n as f64;
        assert!(
            (built.work as f64) <= bound,
            "work {} > {bound}",
            built.work
        );
    }

    #[test]
    fn geometric_centroids_stay_within_the_depth_limit() {
        // Centroids at 1.5^k: each SAH split can peel off only the farthest few, so the SAH
        // alone would go n deep; the median below SAH_DEPTH_LIMIT bounds it.
        let tris: Vec<[Vec3; 3]> = (0..200)
            .map(|k| {
                let x = 1.5f32.powi(k - 100);
                let p = Vec3::new(x, 0.0, 0.0);
                [p, p + Vec3::Y * 1e-30, p + Vec3::Z * 1e-30]
            })
            .collect();
        let built = build(&tris, 1);
        check_tree(&tris, &built);
        assert!(
            built.depth <= SAH_DEPTH_LIMIT as usize + 10,
            "depth {}",
            built.depth
        );
        assert!(built.work <= (SAH_DEPTH_LIMIT as u64 + 10) * 200);
    }
}
