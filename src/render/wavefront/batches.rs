//! The packet engine's per-thread buffers: a level's rays ([`RayBatch`]), its hits as
//! surfaces ([`SurfaceSoa`], parallel to the rays), shadow batches, and the [`Scratch`] that
//! holds them all, reused across levels and tiles (the arrays only grow).

use glam::Vec3;

use crate::accel::{HitSoa, RaySoa};
use crate::render::RayCounts;

/// Where a ray's colour goes: the tile pixel and the weight of its contribution.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RayInfo {
    pub(super) pixel: u32,
    pub(super) weight: Vec3,
}

/// Rays of one level: geometry for the kernels (SoA), and where each one's colour goes.
#[derive(Default)]
pub(super) struct RayBatch {
    pub(super) rays: RaySoa,
    pub(super) info: Vec<RayInfo>,
    /// Path keys (`render::sampling`) and whether diffuse inter-reflection spawned the ray:
    /// written only when the scene samples anything.
    pub(super) keys: Vec<u64>,
    pub(super) diffuse: Vec<bool>,
}

impl RayBatch {
    /// Room for up to `n` rays; write them with `rays.slices()` and `info`, then `finish`.
    pub(super) fn reset(&mut self, n: usize, lanes: usize) {
        self.rays.reset(n, lanes);
        if self.info.len() < n {
            self.info.resize(n, RayInfo::default());
            self.keys.resize(n, 0);
            self.diffuse.resize(n, false);
        }
    }

    pub(super) fn finish(&mut self, len: usize, lanes: usize) {
        self.rays.finish(len, lanes);
    }

    pub(super) fn len(&self) -> usize {
        self.rays.len()
    }

    /// Makes this batch a copy of rays `range` of `src` (one chunk of a level too large to
    /// trace at once).
    pub(super) fn copy_from(
        &mut self,
        src: &RayBatch,
        range: std::ops::Range<usize>,
        lanes: usize,
    ) {
        let n = range.len();
        self.reset(n, lanes);
        for k in 0..3 {
            self.rays.o[k][..n].copy_from_slice(&src.rays.o[k][range.clone()]);
            self.rays.d[k][..n].copy_from_slice(&src.rays.d[k][range.clone()]);
        }
        self.rays.t_max[..n].copy_from_slice(&src.rays.t_max[range.clone()]);
        self.info[..n].copy_from_slice(&src.info[range.clone()]);
        self.keys[..n].copy_from_slice(&src.keys[range.clone()]);
        self.diffuse[..n].copy_from_slice(&src.diffuse[range]);
        self.finish(n, lanes);
    }
}

/// The current level's hits, in the rays' order (surface `j` is ray `j`), as arrays the SIMD
/// passes load directly. Rays that missed or hit a constant material are inactive: a zero
/// normal (so N·L = 0 and no light or shadow ray) and no material (so no child ray).
#[derive(Default)]
pub(super) struct SurfaceSoa {
    pub(super) p: [Vec<f32>; 3],
    /// Shading normal turned to the side the incoming ray meets: the geometric normal, or in
    /// scenes with shading normals (`Prepared::smooth`) the interpolated one.
    pub(super) n: [Vec<f32>; 3],
    /// Scenes with shading normals only (else empty: `n` and `p` are these): the geometric
    /// normal facing the ray, and the point shadow rays leave from (`shade::smooth_lanes`).
    pub(super) ng: [Vec<f32>; 3],
    pub(super) shadow_p: [Vec<f32>; 3],
    /// Scenes with colour textures only (`Prepared::textured`; else empty): the texels that
    /// multiply the material's Kd, Ks and Ka at each surface (RGB each; 1 where untextured).
    pub(super) tint: [Vec<f32>; 9],
    pub(super) d: [Vec<f32>; 3],
    /// How far spawned rays start off the surface (the offset rule, computed once per hit).
    pub(super) offset: Vec<f32>,
    /// Ray weight × Kd, and ray weight × Ks where the material has a highlight.
    pub(super) w_kd: [Vec<f32>; 3],
    pub(super) w_ks: [Vec<f32>; 3],
    pub(super) ns: Vec<f32>,
    /// What the scalar passes need: pixel, weight, material (the side is in `entering`).
    pub(super) info: Vec<SurfaceInfo>,
    /// Per packet, the lanes whose material reflects (mirror, Fresnel mirror, glass): the
    /// only ones a Whitted spawn visits.
    pub(super) reflecting: Vec<u32>,
    /// Per packet, the lanes whose ray meets the surface from the side its geometric normal
    /// points to (entering a glass).
    pub(super) entering: Vec<u32>,
    /// log2 of the lanes per packet of `reflecting` and `entering` (a power of two).
    lanes_log2: u32,
    pub(super) len: usize,
}

