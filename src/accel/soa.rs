//! Triangles in BVH leaf order, as parallel arrays: the geometry the kernels read at every
//! triangle test (first vertex, two edges, edge tolerance) as one 40-byte record per
//! triangle ([`TriGeom`]), and the data read once per hit (normals, material, source) each in
//! its own array.
//!
//! The packet kernels broadcast one triangle's ten numbers to every lane; read from ten
//! separate arrays, a leaf of four touched ten cache lines (and paid ten base loads and
//! bounds checks), read from records it touches three. On the million-triangle sphere,
//! whose triangles do not fit in the caches, the records rendered 9-13 % faster, and the
//! seed room takes 2 % fewer instructions (PERF.md, session 7).
//!
//! Two ways in: [`TriangleSoa::gather`] reads a borrowed triangle list in the tree's order
//! (random reads, on every core); [`TriangleSoa::from_owned`] takes the list by value,
//! converts it block by block from its end, giving each converted block's memory back, puts
//! each field in the tree's order (reversed) on its own, and then interleaves the fields into
//! records from the front, reading the fields from their ends and giving their memory back
//! as it goes, so that no two copies of the mesh ever exist whole (the peak of a large mesh
//! is then about one copy of it, PERF.md).

use glam::Vec3;
use rayon::prelude::*;

use super::lanes::arr3;

/// Triangles converted between two returns of memory (`from_owned`, `Fields::into_records`).
const BLOCK: usize = 1 << 16;

/// How many f32 epsilons of rounding the packet kernel's edge tests allow for (see
/// `packet::intersect`).
pub const EDGE_TOLERANCE_ULPS: f32 = 2.0;

/// What a triangle test reads: the first vertex, the edges e1 = v1 − v0 and e2 = v2 − v0,
/// and `EDGE_TOLERANCE_ULPS · ε · max(|e1|, |e2|)`, which scaled per ray by |s| / |det|
/// bounds the rounding error of the f32 barycentrics (see `packet::intersect`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct TriGeom {
    pub v0: [f32; 3],
    pub e1: [f32; 3],
    pub e2: [f32; 3],
    pub edge_tol: f32,
}

impl TriGeom {
    pub fn v0(&self) -> Vec3 {
        Vec3::from(self.v0)
    }

    pub fn e1(&self) -> Vec3 {
        Vec3::from(self.e1)
    }

    pub fn e2(&self) -> Vec3 {
        Vec3::from(self.e2)
    }
}

/// Triangles for the packet kernels. Index `i` here is the `i`-th triangle in leaf order;
/// `source[i]` is its index in `Scene::triangles`.
#[derive(Clone, Debug, Default)]
pub struct TriangleSoa {
    pub geom: Vec<TriGeom>,
    /// Unit geometric normals ([`TriangleSoa::normal`]), stored only for scenes of at most
    /// [`super::LARGE_SCENE`] triangles (empty arrays otherwise: 12 bytes a triangle only
    /// matter for large meshes).
    pub normal: [Vec<f32>; 3],
    pub material: Vec<u32>,
    pub source: Vec<u32>,
}

/// The ten geometry fields of a [`TriangleSoa`] being built, each its own array (v0, e1, e2
/// by coordinate, then the edge tolerance), and the normals when stored. Once in leaf order
/// the fields are held reversed (the last triangle first), so that the records can be
/// written from the front while the fields give their memory back from their ends.
struct Fields {
    floats: [Vec<f32>; 10],
    normal: [Vec<f32>; 3],
}

impl Fields {
    /// Arrays for `n` triangles (zeroed, so their pages are only touched when written).
    fn zeroed(n: usize) -> Self {
        let normals = if n <= super::LARGE_SCENE { n } else { 0 };
        Fields {
            floats: std::array::from_fn(|_| vec![0.0; n]),
            normal: std::array::from_fn(|_| vec![0.0; normals]),
        }
    }

    /// Mutable views of every array over `range`.
    fn slices(&mut self, range: std::ops::Range<usize>) -> SoaMut<'_> {
        let normal = if self.normal[0].is_empty() {
            None
        } else {
            let [x, y, z] = &mut self.normal;
            Some([x, y, z].map(|v| &mut v[range.clone()]))
        };
        SoaMut {
            floats: self.floats.each_mut().map(|v| &mut v[range.clone()]),
            normal,
        }
    }

    /// The records of fields held reversed, written from the front in blocks, each block's
    /// field memory given back once copied (the records' pages become resident only as they
    /// are written, so the fields shrink as the records grow).
    fn into_records(mut self) -> Vec<TriGeom> {
        let n = self.floats[0].len();
        let mut geom = Vec::with_capacity(n);
        let mut done = 0;
        while done < n {
            // The next records are the fields' last `len` entries, read backwards.
            let len = BLOCK.min(n - done);
            let tail: [&[f32]; 10] = self.floats.each_ref().map(|a| &a[a.len() - len..]);
            geom.par_extend((0..len).into_par_iter().rev().map(|j| TriGeom {
                v0: [tail[0][j], tail[1][j], tail[2][j]],
                e1: [tail[3][j], tail[4][j], tail[5][j]],
                e2: [tail[6][j], tail[7][j], tail[8][j]],
                edge_tol: tail[9][j],
            }));
            for a in self.floats.iter_mut() {
                a.truncate(a.len() - len);
                a.shrink_to_fit();
            }
            done += len;
        }
        geom
    }
}

