//! Acceleration: triangles as structure-of-arrays, the BVH over them, and the SIMD packet
//! kernels that trace batches of rays through both.
//!
//! Data enters as the scene's triangle list ([`Accel::build`]); rays enter as a [`RaySoa`]
//! batch and leave as a [`HitSoa`] (nearest hits) or an occlusion flag per ray. A scene small
//! enough (at most [`AccelOptions::flat_max`] triangles) gets no tree: every packet sweeps the
//! SoA arrays, which measures faster than descending a tree that size (PERF.md).

pub mod build;
pub mod bvh;
pub mod cutout;
pub mod from_point;
pub mod lane_stats;
pub mod lanes;
pub mod occluders;
pub mod packet;
pub mod soa;
pub mod solids;
pub mod split;

use glam::Vec3;
use rayon::prelude::*;

pub use bvh::{BuildQuality, Node};
pub use lanes::{LaneMask, Lanes, MaskOps};
pub use soa::TriangleSoa;

/// Above this many triangles a scene is large: its leaves hold up to
/// [`LARGE_SCENE_MAX_LEAF`] triangles (a third fewer nodes, 13 MiB less on the 1 M-triangle
/// sphere, traced as fast; the seed room traces 9 % faster with leaves of 2) and its normals
/// are computed at each hit instead of stored (`TriangleSoa::normal`): PERF.md, session 4.
pub const LARGE_SCENE: usize = 1 << 16;

/// Leaf size of large scenes.
pub const LARGE_SCENE_MAX_LEAF: u32 = 4;

/// Marks a ray that hit nothing in [`HitSoa::tri`].
pub const NO_HIT: u32 = u32::MAX;

/// How to build the acceleration structure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelOptions {
    /// Scenes with at most this many triangles get no tree.
    pub flat_max: usize,
    pub quality: BuildQuality,
    /// Most triangles in one leaf; scenes of more than [`LARGE_SCENE`] triangles use at least
    /// [`LARGE_SCENE_MAX_LEAF`].
    pub max_leaf: u32,
}

impl Default for AccelOptions {
    fn default() -> Self {
        AccelOptions {
            flat_max: 0,
            quality: BuildQuality::default(),
            max_leaf: 2,
        }
    }
}

impl AccelOptions {
    /// Most triangles in one leaf of a tree over `n` triangles.
    pub fn leaf_size(&self, n: usize) -> u32 {
        if n > LARGE_SCENE {
            self.max_leaf.max(LARGE_SCENE_MAX_LEAF)
        } else {
            self.max_leaf
        }
    }

    /// The tree over `triangles` these options ask for: nodes, triangle order, depth.
    fn tree(&self, triangles: &[[Vec3; 3]]) -> (Vec<Node>, Vec<u32>, usize) {
        bvh::build(triangles, self.quality, self.leaf_size(triangles.len()))
    }

    /// The tree of [`Accel::build_split`]: one tree over the triangles `small` (sorted
    /// indices), one over the rest grafted into it (`build::graft`); also the rest's root
    /// node.
    fn split_tree(
        &self,
        triangles: &[[Vec3; 3]],
        small: &[u32],
    ) -> (Vec<Node>, Vec<u32>, usize, u32) {
        let leaf = self.leaf_size(triangles.len());
        // Ascending, as `small` is (a parallel filter keeps the order).
        let rest: Vec<u32> = (0..triangles.len() as u32)
            .into_par_iter()
            .filter(|i| small.binary_search(i).is_err())
            .collect();
        let (a, b) = rayon::join(
            || build::build_subset(triangles, small.to_vec(), leaf),
            || build::build_subset(triangles, rest, leaf),
        );
        let (joined, rest_root) = build::graft(a, b);
        (joined.nodes, joined.order, joined.depth, rest_root)
    }
}

/// Triangles in leaf order and the tree over them (empty for a flat scene).
#[derive(Clone, Debug)]
pub struct Accel {
    pub tris: TriangleSoa,
    pub nodes: Vec<Node>,
    /// Depth of the tree (1 for a single leaf, 0 when flat); sizes the traversal stack.
    pub depth: usize,
    /// The cut-out triangles (`map_d`), when some are: the kernels alpha-test their hits.
    pub cutouts: Option<Box<cutout::Cutouts>>,
    /// For a tree built split ([`Accel::build_split`]): the node whose subtree holds every
    /// triangle but the small set, where shadow traversals that checked the small set
    /// through their own trees start.
    pub rest_root: Option<u32>,
    /// For a tree traced only from one point (a light's occluders): what the common-origin
    /// traversal would compute per packet from that point, computed once
    /// ([`from_point::PointTables`]).
    pub from_point: Option<Box<from_point::PointTables>>,
}