/// Marks an inactive surface in [`SurfaceInfo::material`].
pub(super) const NO_MATERIAL: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SurfaceInfo {
    pub(super) pixel: u32,
    pub(super) material: u32,
    pub(super) weight: Vec3,
}

impl SurfaceSoa {
    /// Room for `n` surfaces padded to whole packets (with the smooth-shading arrays when
    /// `smooth`); the arrays only grow.
    pub(super) fn reset(&mut self, n: usize, lanes: usize, smooth: bool, textured: bool) {
        let cap = n.next_multiple_of(lanes);
        if smooth {
            for a in self.ng.iter_mut().chain(self.shadow_p.iter_mut()) {
                if a.len() < cap {
                    a.resize(cap, 0.0);
                }
            }
        }
        if textured {
            for a in self.tint.iter_mut() {
                if a.len() < cap {
                    a.resize(cap, 1.0);
                }
            }
        }
        let arrays = self
            .p
            .iter_mut()
            .chain(self.n.iter_mut())
            .chain(self.d.iter_mut())
            .chain(self.w_kd.iter_mut())
            .chain(self.w_ks.iter_mut())
            .chain([&mut self.offset, &mut self.ns]);
        for a in arrays {
            if a.len() < cap {
                a.resize(cap, 0.0);
            }
        }
        if self.info.len() < cap {
            self.info.resize(cap, SurfaceInfo::default());
        }
        let packets = cap / lanes;
        for bits in [&mut self.reflecting, &mut self.entering] {
            if bits.len() < packets {
                bits.resize(packets, 0);
            }
        }
        assert!(lanes.is_power_of_two(), "packets of {lanes} lanes");
        self.lanes_log2 = lanes.trailing_zeros();
        self.len = n;
    }

    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// Whether surface `j`'s ray meets it from the side its geometric normal points to.
    #[inline(always)]
    pub(super) fn entering(&self, j: usize) -> bool {
        let lanes_log2 = self.lanes_log2;
        self.entering_lane(j >> lanes_log2, j & ((1 << lanes_log2) - 1))
    }

    /// [`SurfaceSoa::entering`] of lane `lane` of packet `packet` (for passes that walk
    /// packets and know both).
    #[inline(always)]
    pub(super) fn entering_lane(&self, packet: usize, lane: usize) -> bool {
        (self.entering[packet] >> lane) & 1 != 0
    }

    pub(super) fn p(&self, j: usize) -> Vec3 {
        Vec3::new(self.p[0][j], self.p[1][j], self.p[2][j])
    }

    pub(super) fn n(&self, j: usize) -> Vec3 {
        Vec3::new(self.n[0][j], self.n[1][j], self.n[2][j])
    }

    /// The texels multiplying the material's (Kd, Ks, Ka) at surface `j`: ones when the scene
    /// has no colour textures.
    pub(super) fn tints(&self, j: usize, textured: bool) -> (Vec3, Vec3, Vec3) {
        if !textured {
            return (Vec3::ONE, Vec3::ONE, Vec3::ONE);
        }
        let t = |r: usize| Vec3::new(self.tint[r][j], self.tint[r + 1][j], self.tint[r + 2][j]);
        (t(0), t(3), t(6))
    }

    /// The geometric normal facing the ray (the shading normal in flat scenes).
    pub(super) fn ng(&self, j: usize, smooth: bool) -> Vec3 {
        let a = if smooth { &self.ng } else { &self.n };
        Vec3::new(a[0][j], a[1][j], a[2][j])
    }

    /// Where shadow rays leave from, before the offset (the hit point in flat scenes).
    pub(super) fn shadow_p(&self, j: usize, smooth: bool) -> Vec3 {
        let a = if smooth { &self.shadow_p } else { &self.p };
        Vec3::new(a[0][j], a[1][j], a[2][j])
    }

    /// The geometric-normal and shadow-point arrays the passes read: the smooth ones, or `n`
    /// and `p`.
    pub(super) fn geometric(&self, smooth: bool) -> ([&[f32]; 3], [&[f32]; 3]) {
        let (n, p) = if smooth {
            (&self.ng, &self.shadow_p)
        } else {
            (&self.n, &self.p)
        };
        (n.each_ref().map(|v| &v[..]), p.each_ref().map(|v| &v[..]))
    }