impl TriangleSoa {
    /// The scene's triangles in the order `order` gives (indices into `triangles`), gathered
    /// on every core straight into the final arrays.
    pub fn gather(triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) -> Self {
        let material = order.iter().map(|&i| materials[i as usize]).collect();
        let geom: Vec<TriGeom> = order
            .par_iter()
            .map(|&i| geometry(triangles[i as usize]))
            .collect();
        let normal = if order.len() <= super::LARGE_SCENE {
            let n: Vec<Vec3> = geom.iter().map(|g| edge_normal(g.e1(), g.e2())).collect();
            arr3(|k| n.iter().map(|v| v[k]).collect())
        } else {
            Default::default()
        };
        TriangleSoa {
            geom,
            normal,
            material,
            source: order.to_vec(),
        }
    }

    /// [`TriangleSoa::gather`] of an owned list, with the same result. The list is converted
    /// in its own order, block by block from its end, each block's memory returned once
    /// converted (`shrink_to_fit` of a large allocation unmaps its tail); then each field is
    /// put in `order` (a permutation of the indices) on its own, a gather on every core into
    /// a spare array, so at most one extra field exists at a time; then the fields become the
    /// records (`Fields::into_records`, which also gives their memory back as it goes). The
    /// gathers share one spare array, each taking the memory of the field before.
    pub fn from_owned(mut triangles: Vec<[Vec3; 3]>, materials: Vec<u32>, order: Vec<u32>) -> Self {
        let n = order.len();
        assert!(triangles.len() == n && materials.len() == n);
        let mut fields = Fields::zeroed(n);
        let mut end = n;
        while end > 0 {
            let start = end.saturating_sub(BLOCK);
            let block = &triangles[start..end];
            fill(fields.slices(start..end), 0, &|slot| block[slot]);
            triangles.truncate(start);
            triangles.shrink_to_fit();
            end = start;
        }
        drop(triangles);
        // The geometry fields in reversed leaf order (see `Fields`), the normals in leaf order.
        // Each field is gathered into a spare array, which then takes the field's old memory
        // for the next one: one array's pages are faulted in, not ten (4 MB each for a million
        // triangles; a fresh page costs far more than the gather's writes, PERF.md).
        let mut spare = vec![0.0f32; n];
        for a in fields.floats.iter_mut() {
            let src: &[f32] = a;
            spare
                .par_iter_mut()
                .zip(order.par_iter().rev())
                .for_each(|(d, &j)| *d = src[j as usize]);
            std::mem::swap(a, &mut spare);
        }
        drop(spare);
        for a in fields.normal.iter_mut().filter(|a| !a.is_empty()) {
            *a = in_order(a, &order);
        }
        let material = in_order(&materials, &order);
        drop(materials);
        let normal = std::mem::take(&mut fields.normal);
        let geom = fields.into_records();
        TriangleSoa {
            geom,
            normal,
            material,
            source: order,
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
    /// The scalar definition: the shading passes read the stored normals, and compute the
    /// others a packet at a time by these operations (`shade::edge_normal_lanes`).
    #[inline(always)]
    pub fn normal(&self, i: usize) -> Vec3 {
        if self.stores_normals() {
            return Vec3::new(self.normal[0][i], self.normal[1][i], self.normal[2][i]);
        }
        let g = &self.geom[i];
        g.e1().cross(g.e2()).normalize_or_zero()
    }

    /// Whether the unit normals are stored (scenes of at most [`super::LARGE_SCENE`]
    /// triangles) rather than computed at each hit.
    #[inline(always)]
    pub fn stores_normals(&self) -> bool {
        !self.normal[0].is_empty()
    }

    /// Bytes of triangle data (for the bytes-per-triangle figures in PERF.md).
    pub fn bytes(&self) -> usize {
        let normals = if self.stores_normals() { 3 * 4 } else { 0 };
        self.len() * (std::mem::size_of::<TriGeom>() + normals + 2 * 4)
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

/// The field arrays of a [`Fields`] over one range of triangles.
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
        let g = geometry(triangle(first + slot));
        for k in 0..3 {
            floats[k][slot] = g.v0[k];
            floats[3 + k][slot] = g.e1[k];
            floats[6 + k][slot] = g.e2[k];
        }
        floats[9][slot] = g.edge_tol;
        if let Some(nrm) = normal.as_mut() {
            let v = edge_normal(g.e1(), g.e2());
            for k in 0..3 {
                nrm[k][slot] = v[k];
            }
        }
    }
}

/// A triangle's record: the edges computed in f64 and rounded once (the same inputs the
/// reference rounds nowhere), and their tolerance.
fn geometry([a, b, c]: [Vec3; 3]) -> TriGeom {
    let (a64, b64, c64) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let (e1, e2) = ((b64 - a64).as_vec3(), (c64 - a64).as_vec3());
    TriGeom {
        v0: a.into(),
        e1: e1.into(),
        e2: e2.into(),
        edge_tol: EDGE_TOLERANCE_ULPS * f32::EPSILON * e1.length().max(e2.length()),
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
            assert_eq!(a.geom, b.geom);
            assert_eq!(a.normal, b.normal);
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
                let g = a.geom[i];
                assert_eq!((g.v0(), g.e1(), g.e2()), (p, e1, e2));
                let tol = EDGE_TOLERANCE_ULPS * f32::EPSILON * e1.length().max(e2.length());
                assert_eq!(g.edge_tol, tol);
            }
        }
    }
}
