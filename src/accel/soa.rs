//! Triangles as structure-of-arrays, in BVH leaf order: each coordinate of the first vertex
//! and of the two edges in its own array, so the leaf loop reads a few contiguous floats per
//! triangle and broadcasts them to every lane of a packet.

use glam::Vec3;
use rayon::prelude::*;

/// How many f32 epsilons of rounding the packet kernel's edge tests allow for (see
/// `packet::intersect`).
pub const EDGE_TOLERANCE_ULPS: f32 = 2.0;

/// Triangles for the packet kernels. Index `i` here is the `i`-th triangle in leaf order;
/// `source[i]` is its index in `Scene::triangles`.
#[derive(Clone, Debug, Default)]
pub struct TriangleSoa {
    pub v0: [Vec<f32>; 3],
    pub e1: [Vec<f32>; 3],
    pub e2: [Vec<f32>; 3],
    /// Unit geometric normal by winding, (e1 × e2) normalised, for shading.
    pub normal: [Vec<f32>; 3],
    /// `EDGE_TOLERANCE_ULPS · ε · max(|e1|, |e2|)`: scaled per ray by |s| / |det| it bounds
    /// the rounding error of the f32 barycentrics (see `packet::intersect`).
    pub edge_tol: Vec<f32>,
    pub material: Vec<u32>,
    pub source: Vec<u32>,
}

impl TriangleSoa {
    /// The scene's triangles in the order `order` gives (indices into `triangles`), gathered
    /// in chunks on every core and joined in order.
    pub fn gather(triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) -> Self {
        const CHUNK: usize = 1 << 15;
        if order.len() <= CHUNK {
            return Self::gather_one(triangles, materials, order);
        }
        let parts: Vec<TriangleSoa> = order
            .par_chunks(CHUNK)
            .map(|c| Self::gather_one(triangles, materials, c))
            .collect();
        let mut s = TriangleSoa::default();
        s.reserve(order.len());
        for p in parts {
            for (a, b) in s.arrays_mut().into_iter().zip(p.arrays()) {
                a.extend_from_slice(b);
            }
            s.edge_tol.extend_from_slice(&p.edge_tol);
            s.material.extend_from_slice(&p.material);
            s.source.extend_from_slice(&p.source);
        }
        s
    }

    fn arrays_mut(&mut self) -> [&mut Vec<f32>; 12] {
        let [a, b, c] = &mut self.v0;
        let [d, e, f] = &mut self.e1;
        let [g, h, i] = &mut self.e2;
        let [j, k, l] = &mut self.normal;
        [a, b, c, d, e, f, g, h, i, j, k, l]
    }

    fn arrays(&self) -> [&Vec<f32>; 12] {
        let [a, b, c] = &self.v0;
        let [d, e, f] = &self.e1;
        let [g, h, i] = &self.e2;
        let [j, k, l] = &self.normal;
        [a, b, c, d, e, f, g, h, i, j, k, l]
    }

    fn reserve(&mut self, n: usize) {
        for a in self.arrays_mut() {
            a.reserve_exact(n);
        }
        self.edge_tol.reserve_exact(n);
        self.material.reserve_exact(n);
        self.source.reserve_exact(n);
    }

    fn gather_one(triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) -> Self {
        let mut s = TriangleSoa::default();
        s.reserve(order.len());
        for &i in order {
            let [a, b, c] = triangles[i as usize];
            // Edges in f64 then rounded once: the same inputs the reference rounds nowhere.
            let (a64, b64, c64) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
            let (e1, e2) = ((b64 - a64).as_vec3(), (c64 - a64).as_vec3());
            let normal = (b64 - a64).cross(c64 - a64).normalize_or_zero().as_vec3();
            for k in 0..3 {
                s.v0[k].push(a[k]);
                s.e1[k].push(e1[k]);
                s.e2[k].push(e2[k]);
                s.normal[k].push(normal[k]);
            }
            s.edge_tol
                .push(EDGE_TOLERANCE_ULPS * f32::EPSILON * e1.length().max(e2.length()));
            s.material.push(materials[i as usize]);
            s.source.push(i);
        }
        s
    }

    pub fn len(&self) -> usize {
        self.source.len()
    }

    pub fn is_empty(&self) -> bool {
        self.source.is_empty()
    }

    pub fn normal(&self, i: usize) -> Vec3 {
        Vec3::new(self.normal[0][i], self.normal[1][i], self.normal[2][i])
    }

    /// Bytes of triangle data (for the bytes-per-triangle figures in PERF.md).
    pub fn bytes(&self) -> usize {
        self.len() * (13 * 4 + 2 * 4)
    }
}