    pub(super) fn d(&self, j: usize) -> Vec3 {
        Vec3::new(self.d[0][j], self.d[1][j], self.d[2][j])
    }
}

/// Shadow rays of one light, in the surfaces' order: ray `j` belongs to surface `j`. They are
/// traced from the light towards the surface (the same segment, so the same answer; a common
/// origin makes the kernel cheaper: `accel::from_point`), over t in (`t_min`, `t_max`).
/// Surfaces with N·L <= 0 cast none: their lanes are inactive (`facing` clear) and the
/// kernels skip them. (Compacting the active rays into dense packets was measured: on the seed
/// room 92 % of lanes are active, and the compaction cost more than the idle lanes; PERF.md.)
#[derive(Default)]
pub(super) struct ShadowBatch {
    pub(super) rays: RaySoa,
    /// Where each ray's segment starts: the light's end moved in by the offset rule.
    pub(super) t_min: Vec<f32>,
    /// The light's Phong term for each surface, added if its ray is not blocked.
    pub(super) contribution: [Vec<f32>; 3],
    /// Per packet, the lanes facing the light.
    pub(super) facing: Vec<u32>,
}

/// Shadow rays that do not share an origin (area-light samples, ambient occlusion): each
/// from its surface, with the colour it adds to its pixel if unblocked and its path event.
#[derive(Default)]
pub(super) struct ScatteredShadows {
    pub(super) rays: RaySoa,
    pub(super) pixel: Vec<u32>,
    pub(super) contribution: Vec<Vec3>,
    /// For the path signature: (area light, sample), or ([`AO_EVENT`], ray index).
    pub(super) event: Vec<(u32, u32)>,
    pub(super) len: usize,
}

impl ScatteredShadows {
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.pixel.clear();
        self.contribution.clear();
        self.event.clear();
    }
}

/// Everything a thread needs to render tiles, reused from tile to tile.
#[derive(Default)]
pub struct Scratch {
    pub(super) scattered: ScatteredShadows,
    /// The tile being rendered: left, top, width (to find a surface's pixel in the image).
    pub(super) tile: (u32, u32, u32),
    pub(super) current: RayBatch,
    pub(super) next: RayBatch,
    /// Per level, rays waiting to be traced, and how many of them are done: levels too large
    /// to trace at once are taken in chunks, depth first (`trace_levels`).
    pub(super) pending: Vec<RayBatch>,
    pub(super) done: Vec<usize>,
    /// The depth-first order's rays handed to level order, per level: how many `pending`
    /// holds (`depth_first::defer`).
    pub(super) deferred: Vec<usize>,
    /// The most rays held in `pending` (and the chunk being traced) at once.
    pub(super) peak_held: usize,
    /// Where [`regroup_by_octant`] writes the next batch before swapping it in.
    pub(super) spare: RayBatch,
    /// Each ray's place in the regrouped batch.
    pub(super) regroup_dest: Vec<u32>,
    pub(super) hits: HitSoa,
    pub(super) surfaces: SurfaceSoa,
    pub(super) shadow: ShadowBatch,
    pub(super) blocked: Vec<u8>,
    pub(super) accum: Vec<Vec3>,
    pub(super) any_hit: Vec<bool>,
    /// Path signatures of the tile's pixels, when recorded.
    pub(super) path: Vec<u64>,
    pub(super) rays: RayCounts,
    pub(super) background: u64,
}

#[cfg(test)]
mod tests {
    use super::SurfaceSoa;

    /// A surface's side is its packet's bit: surface j is lane j mod N of packet j / N, at
    /// every width.
    #[test]
    fn entering_reads_the_packets_bits() {
        for lanes in [4, 8, 16, 32] {
            let mut sf = SurfaceSoa::default();
            sf.reset(3 * lanes, lanes, false, false);
            // Even packets have their even lanes set, odd packets their odd lanes.
            for (p, bits) in sf.entering.iter_mut().enumerate().take(3) {
                let pattern = if p % 2 == 0 {
                    0x5555_5555u32
                } else {
                    0xaaaa_aaaa
                };
                *bits = pattern & (u32::MAX >> (32 - lanes));
            }
            for j in 0..3 * lanes {
                let expected = (j % lanes + j / lanes) % 2 == 0;
                assert_eq!(sf.entering(j), expected, "{lanes} lanes, surface {j}");
            }
        }
    }
}
