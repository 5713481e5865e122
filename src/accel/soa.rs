//! Triangles as structure-of-arrays, in BVH leaf order: each coordinate of the first vertex
//! and of the two edges in its own array, so the leaf loop reads a few contiguous floats per
//! triangle and broadcasts them to every lane of a packet.
//!
//! Two ways in: [`TriangleSoa::gather`] reads a borrowed triangle list in the tree's order
//! (random reads, on every core); [`TriangleSoa::from_owned`] takes the list by value,
//! converts it block by block from its end, giving each converted block's memory back, and
//! then puts the arrays in the tree's order one at a time, so that the list and the arrays
//! never both exist whole (the peak of a large mesh is then about one copy of it, PERF.md).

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
    /// Unit geometric normals ([`TriangleSoa::normal`]), stored only for scenes of at most
    /// [`super::LARGE_SCENE`] triangles (empty arrays otherwise: 12 bytes a triangle only
    /// matter for large meshes).
    pub normal: [Vec<f32>; 3],
    /// `EDGE_TOLERANCE_ULPS · ε · max(|e1|, |e2|)`: scaled per ray by |s| / |det| it bounds
    /// the rounding error of the f32 barycentrics (see `packet::intersect`).
    pub edge_tol: Vec<f32>,
    pub material: Vec<u32>,
    pub source: Vec<u32>,
}

impl TriangleSoa {
    /// Arrays for `n` triangles (zeroed, so their pages are only touched when written).
    fn zeroed(n: usize, source: Vec<u32>, material: Vec<u32>) -> Self {
        let normals = if n <= super::LARGE_SCENE { n } else { 0 };
        TriangleSoa {
            v0: std::array::from_fn(|_| vec![0.0; n]),
            e1: std::array::from_fn(|_| vec![0.0; n]),
            e2: std::array::from_fn(|_| vec![0.0; n]),
            normal: std::array::from_fn(|_| vec![0.0; normals]),
            edge_tol: vec![0.0; n],
            material,
            source,
        }
    }

    /// The scene's triangles in the order `order` gives (indices into `triangles`), gathered
    /// on every core straight into the final arrays (each task fills the same range of every
    /// array, so nothing is copied twice and no array exists twice).
    pub fn gather(triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) -> Self {
        let material = order.iter().map(|&i| materials[i as usize]).collect();
        let mut s = Self::zeroed(order.len(), order.to_vec(), material);
        fill(s.slices(0..order.len()), 0, &|slot| {
            triangles[order[slot] as usize]
        });
        s
    }

    /// [`TriangleSoa::gather`] of an owned list, with the same result. The list is converted
    /// in its own order, block by block from its end, each block's memory returned once
    /// converted (`shrink_to_fit` of a large allocation unmaps its tail); then each array is
    /// put in `order` (a permutation of the indices) on its own, a gather on every core into
    /// a new array, so at most one extra array exists at a time.
    pub fn from_owned(mut triangles: Vec<[Vec3; 3]>, materials: Vec<u32>, order: Vec<u32>) -> Self {
        let n = order.len();
        assert!(triangles.len() == n && materials.len() == n);
        let mut s = Self::zeroed(n, Vec::new(), materials);
        const BLOCK: usize = 1 << 16;
        let mut end = n;
        while end > 0 {
            let start = end.saturating_sub(BLOCK);
            let block = &triangles[start..end];
            fill(s.slices(start..end), 0, &|slot| block[slot]);
            triangles.truncate(start);
            triangles.shrink_to_fit();
            end = start;
        }
        drop(triangles);
        let arrays =
            s.v0.iter_mut()
                .chain(&mut s.e1)
                .chain(&mut s.e2)
                .chain(&mut s.normal);
        for a in arrays.chain([&mut s.edge_tol]) {
            if !a.is_empty() {
                *a = in_order(a, &order);
            }
        }
        s.material = in_order(&s.material, &order);
        s.source = order;
        s
    }

