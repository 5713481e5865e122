//! The packet engine's BVH nodes: depth-first, the two children of a node adjacent, leaves
//! pointing at contiguous `TriangleSoa` ranges, and each inner node marked with the axis that
//! orders its children. Built by our binned SAH builder ([`super::build`], the default), or
//! for comparison by one of obvhs's PLOC presets and then flattened into this layout.

use std::time::Duration;

use glam::Vec3;
use obvhs::{BvhBuildParams, aabb::Aabb, bvh2::builder::build_bvh2_from_tris, triangle::Triangle};

/// One node, 32 bytes. A leaf (`count > 0`) holds triangles `first..first + count` of the
/// SoA; an inner node (`count == 0`) has children `first` and `first + 1`, and `axis` says
/// along which axis the first child lies on the negative side (so a ray with a positive
/// direction there visits it first).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Node {
    pub min: [f32; 3],
    pub first: u32,
    pub max: [f32; 3],
    pub count: u16,
    pub axis: u8,
    /// The box equals the parent's: testing it cannot reject a lane the parent's test let
    /// through (the room's walls, peeled off one by one at the top of the seed room's tree,
    /// leave a chain of such nodes), so traversal skips the test.
    pub same_box_as_parent: bool,
}

/// Which builder: our binned SAH (the default: bounded cost on any input, PERF.md), or one of
/// obvhs's PLOC presets, kept for comparison (their cost grows as n² on meshes of coincident
/// triangles).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BuildQuality {
    #[default]
    Sah,
    Fastest,
    VeryFast,
    Fast,
    Medium,
    Slow,
}

impl BuildQuality {
    fn params(self) -> BvhBuildParams {
        match self {
            BuildQuality::Fastest => BvhBuildParams::fastest_build(),
            BuildQuality::VeryFast => BvhBuildParams::very_fast_build(),
            BuildQuality::Fast => BvhBuildParams::fast_build(),
            BuildQuality::Medium | BuildQuality::Sah => BvhBuildParams::medium_build(),
            BuildQuality::Slow => BvhBuildParams::slow_build(),
        }
    }
}

/// Builds the tree; returns the nodes, the triangle order its leaves index and the depth.
pub fn build(
    triangles: &[[Vec3; 3]],
    quality: BuildQuality,
    max_leaf: u32,
) -> (Vec<Node>, Vec<u32>, usize) {
    if quality == BuildQuality::Sah {
        let built = super::build::build(triangles, max_leaf);
        return (built.nodes, built.order, built.depth);
    }
    let tris: Vec<Triangle> = triangles
        .iter()
        .map(|t| Triangle {
            v0: t[0].into(),
            v1: t[1].into(),
            v2: t[2].into(),
        })
        .collect();
    let mut params = quality.params();
    params.max_prims_per_leaf = max_leaf.clamp(1, 255);
    let bvh = build_bvh2_from_tris(&tris, params, &mut Duration::default());

    let mut nodes: Vec<Node> = Vec::with_capacity(bvh.nodes.len());
    let mut order: Vec<u32> = Vec::with_capacity(triangles.len());
    let mut max_depth = 0;
    // Iterative depth-first copy: (source node, destination slot, depth, parent box).
    nodes.push(Node::default());
    let mut work = vec![(0usize, 0usize, 1usize, None)];
    while let Some((src, dst, depth, parent)) = work.pop() {
        max_depth = max_depth.max(depth);
        let n = &bvh.nodes[src];
        let (min, max) = (n.aabb.min, n.aabb.max);
        let same_box_as_parent = parent == Some((min, max));
        if n.is_leaf() {
            let first = order.len() as u32;
            for k in n.first_index..n.first_index + n.prim_count {
                order.push(bvh.primitive_indices[k as usize]);
            }
            nodes[dst] = Node {
                min: min.into(),
                first,
                max: max.into(),
                count: n.prim_count as u16,
                axis: 0,
                same_box_as_parent,
            };
        } else {
            let (l, r) = (n.first_index as usize, n.first_index as usize + 1);
            let (lc, rc) = (centre(&bvh.nodes[l].aabb), centre(&bvh.nodes[r].aabb));
            let axis = (rc - lc).abs().max_position();
            // Put the child with the smaller centre on `axis` first.
            let (a, b) = if lc[axis] <= rc[axis] { (l, r) } else { (r, l) };
            let first = nodes.len();
            nodes.push(Node::default());
            nodes.push(Node::default());
            nodes[dst] = Node {
                min: min.into(),
                first: first as u32,
                max: max.into(),
                count: 0,
                axis: axis as u8,
                same_box_as_parent,
            };
            work.push((b, first + 1, depth + 1, Some((min, max))));
            work.push((a, first, depth + 1, Some((min, max))));
        }
    }
    (nodes, order, max_depth)
}

fn centre(b: &Aabb) -> Vec3 {
    ((b.min + b.max) * 0.5).into()
}
