//! Closed convex solids among a scene's triangles: the boxes, cubes and prisms of a furnished
//! room, found so that a light's shadow rays can skip their far sides (`occluders`).
//!
//! A solid here is a set of opaque triangles, connected through shared edges, that is
//!
//! - closed and consistently wound: every edge a → b of one triangle is the edge b → a of
//!   exactly one other, and no edge a → b occurs twice (vertices compared by their exact
//!   f32 coordinates, so a mesh whose faces do not share vertex positions is not closed);
//! - convex with its normals outward: every vertex of the set lies behind or on the plane of
//!   every one of its triangles, within `tol` (f32 rounding of rotated vertices puts the
//!   fourth corner of a quad a few 1e-8 of the scene's size off its partner's plane).
//!
//! Such a surface is the boundary of a convex body, covered once. A segment from a point
//! outside the body that crosses one of the triangles whose plane has that point behind it
//! (an exit face) was inside the body just before, so it entered the body earlier, through a
//! triangle whose plane has the point in front (an entry face): for occlusion from that
//! point, the entry faces alone give the same answer as the whole solid.
//!
//! Triangles enter as the scene's list; solids leave as lists of indices into it, each with
//! the unit normals (f64) of its triangles. Cut-out triangles (alpha-tested) are not opaque:
//! a ray can pass through them, so no solid contains one.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

/// Largest component checked for convexity (the check is triangles × vertices).
const MAX_SOLID_TRIANGLES: usize = 4096;

/// One closed convex solid: its triangles (indices into the scene's list), each with its
/// first vertex and outward unit normal.
#[derive(Clone, Debug)]
pub struct ConvexSolid {
    pub triangles: Vec<u32>,
    pub planes: Vec<(DVec3, DVec3)>,
}

impl ConvexSolid {
    /// Signed distance of `p` from each triangle's plane (positive in front).
    pub fn distances(&self, p: DVec3) -> impl Iterator<Item = f64> + '_ {
        self.planes.iter().map(move |&(a, n)| n.dot(p - a))
    }
}

/// A vertex by its exact coordinates (−0 and +0 as one).
fn key(v: Vec3) -> [u32; 3] {
    (v + Vec3::ZERO).to_array().map(f32::to_bits)
}

/// The closed convex solids among `triangles` (those for which `opaque` holds), within
/// `tol` of convex.
pub fn convex_solids(
    triangles: &[[Vec3; 3]],
    opaque: impl Fn(usize) -> bool,
    tol: f64,
) -> Vec<ConvexSolid> {
    let n = triangles.len();
    let keys: Vec<[[u32; 3]; 3]> = triangles.iter().map(|t| t.map(key)).collect();
    let candidate = |i: usize| {
        opaque(i)
            && keys[i][0] != keys[i][1]
            && keys[i][1] != keys[i][2]
            && keys[i][2] != keys[i][0]
    };
    // Directed edges of the candidates; a triangle is `open` when one of its edges is shared
    // wrongly (twice in one direction, or not at all the other way).
    let mut edges: HashMap<([u32; 3], [u32; 3]), u32> = HashMap::new();
    let mut open = vec![false; n];
    for (i, k) in keys.iter().enumerate().filter(|&(i, _)| candidate(i)) {
        for c in 0..3 {
            if let Some(j) = edges.insert((k[c], k[(c + 1) % 3]), i as u32) {
                open[i] = true;
                open[j as usize] = true;
            }
        }
    }
    // Components through shared edges (union-find, paths halved).
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    }
    for (i, k) in keys.iter().enumerate().filter(|&(i, _)| candidate(i)) {
        for c in 0..3 {
            match edges.get(&(k[(c + 1) % 3], k[c])) {
                Some(&j) => {
                    let (a, b) = (root(&mut parent, i as u32), root(&mut parent, j));
                    parent[a as usize] = b;
                }
                None => open[i] = true,
            }
        }
    }
    let mut components: HashMap<u32, Vec<u32>> = HashMap::new();
    for i in (0..n).filter(|&i| candidate(i)) {
        let r = root(&mut parent, i as u32);
        components.entry(r).or_default().push(i as u32);
    }
    let mut solids: Vec<ConvexSolid> = components
        .into_values()
        .filter(|c| c.len() >= 4 && c.len() <= MAX_SOLID_TRIANGLES)
        .filter(|c| c.iter().all(|&i| !open[i as usize]))
        .filter_map(|c| convex(triangles, c, tol))
        .collect();
    solids.sort_by_key(|s| s.triangles[0]);
    solids
}

