//! Shading normals: a mesh's vertex normals, from its file (`vn`) or computed by smoothing
//! (`smooth = ANGLE`), as three unit vectors per triangle.
//!
//! Data enters as a loaded mesh's positions and triangles (and the file's normals and corner
//! indices) and leaves as `Vec<[Vec3; 3]>`, parallel to the triangles, or empty when the mesh
//! is flat: flat meshes, most large ones among them, store nothing. A triangle whose normals
//! are unusable gets [`FLAT`], which both engines read as "shade with the face normal".

use std::collections::HashMap;

use glam::{DMat3, DVec3, Vec3};
use rayon::prelude::*;

use super::obj_parse::NO_INDEX;

/// The normals of a triangle shaded with its face (geometric) normal.
pub const FLAT: [Vec3; 3] = [Vec3::ZERO; 3];

/// Whether a triangle's normals say "flat".
pub fn is_flat(n: &[Vec3; 3]) -> bool {
    n[0] == Vec3::ZERO
}

/// Largest smoothing angle in degrees (every pair of faces meets at no more than this).
pub const MAX_SMOOTH_ANGLE: f64 = 180.0;

/// The file's normals of every triangle, transformed by the mesh's linear map `m` (normals
/// transform by its inverse transpose) and normalised, and how many triangles fell back to
/// [`FLAT`]: a corner without a normal, an index out of range, a zero-length or non-finite
/// normal (before or after the transform).
pub fn file_normals(
    m: DMat3,
    normals: &[[f32; 3]],
    corners: &[[u32; 3]],
) -> (Vec<[Vec3; 3]>, usize) {
    let normal_map = m.inverse().transpose();
    let unit = |i: u32| -> Option<Vec3> {
        let n = *normals.get(i as usize).filter(|_| i != NO_INDEX)?;
        let n = normal_map * DVec3::from(n.map(f64::from));
        let len = n.length();
        (len.is_finite() && len > 0.0)
            .then(|| (n / len).as_vec3())
            .filter(|u| u.is_finite() && *u != Vec3::ZERO)
    };
    let out: Vec<[Vec3; 3]> = corners
        .par_iter()
        .map(|c| match (unit(c[0]), unit(c[1]), unit(c[2])) {
            (Some(a), Some(b), Some(c)) => [a, b, c],
            _ => FLAT,
        })
        .collect();
    let bad = out.par_iter().filter(|n| is_flat(n)).count();
    (out, bad)
}

