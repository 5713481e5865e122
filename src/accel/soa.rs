//! Triangles as structure-of-arrays, in BVH leaf order: each coordinate of the first vertex
//! and of the two edges in its own array, so the leaf loop reads a few contiguous floats per
//! triangle and broadcasts them to every lane of a packet.

use glam::Vec3;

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
    /// on every core straight into the final arrays (each task fills the same range of every
    /// array, so nothing is copied twice and no array exists twice).
    pub fn gather(triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) -> Self {
        let n = order.len();
        let mut s = TriangleSoa {
            v0: std::array::from_fn(|_| vec![0.0; n]),
            e1: std::array::from_fn(|_| vec![0.0; n]),
            e2: std::array::from_fn(|_| vec![0.0; n]),
            normal: std::array::from_fn(|_| vec![0.0; n]),
            edge_tol: vec![0.0; n],
            material: vec![0; n],
            source: order.to_vec(),
        };
        let [a, b, c] = &mut s.v0;
        let [d, e, f] = &mut s.e1;
        let [g, h, i] = &mut s.e2;
        let [j, k, l] = &mut s.normal;
        let dst = SoaMut {
            floats: [a, b, c, d, e, f, g, h, i, j, k, l, &mut s.edge_tol],
            material: &mut s.material,
        };
        fill(dst, triangles, materials, order);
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

/// The arrays of a [`TriangleSoa`] (v0, e1, e2, normal by coordinate, then the edge
/// tolerance; and the material) over one range of triangles.
struct SoaMut<'a> {
    floats: [&'a mut [f32]; 13],
    material: &'a mut [u32],
}

impl<'a> SoaMut<'a> {
    fn split_at(self, mid: usize) -> (SoaMut<'a>, SoaMut<'a>) {
        let mut left: [&'a mut [f32]; 13] = Default::default();
        let mut right: [&'a mut [f32]; 13] = Default::default();
        for (k, a) in self.floats.into_iter().enumerate() {
            (left[k], right[k]) = a.split_at_mut(mid);
        }
        let (ml, mr) = self.material.split_at_mut(mid);
        (
            SoaMut {
                floats: left,
                material: ml,
            },
            SoaMut {
                floats: right,
                material: mr,
            },
        )
    }
}

/// Writes triangles `order` into `dst`, halving the range onto both threads of a join while
/// it is large.
fn fill(dst: SoaMut<'_>, triangles: &[[Vec3; 3]], materials: &[u32], order: &[u32]) {
    const SEQUENTIAL: usize = 1 << 14;
    if order.len() > SEQUENTIAL {
        let mid = order.len() / 2;
        let (l, r) = dst.split_at(mid);
        let (ol, or) = order.split_at(mid);
        rayon::join(
            || fill(l, triangles, materials, ol),
            || fill(r, triangles, materials, or),
        );
        return;
    }
    let SoaMut { floats, material } = dst;
    for (slot, &i) in order.iter().enumerate() {
        let [a, b, c] = triangles[i as usize];
        // Edges in f64 then rounded once: the same inputs the reference rounds nowhere.
        let (a64, b64, c64) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let (e1, e2) = ((b64 - a64).as_vec3(), (c64 - a64).as_vec3());
        let normal = (b64 - a64).cross(c64 - a64).normalize_or_zero().as_vec3();
        for k in 0..3 {
            floats[k][slot] = a[k];
            floats[3 + k][slot] = e1[k];
            floats[6 + k][slot] = e2[k];
            floats[9 + k][slot] = normal[k];
        }
        floats[12][slot] = EDGE_TOLERANCE_ULPS * f32::EPSILON * e1.length().max(e2.length());
        material[slot] = materials[i as usize];
    }
}