    /// Mutable views of every per-triangle float array over `range`.
    fn slices(&mut self, range: std::ops::Range<usize>) -> SoaMut<'_> {
        let [a, b, c] = &mut self.v0;
        let [d, e, f] = &mut self.e1;
        let [g, h, i] = &mut self.e2;
        let normal = if self.normal[0].is_empty() {
            None
        } else {
            let [x, y, z] = &mut self.normal;
            Some([x, y, z].map(|v| &mut v[range.clone()]))
        };
        SoaMut {
            floats: [a, b, c, d, e, f, g, h, i, &mut self.edge_tol].map(|v| &mut v[range.clone()]),
            normal,
        }
    }

    pub fn len(&self) -> usize {
        self.source.len()
    }

    pub fn is_empty(&self) -> bool {
        self.source.is_empty()
    }

    /// Unit geometric normal by winding, (e1 × e2) normalised: stored (computed in f64 from
    /// the f32 edges and rounded once), or for large scenes computed at each call in f32,
    /// which can differ from the stored value in its last bits. Measured on the 1 M-triangle
    /// sphere, computing them costs nothing (stored normals rendered 2 % slower, their reads
    /// missing the cache); on the seed room, reading them is 11 % faster than computing them
    /// in f64, and f32 would change 13 pixels by one level (PERF.md, session 4).
    #[inline(always)]
    pub fn normal(&self, i: usize) -> Vec3 {
        if !self.normal[0].is_empty() {
            return Vec3::new(self.normal[0][i], self.normal[1][i], self.normal[2][i]);
        }
        let e1 = Vec3::new(self.e1[0][i], self.e1[1][i], self.e1[2][i]);
        let e2 = Vec3::new(self.e2[0][i], self.e2[1][i], self.e2[2][i]);
        e1.cross(e2).normalize_or_zero()
    }

    /// Bytes of triangle data (for the bytes-per-triangle figures in PERF.md).
    pub fn bytes(&self) -> usize {
        let floats = 10 + if self.normal[0].is_empty() { 0 } else { 3 };
        self.len() * (floats * 4 + 2 * 4)
    }
}

/// The unit normal of edges `e1`, `e2`, in f64, rounded once.
#[inline(always)]
fn edge_normal(e1: Vec3, e2: Vec3) -> Vec3 {
    e1.as_dvec3()
        .cross(e2.as_dvec3())
        .normalize_or_zero()
        .as_vec3()
}

/// `a` in `order`: element i is `a[order[i]]`, gathered on every core.
fn in_order<T: Copy + Send + Sync>(a: &[T], order: &[u32]) -> Vec<T> {
    order.par_iter().map(|&j| a[j as usize]).collect()
}

