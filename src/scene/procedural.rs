//! Meshes generated in code, for tests and benchmarks that need many triangles without files:
//! a closed UV sphere with shared vertices (watertight by construction: neighbouring triangles
//! use bit-identical vertex coordinates).

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

/// A closed UV sphere of `rings` latitude bands and `segments` longitude bands:
/// `2 * segments * (rings - 1)` triangles, counter-clockwise seen from outside.
pub fn uv_sphere(centre: Vec3, radius: f32, rings: u32, segments: u32) -> Vec<[Vec3; 3]> {
    assert!(
        rings >= 2 && segments >= 3,
        "a sphere needs at least 2 rings and 3 segments"
    );
    let c = centre.as_dvec3();
    let r = radius as f64;
    // Vertex (i, j): ring i in 0..=rings (0 = north pole), segment j (wrapping).
    let vertex = |i: u32, j: u32| -> Vec3 {
        if i == 0 {
            return (c + DVec3::Y * r).as_vec3();
        }
        if i == rings {
            return (c - DVec3::Y * r).as_vec3();
        }
        let theta = PI * i as f64 / rings as f64;
        let phi = 2.0 * PI * (j % segments) as f64 / segments as f64;
        (c + DVec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            -theta.sin() * phi.sin(),
        ) * r)
            .as_vec3()
    };
    let mut tris = Vec::with_capacity(2 * (segments * (rings - 1)) as usize);
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (vertex(i, j), vertex(i, j + 1));
            let (d, e) = (vertex(i + 1, j), vertex(i + 1, j + 1));
            if i != 0 {
                tris.push([a, d, b]);
            }
            if i != rings - 1 {
                tris.push([b, d, e]);
            }
        }
    }
    tris
}

/// The radius of the largest ball centred on the sphere's centre inside the tessellation
/// (every face is at least this far from the centre), for the same `rings` and `segments`.
pub fn uv_sphere_inner_radius(radius: f32, rings: u32, segments: u32) -> f64 {
    // A face's plane lies within the chord sagitta of both the latitude and longitude steps.
    let lat = (PI / rings as f64).cos();
    let lon = (PI / segments as f64).cos();
    radius as f64 * lat * lon
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_is_closed_and_outward() {
        let tris = uv_sphere(Vec3::new(1.0, 2.0, 3.0), 2.0, 8, 12);
        assert_eq!(tris.len(), 2 * 12 * 7);
        // Closed: every undirected edge is used by exactly two triangles, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for t in &tris {
            for k in 0..3 {
                let (a, b) = (
                    t[k].to_array().map(f32::to_bits),
                    t[(k + 1) % 3].to_array().map(f32::to_bits),
                );
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "directed edge used twice");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge without its twin");
        }
        for t in &tris {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let mid = (t[0] + t[1] + t[2]) / 3.0 - Vec3::new(1.0, 2.0, 3.0);
            assert!(n.dot(mid) > 0.0, "inward face");
        }
    }
}
