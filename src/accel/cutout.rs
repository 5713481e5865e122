//! Cut-out triangles (a material's `map_d`): a ray meets such a triangle only where the
//! map's alpha at the hit is at least 0.5, so leaves and fences let primary, secondary and
//! shadow rays through their holes.
//!
//! Data enters when a scene is prepared ([`Cutouts::for_accel`]: which of an [`Accel`]'s
//! triangles are cut-outs, their texture coordinates and maps, copies of the alpha textures)
//! and is read by the packet kernels after a candidate hit on such a triangle
//! ([`Cutouts::keep`]): scalar per lane, since only those lanes pay for it. Scenes without
//! cut-outs carry none and run kernels compiled without the test.

use glam::{Vec2, Vec3};

use super::lanes::{LaneMask, Lanes, MAX_LANES};
use super::{Accel, TriangleSoa};
use crate::scene::texture::{Texture, TextureMap};

/// Marks an opaque triangle in [`Cutouts::slot`].
const OPAQUE: u32 = u32::MAX;

/// The alpha test of one cut-out triangle: its corners' texture coordinates and its map (the
/// map's texture an index into [`Cutouts::textures`]).
#[derive(Clone, Debug)]
struct CutoutTest {
    uv: [Vec2; 3],
    map: TextureMap,
}

/// The cut-out triangles of one [`Accel`].
#[derive(Clone, Debug, Default)]
pub struct Cutouts {
    /// Per leaf-order triangle, its index into `tests`, or [`OPAQUE`].
    slot: Vec<u32>,
    tests: Vec<CutoutTest>,
    textures: Vec<Texture>,
}

impl Cutouts {
    /// The cut-outs of `accel`'s triangles, `None` when it has none. `triangle(i)` gives, for
    /// leaf-order triangle `i`, its corners' texture coordinates (`None` without) and its
    /// material's `map_d` (`None` for an opaque material); `textures` are the scene's.
    pub fn for_accel(
        accel: &Accel,
        triangle: impl Fn(usize) -> (Option<[Vec2; 3]>, Option<TextureMap>),
        textures: &[Texture],
    ) -> Option<Box<Cutouts>> {
        let mut c = Cutouts::default();
        let mut texture_slot: Vec<Option<u32>> = vec![None; textures.len()];
        for i in 0..accel.tris.len() {
            let (Some(uv), Some(mut map)) = triangle(i) else {
                continue;
            };
            if c.slot.is_empty() {
                c.slot = vec![OPAQUE; accel.tris.len()];
            }
            let t = map.texture as usize;
            let slot = *texture_slot[t].get_or_insert_with(|| {
                c.textures.push(textures[t].clone());
                (c.textures.len() - 1) as u32
            });
            map.texture = slot;
            c.slot[i] = c.tests.len() as u32;
            c.tests.push(CutoutTest { uv, map });
        }
        (!c.tests.is_empty()).then(|| Box::new(c))
    }

    pub fn bytes(&self) -> usize {
        self.slot.len() * 4
            + self.tests.len() * std::mem::size_of::<CutoutTest>()
            + self.textures.iter().map(Texture::bytes).sum::<usize>()
    }

    /// The lanes of `hit` (candidate hits on leaf-order triangle `i` of `tris`, by rays from
    /// `o` along `d`) where the triangle is there: all of them for an opaque triangle; for a
    /// cut-out, those whose alpha at the hit is at least 0.5. The hit's barycentrics are
    /// recomputed per lane by Möller–Trumbore in f32 (the reference computes them in f64 from
    /// the hit point: rays within rounding of an alpha-0.5 contour may go either way in the
    /// two engines, as at a triangle's edge).
    #[inline(never)]
    pub fn keep<L: Lanes>(
        &self,
        tris: &TriangleSoa,
        i: usize,
        hit: L::Mask,
        o: [L; 3],
        d: [L; 3],
    ) -> L::Mask {
        let slot = self.slot[i];
        if slot == OPAQUE {
            return hit;
        }
        let test = &self.tests[slot as usize];
        let texture = &self.textures[test.map.texture as usize];
        let lanes = |a: [L; 3]| {
            let mut out = [[0.0f32; MAX_LANES]; 3];
            for k in 0..3 {
                a[k].store(&mut out[k]);
            }
            out
        };
        let (o, d) = (lanes(o), lanes(d));
        let g = &tris.geom[i];
        let (v0, e1, e2) = (g.v0(), g.e1(), g.e2());
        let mut keep = [0.0f32; MAX_LANES];
        let mut bits = hit.bitmask();
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let (ol, dl) = (
                Vec3::new(o[0][lane], o[1][lane], o[2][lane]),
                Vec3::new(d[0][lane], d[1][lane], d[2][lane]),
            );
            let pvec = dl.cross(e2);
            let inv = 1.0 / e1.dot(pvec);
            let s = ol - v0;
            let b1 = s.dot(pvec) * inv;
            let b2 = dl.dot(s.cross(e1)) * inv;
            let uv = test.uv[0] * (1.0 - b1 - b2) + test.uv[1] * b1 + test.uv[2] * b2;
            let (u, v) = test.map.at_f32(uv.x, uv.y);
            if texture.sample_f32(u, v)[3] >= 0.5 {
                keep[lane] = 1.0;
            }
        }
        hit & L::load(&keep).gt(L::splat(0.5))
    }
}