impl Accel {
    /// The tree over `triangles` (with their material ids), leaving out those beyond
    /// `scene::MAX_COORDINATE` (as the reference does); `TriangleSoa::source` keeps the
    /// indices into `triangles`.
    pub fn build(triangles: &[[Vec3; 3]], materials: &[u32], options: AccelOptions) -> Self {
        let kept: Vec<u32> = (0..triangles.len() as u32)
            .filter(|&i| crate::scene::in_range(&triangles[i as usize]))
            .collect();
        if kept.len() <= options.flat_max || kept.is_empty() {
            return Accel {
                tris: TriangleSoa::gather(triangles, materials, &kept),
                nodes: Vec::new(),
                depth: 0,
                cutouts: None,
                rest_root: None,
                from_point: None,
            };
        }
        let subset: Vec<[Vec3; 3]>;
        let build_over = if kept.len() == triangles.len() {
            triangles
        } else {
            subset = kept.iter().map(|&i| triangles[i as usize]).collect();
            &subset
        };
        let (nodes, order, depth) = options.tree(build_over);
        let order: Vec<u32> = order.iter().map(|&j| kept[j as usize]).collect();
        Accel {
            tris: TriangleSoa::gather(triangles, materials, &order),
            nodes,
            depth,
            cutouts: None,
            rest_root: None,
            from_point: None,
        }
    }

    /// [`Accel::build`] of an owned triangle list, with the same result: the list is
    /// consumed while the triangle arrays are written ([`TriangleSoa::from_owned`]), so a
    /// large mesh does not exist twice. (Triangles beyond the coordinate limit are copied
    /// out first, as `build` does; only such scenes hold both for a moment.)
    pub fn build_owned(
        triangles: Vec<[Vec3; 3]>,
        materials: Vec<u32>,
        options: AccelOptions,
    ) -> Self {
        let all_kept = triangles.par_iter().all(crate::scene::in_range);
        if !all_kept || triangles.len() <= options.flat_max {
            return Self::build(&triangles, &materials, options);
        }
        let (nodes, order, depth) = options.tree(&triangles);
        Accel {
            tris: TriangleSoa::from_owned(triangles, materials, order),
            nodes,
            depth,
            cutouts: None,
            rest_root: None,
            from_point: None,
        }
    }

    /// The tree over `triangles` as a tree over the triangles `small` (sorted indices, at
    /// least one, not all) with a tree over the rest grafted into it below the deepest node
    /// whose box holds the rest's (`build::graft`); the rest's root is [`Accel::rest_root`].
    /// Nearest hits traverse the whole tree; a light whose possible occluders among `small`
    /// have a tree of their own traces its shadow rays through that tree and then the rest's
    /// subtree only. Every triangle must be within the coordinate
    /// limit (`scene::in_range`) and `options` must ask for our builder.
    pub fn build_split(
        triangles: &[[Vec3; 3]],
        materials: &[u32],
        options: AccelOptions,
        small: &[u32],
    ) -> Self {
        let (nodes, order, depth, rest_root) = options.split_tree(triangles, small);
        Accel {
            tris: TriangleSoa::gather(triangles, materials, &order),
            nodes,
            depth,
            cutouts: None,
            rest_root: Some(rest_root),
            from_point: None,
        }
    }

    /// [`Accel::build_split`] of an owned triangle list (consumed as in
    /// [`Accel::build_owned`]).
    pub fn build_owned_split(
        triangles: Vec<[Vec3; 3]>,
        materials: Vec<u32>,
        options: AccelOptions,
        small: &[u32],
    ) -> Self {
        let (nodes, order, depth, rest_root) = options.split_tree(&triangles, small);
        Accel {
            tris: TriangleSoa::from_owned(triangles, materials, order),
            nodes,
            depth,
            cutouts: None,
            rest_root: Some(rest_root),
            from_point: None,
        }
    }

    /// Bytes of triangle and node data (and cut-out tests).
    pub fn bytes(&self) -> usize {
        self.tris.bytes()
            + self.nodes.len() * std::mem::size_of::<Node>()
            + self.cutouts.as_ref().map_or(0, |c| c.bytes())
            + self.from_point.as_ref().map_or(0, |t| t.bytes())
    }
}