/// `component` as a solid if every one of its vertices lies behind or on (within `tol`) the
/// plane of every one of its triangles, each of which has an area.
fn convex(triangles: &[[Vec3; 3]], component: Vec<u32>, tol: f64) -> Option<ConvexSolid> {
    if !component
        .iter()
        .all(|&i| triangles[i as usize].iter().all(|v| v.is_finite()))
    {
        return None;
    }
    let mut planes = Vec::with_capacity(component.len());
    for &i in &component {
        let v = triangles[i as usize].map(|p| p.as_dvec3());
        let n = (v[1] - v[0]).cross(v[2] - v[0]).try_normalize()?;
        planes.push((v[0], n));
    }
    let mut vertices: Vec<DVec3> = component
        .iter()
        .flat_map(|&i| triangles[i as usize].map(|p| p.as_dvec3()))
        .collect();
    vertices.sort_by(|a, b| {
        (a.x.total_cmp(&b.x))
            .then(a.y.total_cmp(&b.y))
            .then(a.z.total_cmp(&b.z))
    });
    vertices.dedup();
    let convex = planes
        .iter()
        .all(|&(a, n)| vertices.iter().all(|&v| n.dot(v - a) <= tol));
    convex.then_some(ConvexSolid {
        triangles: component,
        planes,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The 12 triangles of the axis-aligned box [lo, hi], wound outward.
    pub fn cuboid(lo: Vec3, hi: Vec3) -> Vec<[Vec3; 3]> {
        let c = |i: usize| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        // Each face's corners counter-clockwise seen from outside.
        let faces = [
            [0, 4, 6, 2], // x = lo
            [1, 3, 7, 5], // x = hi
            [0, 1, 5, 4], // y = lo
            [2, 6, 7, 3], // y = hi
            [0, 2, 3, 1], // z = lo
            [4, 5, 7, 6], // z = hi
        ];
        faces
            .iter()
            .flat_map(|f| [[c(f[0]), c(f[1]), c(f[2])], [c(f[0]), c(f[2]), c(f[3])]])
            .collect()
    }

    #[test]
    fn a_box_is_a_solid_with_outward_normals() {
        let tris = cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        let solids = convex_solids(&tris, |_| true, 1e-9);
        assert_eq!(solids.len(), 1);
        assert_eq!(solids[0].triangles, (0..12).collect::<Vec<_>>());
        let centre = DVec3::new(0.5, 1.0, 1.5);
        assert!(solids[0].distances(centre).all(|d| d < 0.0));
    }

    #[test]
    fn open_inverted_cut_out_or_concave_sets_are_not_solids() {
        let tris = cuboid(Vec3::ZERO, Vec3::ONE);
        // A missing face.
        assert!(convex_solids(&tris[..10], |_| true, 1e-9).is_empty());
        // Wound inward (a room seen from inside).
        let inward: Vec<_> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert!(convex_solids(&inward, |_| true, 1e-9).is_empty());
        // One cut-out face.
        assert!(convex_solids(&tris, |i| i != 3, 1e-9).is_empty());
        // A face wound the wrong way: two edges used twice in one direction.
        let mut flipped = tris.clone();
        flipped[5] = [tris[5][0], tris[5][2], tris[5][1]];
        assert!(convex_solids(&flipped, |_| true, 1e-9).is_empty());
        // A dent: the top face's quad lowered in its middle by splitting it into four
        // triangles around a centre vertex below the top.
        let mut dented = tris[..6].to_vec();
        dented.extend_from_slice(&tris[8..]);
        let [a, b, c, d] = [tris[6][0], tris[6][1], tris[6][2], tris[7][2]];
        let m = Vec3::new(0.5, 0.9, 0.5);
        dented.extend([[a, b, m], [b, c, m], [c, d, m], [d, a, m]]);
        assert_eq!(convex_solids(&dented, |_| true, 1e-9).len(), 0);
        // A non-finite vertex: no solid (and no panic).
        let mut broken = tris.clone();
        broken[0][0] = Vec3::new(f32::NAN, 0.0, 0.0);
        broken[3][1] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert!(convex_solids(&broken, |_| true, 1e-9).is_empty());
        // The same centre vertex raised: convex again.
        let m = Vec3::new(0.5, 1.1, 0.5);
        dented.truncate(10);
        dented.extend([[a, b, m], [b, c, m], [c, d, m], [d, a, m]]);
        assert_eq!(convex_solids(&dented, |_| true, 1e-9).len(), 1);
    }

    #[test]
    fn boxes_apart_are_two_solids_boxes_sharing_a_face_none() {
        let mut tris = cuboid(Vec3::ZERO, Vec3::ONE);
        tris.extend(cuboid(Vec3::new(2.0, 0.0, 0.0), Vec3::new(3.0, 1.0, 1.0)));
        let solids = convex_solids(&tris, |_| true, 1e-9);
        assert_eq!(solids.len(), 2);
        assert_eq!(solids[1].triangles, (12..24).collect::<Vec<_>>());
        // Sharing the face x = 1, corners and diagonal: edges then occur twice in one
        // direction, and neither box counts (conservative: all their faces stay occluders).
        let mut tris = cuboid(Vec3::ZERO, Vec3::ONE);
        tris.extend(cuboid(Vec3::new(1.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 1.0)));
        assert!(convex_solids(&tris, |_| true, 1e-9).is_empty());
    }
}
