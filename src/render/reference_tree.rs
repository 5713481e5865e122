//! The reference renderer's BVH: the plainest tree that is obviously right, in obvhs's
//! [`Bvh2`] layout so obvhs's own single-ray traversal walks it.
//!
//! Top down: a range's box is the union of its (padded) triangle boxes; a range of at most
//! `LEAF_SIZE` triangles is a leaf; a larger one is split at the median centroid of its
//! widest centroid axis (`select_nth_unstable`, ties broken by position), so every level halves
//! the ranges and the build is O(n log n) for any input, copies of one triangle included.
//! Nothing here is shared with the packet engine's builder.

use obvhs::{aabb::Aabb, bvh2::Bvh2, bvh2::node::Bvh2Node};

/// Most triangles in one leaf.
const LEAF_SIZE: usize = 4;

/// The tree over `boxes` (one per triangle; `Bvh2::primitive_indices` maps leaf slots back).
pub fn median_split_tree(boxes: &[Aabb]) -> Bvh2 {
    let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
    let mut nodes = vec![Bvh2Node::default()];
    let mut depth = 1;
    // (range of `order`, node index, depth)
    let mut work = vec![(0..order.len(), 0usize, 1usize)];
    while let Some((range, node, d)) = work.pop() {
        depth = depth.max(d);
        let slice = &mut order[range.clone()];
        let mut bounds = Aabb::empty();
        let mut centroids = Aabb::empty();
        for &i in slice.iter() {
            let b = &boxes[i as usize];
            bounds = bounds.union(b);
            centroids.extend(b.center());
        }
        if slice.len() <= LEAF_SIZE {
            nodes[node] = Bvh2Node::new(bounds, slice.len() as u32, range.start as u32);
            continue;
        }
        let axis = centroids.diagonal().max_position();
        let mid = slice.len() / 2;
        slice.select_nth_unstable_by(mid, |&a, &b| {
            let (ca, cb) = (boxes[a as usize].center(), boxes[b as usize].center());
            ca[axis].total_cmp(&cb[axis])
        });
        let first = nodes.len();
        nodes.push(Bvh2Node::default());
        nodes.push(Bvh2Node::default());
        nodes[node] = Bvh2Node::new(bounds, 0, first as u32);
        work.push((range.start..range.start + mid, first, d + 1));
        work.push((range.start + mid..range.end, first + 1, d + 1));
    }
    Bvh2 {
        nodes,
        primitive_indices: order,
        max_depth: depth.max(obvhs::bvh2::DEFAULT_MAX_STACK_DEPTH),
        ..Bvh2::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    /// Every triangle in exactly one leaf, every node box holding what is below it.
    /// Returns the depth.
    fn check(boxes: &[Aabb], bvh: &Bvh2) -> usize {
        let mut seen = vec![false; boxes.len()];
        let mut depth = 0;
        let mut stack = vec![(0usize, 1usize)];
        let holds = |outer: &Aabb, inner: &Aabb| {
            outer.min.cmple(inner.min).all() && outer.max.cmpge(inner.max).all()
        };
        while let Some((i, d)) = stack.pop() {
            depth = depth.max(d);
            let n = &bvh.nodes[i];
            if n.prim_count > 0 {
                for k in n.first_index..n.first_index + n.prim_count {
                    let t = bvh.primitive_indices[k as usize] as usize;
                    assert!(!seen[t]);
                    seen[t] = true;
                    assert!(holds(&n.aabb, &boxes[t]));
                }
            } else {
                for c in [n.first_index as usize, n.first_index as usize + 1] {
                    assert!(holds(&n.aabb, &bvh.nodes[c].aabb));
                    stack.push((c, d + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
        depth
    }

    #[test]
    fn median_tree_holds_every_triangle_once() {
        let grid: Vec<Aabb> = (0..1000)
            .map(|i| {
                let p = Vec3A::new((i % 10) as f32, (i / 10 % 10) as f32, (i / 100) as f32);
                Aabb::new(p, p + 0.5)
            })
            .collect();
        check(&grid, &median_split_tree(&grid));
        // Copies of one box: halved by position, log₂ n deep.
        let copies = vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 100_000];
        let depth = check(&copies, &median_split_tree(&copies));
        assert!(depth <= 16, "{depth}"); // ⌈log₂(100 000 / 4)⌉ + 1
    }
}