/// A batch of rays, one coordinate per array. The arrays are storage that only grows: the
/// batch holds `len` rays followed by padding rays up to a whole number of packets
/// (`padded_len`), and nothing past that is read. Rays are written by index into
/// [`RaySoa::slices`] between [`RaySoa::reset`] and [`RaySoa::finish`]: no pushes (and so no
/// capacity checks or reloads after a possible reallocation) in the hot loops, no clearing.
#[derive(Clone, Debug, Default)]
pub struct RaySoa {
    pub o: [Vec<f32>; 3],
    pub d: [Vec<f32>; 3],
    pub t_max: Vec<f32>,
    len: usize,
    padded: usize,
}

impl RaySoa {
    /// Makes room for up to `n` rays padded to a multiple of `lanes`; the batch is empty
    /// until [`RaySoa::finish`].
    pub fn reset(&mut self, n: usize, lanes: usize) {
        let cap = n.next_multiple_of(lanes);
        for a in self.o.iter_mut().chain(self.d.iter_mut()) {
            if a.len() < cap {
                a.resize(cap, 0.0);
            }
        }
        if self.t_max.len() < cap {
            self.t_max.resize(cap, 0.0);
        }
        self.len = 0;
        self.padded = 0;
    }

    /// The arrays as slices, for writing rays by index after [`RaySoa::reset`].
    pub fn slices(&mut self) -> RaySlices<'_> {
        let [ox, oy, oz] = &mut self.o;
        let [dx, dy, dz] = &mut self.d;
        RaySlices {
            o: [ox, oy, oz],
            d: [dx, dy, dz],
            t_max: &mut self.t_max,
        }
    }

    /// Declares rays `0..len` written and pads to a multiple of `lanes` with rays of
    /// `t_max = 0`, which the kernels treat as inactive.
    pub fn finish(&mut self, len: usize, lanes: usize) {
        let padded = len.next_multiple_of(lanes);
        self.reset(padded, lanes);
        for i in len..padded {
            for k in 0..3 {
                self.o[k][i] = 0.0;
                self.d[k][i] = if k == 2 { 1.0 } else { 0.0 };
            }
            self.t_max[i] = 0.0;
        }
        self.len = len;
        self.padded = padded;
    }

    /// Rays in the batch.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rays plus padding: a multiple of the packet width it was finished for.
    pub fn padded_len(&self) -> usize {
        self.padded
    }

    pub fn origin(&self, i: usize) -> Vec3 {
        Vec3::new(self.o[0][i], self.o[1][i], self.o[2][i])
    }

    pub fn dir(&self, i: usize) -> Vec3 {
        Vec3::new(self.d[0][i], self.d[1][i], self.d[2][i])
    }
}

/// Mutable views of a [`RaySoa`]'s arrays.
pub struct RaySlices<'a> {
    pub o: [&'a mut [f32]; 3],
    pub d: [&'a mut [f32]; 3],
    pub t_max: &'a mut [f32],
}

impl<'a> RaySlices<'a> {
    /// The first `n` rays of every array (all at least that long): a loop that writes ray
    /// `i` then makes one bounds check for all seven arrays, since their lengths are one value.
    #[inline(always)]
    pub fn cut(self, n: usize) -> RaySlices<'a> {
        let RaySlices {
            o: [ox, oy, oz],
            d: [dx, dy, dz],
            t_max,
        } = self;
        RaySlices {
            o: [&mut ox[..n], &mut oy[..n], &mut oz[..n]],
            d: [&mut dx[..n], &mut dy[..n], &mut dz[..n]],
            t_max: &mut t_max[..n],
        }
    }

    /// The most rays every array has room for.
    #[inline(always)]
    pub fn room(&self) -> usize {
        self.o
            .iter()
            .chain(&self.d)
            .fold(self.t_max.len(), |n, a| n.min(a.len()))
    }

    #[inline(always)]
    pub fn set(&mut self, i: usize, o: Vec3, d: Vec3, t_max: f32) {
        for k in 0..3 {
            self.o[k][i] = o[k];
            self.d[k][i] = d[k];
        }
        self.t_max[i] = t_max;
    }
}

/// Nearest hits of a batch: distance and triangle (leaf-order index, [`NO_HIT`] on a miss).
#[derive(Clone, Debug, Default)]
pub struct HitSoa {
    pub t: Vec<f32>,
    pub tri: Vec<u32>,
}

impl HitSoa {
    /// Room for `n` hits; the kernels write every one, so old values are not cleared.
    pub fn ensure(&mut self, n: usize) {
        if self.t.len() < n {
            self.t.resize(n, f32::INFINITY);
            self.tri.resize(n, NO_HIT);
        }
    }
}