/// Angle-weighted vertex normals with creases: at each corner, the normals of the faces
/// around its vertex that meet the corner's own face at no more than `angle_deg`, each
/// weighted by the face's angle at that vertex (Thürmer and Wüthrich's weighting, which does
/// not depend on how the faces around a vertex are triangulated). Faces meeting at more than
/// the angle keep a sharp crease. Vertices are shared by position (two indices at the same
/// point are one vertex, so meshes written as triangle soups smooth too). `angle_deg` 0 gives
/// an empty result (flat).
pub fn smooth_normals(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    angle_deg: f64,
) -> Vec<[Vec3; 3]> {
    if angle_deg <= 0.0 || triangles.is_empty() {
        return Vec::new();
    }
    // One id per distinct position.
    let mut ids: HashMap<[u64; 3], u32> = HashMap::with_capacity(positions.len());
    let welded: Vec<u32> = positions
        .iter()
        .map(|p| {
            let next = ids.len() as u32;
            *ids.entry(p.to_array().map(f64::to_bits)).or_insert(next)
        })
        .collect();
    let vertices = ids.len();
    drop(ids);
    let corner_vertex = |t: &[u32; 3], k: usize| welded[t[k] as usize] as usize;
    // Face normals and each corner's angle.
    let faces: Vec<(DVec3, [f64; 3])> = triangles
        .par_iter()
        .map(|t| {
            let p = t.map(|i| positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let angle = |k: usize| {
                let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                a.angle_between(b)
            };
            (n, [angle(0), angle(1), angle(2)])
        })
        .collect();
    // The faces around each vertex, as compressed rows.
    let mut start = vec![0u32; vertices + 1];
    for t in triangles {
        for k in 0..3 {
            start[corner_vertex(t, k) + 1] += 1;
        }
    }
    for v in 0..vertices {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut around = vec![(0u32, 0u8); start[vertices] as usize];
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let v = corner_vertex(t, k);
            around[fill[v] as usize] = (f as u32, k as u8);
            fill[v] += 1;
        }
    }
    drop(fill);
    // Cosine of the crease angle, a little lenient so that faces exactly at the angle join.
    let cos_limit = angle_deg.min(MAX_SMOOTH_ANGLE).to_radians().cos() - 1e-12;
    triangles
        .par_iter()
        .enumerate()
        .map(|(f, t)| {
            let own = faces[f].0;
            let mut out = FLAT;
            for (k, slot) in out.iter_mut().enumerate() {
                let v = corner_vertex(t, k);
                let mut sum = DVec3::ZERO;
                for &(g, corner) in &around[start[v] as usize..start[v + 1] as usize] {
                    let (n, angles) = faces[g as usize];
                    if n.dot(own) >= cos_limit {
                        sum += n * angles[corner as usize];
                    }
                }
                let n = sum.normalize_or_zero();
                *slot = if n == DVec3::ZERO { own } else { n }.as_vec3();
            }
            if out.iter().any(|n| *n == Vec3::ZERO || !n.is_finite()) {
                FLAT
            } else {
                out
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube as 12 triangles over 8 shared vertices, wound outwards.
    fn cube() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, (i >> 1 & 1) as f64, (i >> 2 & 1) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = 0, normal -z
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (p, t)
    }

    #[test]
    fn creases_keep_a_cube_sharp_and_a_wide_angle_rounds_it() {
        let (p, t) = cube();
        let sharp = smooth_normals(&p, &t, 60.0);
        for (tri, n) in t.iter().zip(&sharp) {
            let c = tri.map(|i| p[i as usize]);
            let face = (c[1] - c[0]).cross(c[2] - c[0]).normalize().as_vec3();
            for v in n {
                assert!((*v - face).length() < 1e-6, "{v} against the face's {face}");
            }
        }
        // At 100 degrees the three faces at a corner join, each by its angle (90° per face
        // at every cube corner: the two triangles of a face share it), so the corner normal is
        // the diagonal.
        let round = smooth_normals(&p, &t, 100.0);
        let corner = round[0][0]; // vertex 0 = the origin
        let diagonal = Vec3::splat(-1.0).normalize();
        assert!((corner - diagonal).length() < 1e-6, "{corner}");
        assert!(smooth_normals(&p, &t, 0.0).is_empty());
    }

    #[test]
    fn soups_weld_by_position() {
        // Two triangles of a folded strip written without shared indices.
        let p = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::X,
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::Y,
        ];
        let t = vec![[0, 1, 2], [3, 4, 5]];
        let n = smooth_normals(&p, &t, 89.0);
        // The shared edge's corners have the same normal on both triangles.
        assert!((n[0][1] - n[1][0]).length() < 1e-7);
        assert!((n[0][2] - n[1][2]).length() < 1e-7);
        assert!(
            (n[0][1] - n[0][0]).length() > 0.1,
            "the unshared corner keeps its face's"
        );
    }

    #[test]
    fn unusable_file_normals_fall_back_to_flat() {
        let normals = [
            [0.0, 0.0, 2.0],
            [0.0, 0.0, 0.0],
            [f32::NAN, 0.0, 1.0],
            [1.0, 0.0, 0.0],
        ];
        let corners = [[0, 3, 0], [0, 1, 0], [0, 2, 0], [0, 9, 0], [0, NO_INDEX, 0]];
        let (n, bad) = file_normals(DMat3::IDENTITY, &normals, &corners);
        assert_eq!(bad, 4);
        assert_eq!(n[0], [Vec3::Z, Vec3::X, Vec3::Z]);
        assert!(n[1..].iter().all(is_flat));
        // A non-uniform scale tilts normals by the inverse transpose.
        let squash = DMat3::from_diagonal(DVec3::new(2.0, 1.0, 1.0));
        let (n, _) = file_normals(squash, &[[1.0, 1.0, 0.0]], &[[0, 0, 0]]);
        let want = Vec3::new(0.5, 1.0, 0.0).normalize();
        assert!((n[0][0] - want).length() < 1e-6, "{}", n[0][0]);
    }
}