/// The float arrays of a [`TriangleSoa`] (v0, e1, e2 by coordinate, then the edge tolerance;
/// the normals when stored) over one range of triangles.
struct SoaMut<'a> {
    floats: [&'a mut [f32]; 10],
    normal: Option<[&'a mut [f32]; 3]>,
}

impl<'a> SoaMut<'a> {
    fn split_at(self, mid: usize) -> (SoaMut<'a>, SoaMut<'a>) {
        let split = |arrays: [&'a mut [f32]; 10]| {
            let mut left: [&'a mut [f32]; 10] = Default::default();
            let mut right: [&'a mut [f32]; 10] = Default::default();
            for (k, a) in arrays.into_iter().enumerate() {
                (left[k], right[k]) = a.split_at_mut(mid);
            }
            (left, right)
        };
        let (fl, fr) = split(self.floats);
        let (nl, nr) = match self.normal {
            Some([x, y, z]) => {
                let ((xl, xr), (yl, yr), (zl, zr)) = (
                    x.split_at_mut(mid),
                    y.split_at_mut(mid),
                    z.split_at_mut(mid),
                );
                (Some([xl, yl, zl]), Some([xr, yr, zr]))
            }
            None => (None, None),
        };
        (
            SoaMut {
                floats: fl,
                normal: nl,
            },
            SoaMut {
                floats: fr,
                normal: nr,
            },
        )
    }

    fn len(&self) -> usize {
        self.floats[0].len()
    }
}

/// Writes triangle `triangle(first + slot)` into slot `slot` of `dst` for every slot, halving
/// the range onto both threads of a join while it is large.
fn fill(dst: SoaMut<'_>, first: usize, triangle: &(dyn Fn(usize) -> [Vec3; 3] + Sync)) {
    const SEQUENTIAL: usize = 1 << 14;
    let n = dst.len();
    if n > SEQUENTIAL {
        let mid = n / 2;
        let (l, r) = dst.split_at(mid);
        rayon::join(
            || fill(l, first, triangle),
            || fill(r, first + mid, triangle),
        );
        return;
    }
    let SoaMut { floats, mut normal } = dst;
    for slot in 0..n {
        let [a, b, c] = triangle(first + slot);
        // Edges in f64 then rounded once: the same inputs the reference rounds nowhere.
        let (a64, b64, c64) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let (e1, e2) = ((b64 - a64).as_vec3(), (c64 - a64).as_vec3());
        for k in 0..3 {
            floats[k][slot] = a[k];
            floats[3 + k][slot] = e1[k];
            floats[6 + k][slot] = e2[k];
        }
        floats[9][slot] = EDGE_TOLERANCE_ULPS * f32::EPSILON * e1.length().max(e2.length());
        if let Some(nrm) = normal.as_mut() {
            let v = edge_normal(e1, e2);
            for k in 0..3 {
                nrm[k][slot] = v[k];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Triangles from a scrambled order: `from_owned` (conversion from the end in blocks, then
    /// each array put in order) must give exactly `gather`'s arrays, for a scene that stores its
    /// normals and for one that computes them.
    #[test]
    fn owned_conversion_equals_gather() {
        for n in [1usize, 7, 1000, super::super::LARGE_SCENE + 3000] {
            let triangles: Vec<[Vec3; 3]> = (0..n)
                .map(|i| {
                    let f = i as f32;
                    [
                        Vec3::new(f.sin() * 3.0, f * 0.001, (f * 0.7).cos()),
                        Vec3::new(f.cos() + 1.0, f * 0.002 + 0.1, f.sin() * 0.5),
                        Vec3::new(0.3 * f.sin(), 1.0 - f * 0.0001, f.cos() * 2.0),
                    ]
                })
                .collect();
            let materials: Vec<u32> = (0..n as u32).map(|i| i % 5).collect();
            // A scrambling permutation: multiply by a unit modulo n.
            let order: Vec<u32> = (0..n as u64)
                .map(|i| ((i * 7919 + 13) % n as u64) as u32)
                .collect();
            let mut check = order.clone();
            check.sort_unstable();
            assert!(check.iter().enumerate().all(|(i, &v)| i as u32 == v));
            let a = TriangleSoa::gather(&triangles, &materials, &order);
            let b = TriangleSoa::from_owned(triangles.clone(), materials.clone(), order.clone());
            assert_eq!(a.v0, b.v0);
            assert_eq!(a.e1, b.e1);
            assert_eq!(a.e2, b.e2);
            assert_eq!(a.normal, b.normal);
            assert_eq!(a.edge_tol, b.edge_tol);
            assert_eq!(a.material, b.material);
            assert_eq!(a.source, b.source);
            assert_eq!(a.normal[0].is_empty(), n > super::super::LARGE_SCENE);
            // Stored, a normal is the f64 rounding of the edges' cross product; computed (large
            // scenes), the f32 one, within a few ulps of it.
            for i in [0, n / 2, n - 1] {
                let [p, q, r] = triangles[order[i] as usize];
                let e1 = (q.as_dvec3() - p.as_dvec3()).as_vec3();
                let e2 = (r.as_dvec3() - p.as_dvec3()).as_vec3();
                let exact = edge_normal(e1, e2);
                if a.normal[0].is_empty() {
                    assert!((a.normal(i) - exact).abs().max_element() < 1e-6);
                } else {
                    assert_eq!(a.normal(i), exact);
                }
                assert_eq!(a.material[i], materials[order[i] as usize]);
            }
        }
    }
}
