//! The packet engine: wavefronts of ray packets per recursion level, tile by tile.
//!
//! The image is cut into bands of `tile` rows (rayon runs bands in parallel; each band is a
//! contiguous slice of the image, so no locking) and each band into `tile`-wide tiles. A tile
//! is rendered level by level:
//!
//! 1. level 0 is the camera rays, in 4 x 2 pixel blocks so consecutive packets are coherent;
//! 2. the whole batch is traced to nearest hits ([`trace_closest`]);
//! 3. misses add the background, constant materials their colour, every other hit its ambient
//!    term and a record in the [`SurfaceBatch`];
//! 4. for each light, a [`ShadowBatch`] holds only the surfaces with N·L > 0; it is traced for
//!    occlusion and [`phong_bulk`] adds diffuse and highlight for the visible ones, SIMD over
//!    the batch;
//! 5. mirrors and glass spawn the next level's rays into a compacted batch.
//!
//! Every buffer lives in a per-thread [`Scratch`] reused across levels and tiles: no
//! allocation per ray. Weights multiply down the levels, so each level adds
//! `weight × local shading` straight into the tile's accumulators.

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use super::effects::{
    PixelKey, area_light_point, area_light_term, diffuse_child, emitter_seen, glossy_direction,
    occlusion_direction,
};
use super::offset::{offset_distance, offset_distance_lanes, shadow_segment};
use super::sampling::pixel_sample;
use super::sampling::{child_key, root_key, slot};
use super::shading::refract_f32;
use super::{Progress, RayCounts, RenderOutput, path};
use crate::accel::from_point::trace_occluded_from;
use crate::accel::lanes::arr3;
use crate::accel::occluders::possible_occluders;
use crate::accel::packet::{trace_closest, trace_occluded};
use crate::accel::{Accel, AccelOptions, HitSoa, Lanes, NO_HIT, RaySoa};
use crate::film::Image;
use crate::scene::{MaterialKind, Scene};

/// Lanes per packet. The default is the widest the build's CPU features run natively:
/// 16 with AVX-512 (measured fastest where available, PERF.md), else 8 (AVX2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PacketWidth {
    #[value(name = "4")]
    Four,
    #[value(name = "8")]
    Eight,
    #[value(name = "16")]
    Sixteen,
}

impl Default for PacketWidth {
    fn default() -> Self {
        if cfg!(target_feature = "avx512f") {
            PacketWidth::Sixteen
        } else {
            PacketWidth::Eight
        }
    }
}

impl PacketWidth {
    pub fn lanes(self) -> usize {
        match self {
            PacketWidth::Four => 4,
            PacketWidth::Eight => 8,
            PacketWidth::Sixteen => 16,
        }
    }
}

/// How the packet engine runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PacketOptions {
    /// Side of a square tile in pixels (the bands are this many rows high).
    pub tile: u32,
    pub width: PacketWidth,
    pub accel: AccelOptions,
    /// Drop a child ray whose largest weight component is below this. 0 (the default) drops
    /// only children of weight exactly zero, which cannot change the image.
    pub min_weight: f32,
    /// Record every pixel's path signature (`RenderOutput::path`), for engine comparisons.
    pub record_paths: bool,
    /// Reorder sampled (glossy, inter-reflection) batches by ray direction octant: 10-18 %
    /// faster on the glossy seed room and a 74k-triangle cathedral with inter-reflection
    /// (PERF.md); the image is the same.
    pub regroup: bool,
}

impl Default for PacketOptions {
    fn default() -> Self {
        PacketOptions {
            tile: 16,
            width: PacketWidth::default(),
            accel: AccelOptions::default(),
            min_weight: 0.0,
            record_paths: false,
            regroup: true,
        }
    }
}

/// Per-material constants in the form the shading loops read.
#[derive(Clone, Copy, Debug)]
struct ShadeMaterial {
    kind: MaterialKind,
    kd: Vec3,
    ks: Vec3,
    ns: f32,
    ni: f32,
    tf: Vec3,
    /// Ka × ambient.
    ambient: Vec3,
    /// Kd and the highlight's Ks as the light pass multiplies them: as given (Whitted), or
    /// Kd/π and Ks·(Ns + 2)/(2π) (physical mode).
    kd_light: Vec3,
    ks_light: Vec3,
    ke: Vec3,
    /// What every hit adds at once: emission, and the ambient term unless occlusion rays
    /// decide it.
    at_hit: Vec3,
    glossy: bool,
}

/// A scene prepared once for the packet engine: what it contains decides what is skipped.
pub struct Prepared<'s> {
    pub scene: &'s Scene,
    pub accel: Accel,
    materials: Vec<ShadeMaterial>,
    /// Some material reflects or refracts: levels above 0 can exist.
    secondary: bool,
    /// Per light, what its shadow rays are traced through.
    shadow_accel: Vec<ShadowAccel>,
    /// Some ray needs random numbers (glossy, inter-reflection, occlusion, area lights): rays
    /// carry path keys.
    sampled: bool,
    /// Ambient occlusion rays are cast (and the ambient term waits for them).
    occlusion: bool,
    /// Some reflecting material is glossy.
    glossy: bool,
    options: PacketOptions,
}

/// What one light's shadow rays are traced through: the scene's tree, a tree of only the
/// triangles that can block that light ([`possible_occluders`]), or nothing at all.
enum ShadowAccel {
    Scene,
    Occluders(Box<Accel>),
    Unblockable,
}

impl ShadowAccel {
    /// Leaves out the triangles that cannot block `light`'s shadow rays, when the scene is
    /// small enough to check and that leaves out any.
    fn new(scene: &Scene, light: Vec3, options: AccelOptions) -> Self {
        // Every coordinate a hit point or ray origin is computed from: the offset rule's
        // magnitude is at most this, and the offset at most twice its offset (slack).
        let magnitude = scene
            .triangles
            .iter()
            .flatten()
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()))
            .max(light.abs().max_element())
            .max(scene.camera.eye.abs().max_element() as f32) as f64;
        let offset_bound = 2.0 * offset_distance(magnitude);
        let Some(kept) = possible_occluders(&scene.triangles, light, offset_bound, magnitude)
        else {
            return ShadowAccel::Scene;
        };
        if kept.is_empty() {
            ShadowAccel::Unblockable
        } else if kept.len() == scene.triangles.len() {
            ShadowAccel::Scene
        } else {
            let tris: Vec<_> = kept.iter().map(|&i| scene.triangles[i as usize]).collect();
            let materials: Vec<_> = kept
                .iter()
                .map(|&i| scene.triangle_material[i as usize])
                .collect();
            ShadowAccel::Occluders(Box::new(Accel::build(&tris, &materials, options)))
        }
    }

    fn bytes(&self) -> usize {
        match self {
            ShadowAccel::Occluders(a) => a.bytes(),
            _ => 0,
        }
    }
}

impl<'s> Prepared<'s> {
    pub fn new(scene: &'s Scene, options: PacketOptions) -> Self {
        let accel = Accel::build(&scene.triangles, &scene.triangle_material, options.accel);
        let s = &scene.settings;
        let ambient = if s.physical { Vec3::ZERO } else { s.ambient };
        let pi = std::f32::consts::PI;
        let mut materials: Vec<ShadeMaterial> = scene
            .materials
            .iter()
            .map(|m| {
                let ks_highlight = if m.kind.has_highlight() {
                    m.ks
                } else {
                    Vec3::ZERO
                };
                let (kd_light, ks_light) = if s.physical {
                    (m.kd / pi, ks_highlight * ((m.ns + 2.0) / (2.0 * pi)))
                } else {
                    (m.kd, ks_highlight)
                };
                ShadeMaterial {
                    kind: m.kind,
                    kd: m.kd,
                    ks: m.ks,
                    ns: m.ns,
                    ni: m.ni,
                    tf: m.tf,
                    ambient: m.ka * ambient,
                    kd_light,
                    ks_light,
                    ke: m.ke,
                    at_hit: m.ke + m.ka * ambient,
                    glossy: m.glossy,
                }
            })
            .collect();
        let occlusion = s.ao_samples > 0 && materials.iter().any(|m| m.ambient != Vec3::ZERO);
        if occlusion {
            for m in &mut materials {
                m.at_hit = m.ke;
            }
        }
        let sampled = occlusion
            || s.gi_samples > 0
            || !scene.area_lights.is_empty()
            || materials.iter().any(|m| m.glossy && m.kind.reflects());
        let glossy = materials.iter().any(|m| m.glossy && m.kind.reflects());
        let shadow_accel = scene
            .lights
            .iter()
            .map(|l| ShadowAccel::new(scene, l.position, options.accel))
            .collect();
        Prepared {
            scene,
            accel,
            materials,
            secondary: scene.has_secondary_rays(),
            shadow_accel,
            sampled,
            occlusion,
            glossy,
            options,
        }
    }
}

/// Where a ray's colour goes: the tile pixel and the weight of its contribution.
#[derive(Clone, Copy, Debug, Default)]
struct RayInfo {
    pixel: u32,
    weight: Vec3,
}

/// Rays of one level: geometry for the kernels (SoA), and where each one's colour goes.
#[derive(Default)]
struct RayBatch {
    rays: RaySoa,
    info: Vec<RayInfo>,
    /// Path keys (`render::sampling`) and whether diffuse inter-reflection spawned the ray:
    /// written only when the scene samples anything.
    keys: Vec<u64>,
    diffuse: Vec<bool>,
}

impl RayBatch {
    /// Room for up to `n` rays; write them with `rays.slices()` and `info`, then `finish`.
    fn reset(&mut self, n: usize, lanes: usize) {
        self.rays.reset(n, lanes);
        if self.info.len() < n {
            self.info.resize(n, RayInfo::default());
            self.keys.resize(n, 0);
            self.diffuse.resize(n, false);
        }
    }

    fn finish(&mut self, len: usize, lanes: usize) {
        self.rays.finish(len, lanes);
    }

    fn len(&self) -> usize {
        self.rays.len()
    }
}

/// The current level's hits, in the rays' order (surface `j` is ray `j`), as arrays the SIMD
/// passes load directly. Rays that missed or hit a constant material are inactive: a zero
/// normal (so N·L = 0 and no light or shadow ray) and no material (so no child ray).
#[derive(Default)]
struct SurfaceSoa {
    p: [Vec<f32>; 3],
    /// Geometric normal turned to face the incoming ray.
    n: [Vec<f32>; 3],
    d: [Vec<f32>; 3],
    /// How far spawned rays start off the surface (the offset rule, computed once per hit).
    offset: Vec<f32>,
    /// Ray weight × Kd, and ray weight × Ks where the material has a highlight.
    w_kd: [Vec<f32>; 3],
    w_ks: [Vec<f32>; 3],
    ns: Vec<f32>,
    /// What the scalar passes need: pixel, weight, material, side.
    info: Vec<SurfaceInfo>,
    len: usize,
}

/// Marks an inactive surface in [`SurfaceInfo::material`].
const NO_MATERIAL: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, Default)]
struct SurfaceInfo {
    pixel: u32,
    material: u32,
    entering: bool,
    weight: Vec3,
}

impl SurfaceSoa {
    /// Room for `n` surfaces padded to whole packets; the arrays only grow.
    fn reset(&mut self, n: usize, lanes: usize) {
        let cap = n.next_multiple_of(lanes);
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
        self.len = n;
    }

    fn len(&self) -> usize {
        self.len
    }

    fn p(&self, j: usize) -> Vec3 {
        Vec3::new(self.p[0][j], self.p[1][j], self.p[2][j])
    }

    fn n(&self, j: usize) -> Vec3 {
        Vec3::new(self.n[0][j], self.n[1][j], self.n[2][j])
    }

    fn d(&self, j: usize) -> Vec3 {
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
struct ShadowBatch {
    rays: RaySoa,
    /// Where each ray's segment starts: the light's end moved in by the offset rule.
    t_min: Vec<f32>,
    /// The light's Phong term for each surface, added if its ray is not blocked.
    contribution: [Vec<f32>; 3],
    /// Per packet, the lanes facing the light.
    facing: Vec<u32>,
}

/// Shadow rays that do not share an origin (area-light samples, ambient occlusion): each
/// from its surface, with the colour it adds to its pixel if unblocked and its path event.
#[derive(Default)]
struct ScatteredShadows {
    rays: RaySoa,
    pixel: Vec<u32>,
    contribution: Vec<Vec3>,
    /// For the path signature: (area light, sample), or ([`AO_EVENT`], ray index).
    event: Vec<(u32, u32)>,
    len: usize,
}

impl ScatteredShadows {
    fn clear(&mut self) {
        self.len = 0;
        self.pixel.clear();
        self.contribution.clear();
        self.event.clear();
    }
}

/// Everything a thread needs to render tiles, reused from tile to tile.
#[derive(Default)]
pub struct Scratch {
    scattered: ScatteredShadows,
    /// The tile being rendered: left, top, width (to find a surface's pixel in the image).
    tile: (u32, u32, u32),
    current: RayBatch,
    next: RayBatch,
    /// Where [`regroup_by_octant`] writes the next batch before swapping it in.
    spare: RayBatch,
    hits: HitSoa,
    surfaces: SurfaceSoa,
    shadow: ShadowBatch,
    blocked: Vec<u8>,
    accum: Vec<Vec3>,
    any_hit: Vec<bool>,
    /// Path signatures of the tile's pixels, when recorded.
    path: Vec<u64>,
    rays: RayCounts,
    background: u64,
}

/// Renders `scene` with the packet engine on the current rayon pool.
pub fn render(scene: &Scene, options: PacketOptions, progress: Progress) -> RenderOutput {
    let build_start = Instant::now();
    let prepared = Prepared::new(scene, options);
    let build_ms = build_start.elapsed().as_secs_f64() * 1e3;
    let render_start = Instant::now();
    let (image, rays, background_pixels, path) = match options.width {
        PacketWidth::Four => render_prepared::<wide::f32x4>(&prepared, progress),
        PacketWidth::Eight => render_prepared::<wide::f32x8>(&prepared, progress),
        PacketWidth::Sixteen => render_prepared::<wide::f32x16>(&prepared, progress),
    };
    RenderOutput {
        image,
        rays,
        background_pixels,
        build_ms,
        render_ms: render_start.elapsed().as_secs_f64() * 1e3,
        accel_bytes: prepared.accel.bytes()
            + prepared
                .shadow_accel
                .iter()
                .map(ShadowAccel::bytes)
                .sum::<usize>(),
        path,
    }
}

/// What [`render_prepared`] returns: image, ray counts, background pixels, path signatures.
pub type Rendered = (Image, RayCounts, u64, Option<Vec<u64>>);

/// Renders a prepared scene with `L`-lane packets.
pub fn render_prepared<L: Lanes>(prep: &Prepared, progress: Progress) -> Rendered {
    let s = &prep.scene.settings;
    let (w, h, tile) = (s.width, s.height, prep.options.tile.max(1));
    let mut image = Image::new(w, h);
    let band_len = (w * tile) as usize;
    let totals = image
        .pixels
        .par_chunks_mut(band_len)
        .enumerate()
        .map_init(Scratch::default, |scratch, (band, pixels)| {
            scratch.rays = RayCounts::default();
            scratch.background = 0;
            let y0 = band as u32 * tile;
            let th = (pixels.len() / w as usize) as u32;
            let mut band_path = vec![
                0u64;
                if prep.options.record_paths {
                    pixels.len()
                } else {
                    0
                }
            ];
            for x0 in (0..w).step_by(tile as usize) {
                let tw = tile.min(w - x0);
                render_tile::<L>(prep, scratch, x0, y0, tw, th);
                for yy in 0..th {
                    let (dst, src) = ((yy * w + x0) as usize, (yy * tw) as usize);
                    pixels[dst..dst + tw as usize]
                        .copy_from_slice(&scratch.accum[src..src + tw as usize]);
                    if prep.options.record_paths {
                        band_path[dst..dst + tw as usize]
                            .copy_from_slice(&scratch.path[src..src + tw as usize]);
                    }
                }
            }
            progress(pixels.len() as u64);
            (scratch.rays, scratch.background, band_path)
        })
        .collect::<Vec<_>>();
    let mut rays = RayCounts::default();
    let mut background = 0;
    let mut path = Vec::new();
    for (r, b, p) in totals {
        rays += r;
        background += b;
        path.extend(p);
    }
    (
        image,
        rays,
        background,
        prep.options.record_paths.then_some(path),
    )
}

/// Renders the `tw` x `th` tile at (`x0`, `y0`) into `scratch.accum` (row-major, `tw` wide).
#[inline(never)]
fn render_tile<L: Lanes>(prep: &Prepared, sc: &mut Scratch, x0: u32, y0: u32, tw: u32, th: u32) {
    let scene = prep.scene;
    let s = &scene.settings;
    let n = (tw * th) as usize;
    sc.accum.clear();
    sc.accum.resize(n, Vec3::ZERO);
    sc.any_hit.clear();
    sc.any_hit.resize(n, false);
    sc.path.clear();
    sc.path.resize(n, 0);
    sc.tile = (x0, y0, tw);
    let eye = scene.camera.eye.as_vec3();
    let sample_weight = Vec3::splat(1.0 / s.spp as f32);
    let max_level = if prep.secondary { s.max_depth } else { 0 };
    for sample in 0..s.spp {
        sc.current.reset(n, L::N);
        let mut k = 0;
        {
            let mut rays = sc.current.rays.slices();
            // Camera rays in blocks of one packet: 2 x 2, 4 x 2 or 4 x 4 pixels, directions
            // computed a block at a time in f32 lanes (the reference computes the same
            // formula, `Camera::direction`, in f64: the two differ by f32 rounding).
            let (bw, bh) = match L::N {
                4 => (2, 2),
                8 => (4, 2),
                _ => (4, 4),
            };
            let (right, up, forward) = scene.camera.frame();
            let tan = scene.camera.tan_half_fov();
            let aspect = s.width as f64 / s.height as f64;
            let (kx, ky) = (
                2.0 * tan * aspect / s.width as f64,
                2.0 * tan / s.height as f64,
            );
            // d = forward + right (fx kx − tan aspect) + up (tan − fy ky), then normalised.
            let base = (forward - right * (tan * aspect) + up * tan).as_vec3();
            let (rx, uy) = ((right * kx).as_vec3(), (up * -ky).as_vec3());
            let mut fxs = [0.0f32; 16];
            let mut fys = [0.0f32; 16];
            for by in (0..th).step_by(bh) {
                for bx in (0..tw).step_by(bw) {
                    let start = k;
                    let mut c = 0;
                    for yy in by..(by + bh as u32).min(th) {
                        for xx in bx..(bx + bw as u32).min(tw) {
                            let (dx, dy) = pixel_sample(s.seed, x0 + xx, y0 + yy, sample, s.spp);
                            fxs[c] = ((x0 + xx) as f64 + dx) as f32;
                            fys[c] = ((y0 + yy) as f64 + dy) as f32;
                            sc.current.info[k] = RayInfo {
                                pixel: yy * tw + xx,
                                weight: sample_weight,
                            };
                            if prep.sampled {
                                sc.current.keys[k] = root_key(sample);
                                sc.current.diffuse[k] = false;
                            }
                            c += 1;
                            k += 1;
                        }
                    }
                    let (fx, fy) = (L::load(&fxs), L::load(&fys));
                    let d = arr3(|a| {
                        fx.mul_add(
                            L::splat(rx[a]),
                            fy.mul_add(L::splat(uy[a]), L::splat(base[a])),
                        )
                    });
                    let inv =
                        L::splat(1.0) / d[0].mul_add(d[0], d[1].mul_add(d[1], d[2] * d[2])).sqrt();
                    let mut lanes = [[0.0f32; 16]; 3];
                    for a in 0..3 {
                        (d[a] * inv).store(&mut lanes[a]);
                    }
                    let [lx, ly, lz] = &lanes;
                    for (i, ((x, y), z)) in lx.iter().zip(ly).zip(lz).take(c).enumerate() {
                        rays.set(start + i, eye, Vec3::new(*x, *y, *z), f32::INFINITY);
                    }
                }
            }
        }
        sc.current.finish(k, L::N);
        sc.rays.primary += sc.current.len() as u64;
        let mut level = 0;
        loop {
            crate::accel::lane_stats::set_level(level);
            trace_closest::<L>(&prep.accel, &sc.current.rays, &mut sc.hits);
            if !scene.area_lights.is_empty() {
                see_emitters(prep, sc);
            }
            if level == 0 {
                let n = sc.current.len();
                for (info, &tri) in sc.current.info[..n].iter().zip(&sc.hits.tri) {
                    sc.any_hit[info.pixel as usize] |= tri != NO_HIT;
                }
            }
            shade_level::<L>(prep, sc, level, level < max_level);
            if sc.next.len() == 0 {
                break;
            }
            std::mem::swap(&mut sc.current, &mut sc.next);
            level += 1;
        }
    }
    sc.background += sc.any_hit.iter().filter(|h| !**h).count() as u64;
}

/// Shades the current batch's hits into the accumulators; spawns children into `sc.next`
/// when `spawn` (the level is below the maximum depth).
#[inline(never)]
fn shade_level<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32, spawn: bool) {
    gather_surfaces::<L>(prep, sc, level);
    for li in 0..prep.scene.lights.len() {
        light_surfaces::<L>(prep, sc, level, li);
    }
    if prep.occlusion || !prep.scene.area_lights.is_empty() {
        scattered_shadows::<L>(prep, sc, level);
    }
    // Children one surface can spawn at this level (the reset sizes the next batch for all).
    let s = &prep.scene.settings;
    let per_surface =
        2 + if prep.glossy && level < s.glossy_depth {
            s.glossy_samples as usize
        } else {
            0
        } + if level < s.gi_depth {
            s.gi_samples as usize
        } else {
            0
        };
    let n = if spawn {
        sc.surfaces.len() * per_surface
    } else {
        0
    };
    sc.next.reset(n, L::N);
    let len = match (spawn, prep.sampled) {
        (false, _) => 0,
        // Whitted batches are not regrouped: their mirror and glass rays stay coherent in
        // tile order, and regrouping them measured slower on the seed room (PERF.md).
        (true, false) => spawn_whitted(prep, &sc.surfaces, &mut sc.next, &mut sc.rays),
        (true, true) => {
            let len = spawn_sampled(prep, sc, level);
            if prep.options.regroup {
                regroup_by_octant(&mut sc.next, &mut sc.spare, len, L::N);
            }
            len
        }
    };
    sc.next.finish(len, L::N);
}

/// Reorders the first `len` rays of `batch` by the octant of their direction (a stable
/// counting sort through `spare`, which is swapped in), so that a packet holds rays whose
/// traversals agree on the order of children and on which boxes they can meet.
fn regroup_by_octant(batch: &mut RayBatch, spare: &mut RayBatch, len: usize, lanes: usize) {
    let d = &batch.rays.d;
    let octant = |i: usize| {
        (d[0][i] < 0.0) as usize | ((d[1][i] < 0.0) as usize) << 1 | ((d[2][i] < 0.0) as usize) << 2
    };
    let mut start = [0usize; 9];
    for i in 0..len {
        start[octant(i) + 1] += 1;
    }
    for o in 0..8 {
        start[o + 1] += start[o];
    }
    spare.reset(len, lanes);
    {
        let mut out = spare.rays.slices();
        for i in 0..len {
            let o = octant(i);
            let j = start[o];
            start[o] += 1;
            out.set(
                j,
                batch.rays.origin(i),
                batch.rays.dir(i),
                batch.rays.t_max[i],
            );
            spare.info[j] = batch.info[i];
            spare.keys[j] = batch.keys[i];
            spare.diffuse[j] = batch.diffuse[i];
        }
    }
    std::mem::swap(batch, spare);
}

/// The image pixel of tile pixel `pixel`, as the key of its random numbers.
fn pixel_key(prep: &Prepared, tile: (u32, u32, u32), pixel: u32) -> PixelKey {
    PixelKey {
        seed: prep.scene.settings.seed,
        x: tile.0 + pixel % tile.2,
        y: tile.1 + pixel / tile.2,
    }
}

/// Rays that meet an area light before their nearest triangle end there: they add its
/// radiance (unless diffuse inter-reflection spawned them) and are marked [`EMITTER_HIT`].
fn see_emitters(prep: &Prepared, sc: &mut Scratch) {
    let batch = &sc.current;
    for i in 0..batch.len() {
        let (o, d) = (
            batch.rays.origin(i).as_dvec3(),
            batch.rays.dir(i).as_dvec3(),
        );
        let t = sc.hits.t[i];
        let t_max = if sc.hits.tri[i] == NO_HIT {
            f64::INFINITY
        } else {
            t as f64
        };
        if let Some((_, radiance)) = emitter_seen(&prep.scene.area_lights, o, d, t_max) {
            sc.hits.tri[i] = EMITTER_HIT;
            if !(prep.sampled && batch.diffuse[i]) {
                let info = batch.info[i];
                sc.accum[info.pixel as usize] += info.weight * radiance.as_vec3();
            }
        }
    }
}

/// Marks an ambient-occlusion ray in `ScatteredShadows::event`.
const AO_EVENT: u32 = u32::MAX;

/// Marks a ray that ended on an area light in `HitSoa::tri`.
const EMITTER_HIT: u32 = NO_HIT - 1;

/// Ambient occlusion and area-light shadow rays of the current level's surfaces: generated
/// one surface at a time by the same keyed functions as the reference's
/// (`render::effects`), traced as packets through the scene's tree, and the unblocked ones'
/// contributions added.
fn scattered_shadows<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    let s = &prep.scene.settings;
    let sf = &sc.surfaces;
    let batch = &sc.current;
    let ex = &mut sc.scattered;
    ex.clear();
    let ao = if prep.occlusion { s.ao_samples } else { 0 };
    let per_surface = ao as usize + prep.scene.area_lights.len() * s.light_samples as usize;
    ex.rays.reset(sf.len() * per_surface, L::N);
    {
        let mut rays = ex.rays.slices();
        let mut k = 0;
        for (j, si) in sf.info[..sf.len()].iter().enumerate() {
            if si.material == NO_MATERIAL {
                continue;
            }
            let m = &prep.materials[si.material as usize];
            let pk = pixel_key(prep, sc.tile, si.pixel);
            let key = batch.keys[j];
            let (p, n, d) = (sf.p(j), sf.n(j), sf.d(j));
            let so = p + n * sf.offset[j];
            let (p64, n64, d64, so64) = (p.as_dvec3(), n.as_dvec3(), d.as_dvec3(), so.as_dvec3());
            if ao > 0 && m.ambient != Vec3::ZERO {
                let share = si.weight * m.ambient / ao as f32;
                for i in 0..ao {
                    let dir = occlusion_direction(&pk, key, i, n64).as_vec3();
                    rays.set(k, so, dir, s.ao_distance);
                    ex.pixel.push(si.pixel);
                    ex.contribution.push(share);
                    ex.event.push((AO_EVENT, i));
                    k += 1;
                }
            }
            let highlight = m.kind.has_highlight();
            for (qi, quad) in prep.scene.area_lights.iter().enumerate() {
                for jj in 0..s.light_samples {
                    let q = area_light_point(&pk, key, qi, jj, s.light_samples, quad);
                    let Some(term) = area_light_term(
                        s.physical,
                        quad,
                        s.light_samples,
                        q,
                        p64,
                        n64,
                        d64,
                        m.kd.as_dvec3(),
                        m.ks.as_dvec3(),
                        m.ns as f64,
                        highlight,
                    ) else {
                        continue;
                    };
                    let to_light = q - so64;
                    let dist = to_light.length();
                    let dir = to_light / dist;
                    let (t_min, t_max) = shadow_segment(so64, q, dist);
                    // The segment (t_min, t_max) from `so`, as a ray from its start.
                    let start = (so64 + dir * t_min).as_vec3();
                    rays.set(k, start, dir.as_vec3(), (t_max - t_min) as f32);
                    ex.pixel.push(si.pixel);
                    ex.contribution.push(si.weight * term.as_vec3());
                    ex.event.push((qi as u32, jj));
                    k += 1;
                }
            }
        }
        ex.len = k;
    }
    ex.rays.finish(ex.len, L::N);
    if ex.len == 0 {
        return;
    }
    trace_occluded::<L>(&prep.accel, &ex.rays, &mut sc.blocked);
    let ao_rays = ex.event[..ex.len]
        .iter()
        .filter(|e| e.0 == AO_EVENT)
        .count() as u64;
    sc.rays.occlusion += ao_rays;
    sc.rays.shadow += ex.len as u64 - ao_rays;
    let record = prep.options.record_paths;
    for i in 0..ex.len {
        let px = ex.pixel[i] as usize;
        let blocked = sc.blocked[i] != 0;
        if record {
            let event = match ex.event[i] {
                (AO_EVENT, r) => path::occlusion(level, r, blocked),
                (qi, j) => path::area_shadow(level, qi as usize, j, blocked),
            };
            sc.path[px] = sc.path[px].wrapping_add(event);
        }
        if !blocked {
            sc.accum[px] += ex.contribution[i];
        }
    }
}

/// Adds the background, constant colours and ambient terms of the current batch's rays, and
/// fills `sc.surfaces` (one per ray), `L` rays at a time: a scalar gather of each lane's
/// triangle and material, then the geometry in SIMD.
#[inline(never)]
// The lane index addresses a dozen per-lane arrays at once; an iterator would hide that.
#[allow(clippy::needless_range_loop)]
fn gather_surfaces<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    let tris = &prep.accel.tris;
    let background = prep.scene.settings.background;
    let record = prep.options.record_paths;
    let batch = &sc.current;
    let count = batch.len();
    let sf = &mut sc.surfaces;
    let accum = &mut sc.accum[..];
    sf.reset(count, L::N);
    // Every array as a slice bound once: reached through the structs, each store made the
    // compiler reload the other arrays' pointers.
    let (out_p, out_n, out_d) = (slices(&mut sf.p), slices(&mut sf.n), slices(&mut sf.d));
    let (out_kd, out_ks) = (slices(&mut sf.w_kd), slices(&mut sf.w_ks));
    let (out_offset, out_ns, out_info) = (&mut sf.offset[..], &mut sf.ns[..], &mut sf.info[..]);
    let (in_info, hit_tri, hit_t) = (&batch.info[..], &sc.hits.tri[..], &sc.hits.t[..]);
    let (tri_material, tri_source) = (&tris.material[..], &tris.source[..]);
    let normals = [
        &tris.normal[0][..],
        &tris.normal[1][..],
        &tris.normal[2][..],
    ];
    let path_sig = &mut sc.path[..];
    let zero = L::splat(0.0);
    // Per lane: normal (3), Kd (3), Ks highlight (3), Ns, weight (3).
    let mut g = [[0.0f32; 16]; 13];
    for start in (0..count).step_by(L::N) {
        let lanes = (count - start).min(L::N);
        for row in g.iter_mut() {
            row[..L::N].fill(0.0);
        }
        for lane in 0..lanes {
            let i = start + lane;
            let info = in_info[i];
            let (px, w) = (info.pixel as usize, info.weight);
            let tri = hit_tri[i];
            if record {
                let id = match tri {
                    NO_HIT => path::MISS,
                    EMITTER_HIT => path::EMITTER,
                    _ => tri_source[tri as usize] as u64,
                };
                path_sig[px] = path_sig[px].wrapping_add(path::hit(level, id));
            }
            let mut material = NO_MATERIAL;
            if tri == NO_HIT {
                accum[px] += w * background;
            } else if tri != EMITTER_HIT {
                let t = tri as usize;
                let m = &prep.materials[tri_material[t] as usize];
                if m.kind == MaterialKind::Constant {
                    accum[px] += w * m.kd;
                } else {
                    accum[px] += w * m.at_hit;
                    material = tri_material[t];
                    for k in 0..3 {
                        g[k][lane] = normals[k][t];
                        g[3 + k][lane] = m.kd_light[k];
                        g[6 + k][lane] = m.ks_light[k];
                        g[10 + k][lane] = w[k];
                    }
                    g[9][lane] = m.ns;
                }
            }
            out_info[i] = SurfaceInfo {
                pixel: info.pixel,
                material,
                entering: false,
                weight: w,
            };
        }
        let o = arr3(|k| L::load(&batch.rays.o[k][start..]));
        let d = arr3(|k| L::load(&batch.rays.d[k][start..]));
        let t = L::load(&hit_t[start..]);
        // Misses have t = ∞: keep their point finite (their normal is zero, so it is unused).
        let t = t.lt(L::splat(f32::INFINITY)).select(t, zero);
        let p = arr3(|k| d[k].mul_add(t, o[k]));
        let n = arr3(|k| L::load(&g[k]));
        let n_dot_d = n[0].mul_add(d[0], n[1].mul_add(d[1], n[2] * d[2]));
        let entering = n_dot_d.lt(zero);
        let nf = arr3(|k| entering.select(n[k], -n[k]));
        let magnitude = p[0]
            .abs()
            .max(p[1].abs())
            .max(p[2].abs())
            .max(o[0].abs().max(o[1].abs()).max(o[2].abs()));
        let offset = offset_distance_lanes(magnitude);
        for k in 0..3 {
            let w = L::load(&g[10 + k]);
            p[k].store(&mut out_p[k][start..]);
            nf[k].store(&mut out_n[k][start..]);
            d[k].store(&mut out_d[k][start..]);
            (w * L::load(&g[3 + k])).store(&mut out_kd[k][start..]);
            (w * L::load(&g[6 + k])).store(&mut out_ks[k][start..]);
        }
        offset.store(&mut out_offset[start..]);
        L::load(&g[9]).store(&mut out_ns[start..]);
        let mut bits = entering.bitmask();
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if lane < lanes {
                out_info[start + lane].entering = true;
            }
        }
    }
}

/// The three coordinate arrays as slices.
fn slices(a: &mut [Vec<f32>; 3]) -> [&mut [f32]; 3] {
    a.each_mut().map(|v| &mut v[..])
}

/// One light, in bulk: for `L` surfaces at a time, the direction to the light, N·L, the
/// shadow ray and the Phong term (`I × (w·Kd·N·L + w·Ks·max(0, R·V)^Ns)`); the shadow rays of
/// the lanes facing the light are traced for occlusion, and unblocked ones add their term.
#[inline(never)]
fn light_surfaces<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32, li: usize) {
    let light = prep.scene.lights[li];
    let sf = &sc.surfaces;
    let sh = &mut sc.shadow;
    let count = sf.len();
    let padded = count.next_multiple_of(L::N);
    sh.rays.reset(count, L::N);
    for c in sh.contribution.iter_mut().chain([&mut sh.t_min]) {
        if c.len() < padded {
            c.resize(padded, 0.0);
        }
    }
    sh.facing.clear();
    sh.facing.resize(padded / L::N, 0);
    // Slices bound once (see `gather_surfaces`).
    let (sp, sn, sd) = (
        sf.p.each_ref().map(|v| &v[..]),
        sf.n.each_ref().map(|v| &v[..]),
        sf.d.each_ref().map(|v| &v[..]),
    );
    let (s_kd, s_ks) = (
        sf.w_kd.each_ref().map(|v| &v[..]),
        sf.w_ks.each_ref().map(|v| &v[..]),
    );
    let (s_offset, s_ns) = (&sf.offset[..], &sf.ns[..]);
    let (facing_out, t_min_out) = (&mut sh.facing[..], &mut sh.t_min[..]);
    let contribution_out = slices(&mut sh.contribution);
    let lp = arr3(|k| L::splat(light.position[k]));
    let intensity = arr3(|k| L::splat(light.color[k]));
    let lp_magnitude = L::splat(light.position.abs().max_element());
    let physical = prep.scene.settings.physical;
    let zero = L::splat(0.0);
    let mut cast = 0;
    {
        let rays = sh.rays.slices();
        for start in (0..count).step_by(L::N) {
            let p = arr3(|k| L::load(&sp[k][start..]));
            let n = arr3(|k| L::load(&sn[k][start..]));
            let to_l = [lp[0] - p[0], lp[1] - p[1], lp[2] - p[2]];
            let len2 = to_l[0].mul_add(to_l[0], to_l[1].mul_add(to_l[1], to_l[2] * to_l[2]));
            let inv_len = L::splat(1.0) / len2.sqrt();
            // Physical mode: point lights fall off with the square of the distance.
            let falloff = if physical {
                L::splat(1.0) / len2
            } else {
                L::splat(1.0)
            };
            let l = arr3(|k| to_l[k] * inv_len);
            let n_dot_l = n[0].mul_add(l[0], n[1].mul_add(l[1], n[2] * l[2]));
            let facing = n_dot_l.gt(zero);
            let bits = facing.bitmask();
            facing_out[start / L::N] = bits;
            if bits == 0 {
                rays.t_max[start..start + L::N].fill(0.0);
                continue;
            }
            cast += bits.count_ones();
            // Shadow segment: from the light to the offset origin, trimmed at both ends by the
            // offset rule (`offset::shadow_segment`, as the reference's, reversed).
            let off = L::load(&s_offset[start..]);
            let so = arr3(|k| n[k].mul_add(off, p[k]));
            let t = [lp[0] - so[0], lp[1] - so[1], lp[2] - so[2]];
            let dist = t[0].mul_add(t[0], t[1].mul_add(t[1], t[2] * t[2])).sqrt();
            let inv_dist = L::splat(1.0) / dist;
            let magnitude = so[0]
                .abs()
                .max(so[1].abs())
                .max(so[2].abs())
                .max(lp_magnitude);
            let trim = offset_distance_lanes(magnitude);
            trim.store(&mut t_min_out[start..]);
            // Phong: R = 2 (N·L) N − L; V = −D, so R·V = −(R·D). The highlight (and its
            // costly power) only where some lane has one: walls of Ks = 0 skip it.
            let w_ks = arr3(|k| L::load(&s_ks[k][start..]));
            let has_highlight = (w_ks[0].gt(zero) | w_ks[1].gt(zero) | w_ks[2].gt(zero)) & facing;
            let spec = if has_highlight.any() {
                let d = arr3(|k| L::load(&sd[k][start..]));
                let two_ndl = n_dot_l + n_dot_l;
                let r = arr3(|k| two_ndl.mul_sub(n[k], l[k]));
                let r_dot_v = -(r[0].mul_add(d[0], r[1].mul_add(d[1], r[2] * d[2])));
                let positive = r_dot_v.gt(zero);
                let base = positive.select(r_dot_v, L::splat(0.5));
                positive.select(base.powf(L::load(&s_ns[start..])), zero)
            } else {
                zero
            };
            for k in 0..3 {
                let w_kd = L::load(&s_kd[k][start..]);
                let term = intensity[k] * falloff * w_kd.mul_add(n_dot_l, w_ks[k] * spec);
                term.store(&mut contribution_out[k][start..]);
                (-(t[k] * inv_dist)).store(&mut rays.d[k][start..]);
            }
            facing
                .select(dist - trim, zero)
                .store(&mut rays.t_max[start..]);
        }
    }
    sh.rays.finish(count, L::N);
    if cast == 0 {
        return;
    }
    sc.rays.shadow += cast as u64;
    let accel = match &prep.shadow_accel[li] {
        ShadowAccel::Scene => Some(&prep.accel),
        ShadowAccel::Occluders(a) => Some(&**a),
        ShadowAccel::Unblockable => None,
    };
    if let Some(accel) = accel {
        trace_occluded_from::<L>(accel, light.position, &sh.rays, &sh.t_min, &mut sc.blocked);
    } else {
        sc.blocked.clear();
        sc.blocked.resize(padded, 0);
    }
    let record = prep.options.record_paths;
    // Slices bound once: through the structs, every store into `accum` made the compiler
    // reload the other arrays' pointers.
    let (info, blocked, accum) = (&sf.info[..], &sc.blocked[..], &mut sc.accum[..]);
    let [c0, c1, c2] = &sh.contribution;
    let (c0, c1, c2) = (&c0[..], &c1[..], &c2[..]);
    for (packet, &bits) in sh.facing.iter().enumerate() {
        let mut b = bits;
        while b != 0 {
            let e = packet * L::N + b.trailing_zeros() as usize;
            b &= b - 1;
            let px = info[e].pixel as usize;
            let is_blocked = blocked[e] != 0;
            if record {
                sc.path[px] = sc.path[px].wrapping_add(path::shadow(level, li, is_blocked));
            }
            if !is_blocked {
                accum[px] += Vec3::new(c0[e], c1[e], c2[e]);
            }
        }
    }
}

/// Reflected and refracted rays of the surfaces into `next` (reset for 2 rays per surface);
/// returns how many were written. For scenes that sample nothing: [`spawn_sampled`] does the
/// same and more, but its closures, which the compiler does not inline, made this pass twice
/// as slow on the seed room.
#[inline(never)]
fn spawn_whitted(
    prep: &Prepared,
    sf: &SurfaceSoa,
    next: &mut RayBatch,
    counts: &mut RayCounts,
) -> usize {
    let min_weight = prep.options.min_weight;
    let keep = |w: Vec3| w.max_element() > 0.0 && w.max_element() >= min_weight;
    let mut rays = next.rays.slices();
    let info = &mut next.info[..];
    let mut k = 0;
    let mut emit = |o: Vec3, d: Vec3, pixel: u32, weight: Vec3| {
        rays.set(k, o, d, f32::INFINITY);
        info[k] = RayInfo { pixel, weight };
        k += 1;
    };
    // Slices bound once (see `gather_surfaces`).
    let (sp, sn, sd) = (
        sf.p.each_ref().map(|v| &v[..]),
        sf.n.each_ref().map(|v| &v[..]),
        sf.d.each_ref().map(|v| &v[..]),
    );
    let (s_offset, materials) = (&sf.offset[..], &prep.materials[..]);
    let at = |a: &[&[f32]; 3], j: usize| Vec3::new(a[0][j], a[1][j], a[2][j]);
    for (j, si) in sf.info[..sf.len()].iter().enumerate() {
        if si.material == NO_MATERIAL {
            continue;
        }
        let m = &materials[si.material as usize];
        if !m.kind.reflects() {
            continue;
        }
        let (p, n, d, off) = (at(&sp, j), at(&sn, j), at(&sd, j), s_offset[j]);
        match m.kind {
            MaterialKind::Mirror => {
                let cw = si.weight * m.ks;
                if keep(cw) {
                    let r = d - n * (2.0 * d.dot(n));
                    emit(p + n * off, r, si.pixel, cw);
                    counts.reflection += 1;
                }
            }
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                let (n1, n2) = if si.entering {
                    (1.0, m.ni)
                } else {
                    (m.ni, 1.0)
                };
                let (reflectance, transmitted) = refract_f32(d, n, n1, n2);
                let rw = si.weight * reflectance;
                if reflectance > 0.0 && keep(rw) {
                    let r = d - n * (2.0 * d.dot(n));
                    emit(p + n * off, r, si.pixel, rw);
                    counts.reflection += 1;
                }
                if let (MaterialKind::Glass, Some(t)) = (m.kind, transmitted) {
                    let tw = si.weight * m.tf * (1.0 - reflectance);
                    if keep(tw) {
                        emit(p - n * off, t, si.pixel, tw);
                        counts.refraction += 1;
                    }
                }
            }
            _ => {}
        }
    }
    k
}

/// Reflected, refracted, glossy and inter-reflection rays of the current level's surfaces into
/// `sc.next` (reset for enough rays), with their path keys; returns how many were written.
#[inline(never)]
fn spawn_sampled(prep: &Prepared, sc: &mut Scratch, level: u32) -> usize {
    let s = &prep.scene.settings;
    let min_weight = prep.options.min_weight;
    let keep = |w: Vec3| w.max_element() > 0.0 && w.max_element() >= min_weight;
    let sampled = prep.sampled;
    let glossy_level = level < s.glossy_depth;
    let gi = s.gi_samples > 0 && level < s.gi_depth;
    let (sf, current, next, counts, tile) = (
        &sc.surfaces,
        &sc.current,
        &mut sc.next,
        &mut sc.rays,
        sc.tile,
    );
    let mut rays = next.rays.slices();
    let (info, keys, diffuse) = (
        &mut next.info[..],
        &mut next.keys[..],
        &mut next.diffuse[..],
    );
    let mut k = 0;
    let mut emit = |o: Vec3, d: Vec3, pixel: u32, weight: Vec3, key: u64, from_diffuse: bool| {
        rays.set(k, o, d, f32::INFINITY);
        info[k] = RayInfo { pixel, weight };
        if sampled {
            keys[k] = key;
            diffuse[k] = from_diffuse;
        }
        k += 1;
    };
    for (j, si) in sf.info[..sf.len()].iter().enumerate() {
        if si.material == NO_MATERIAL {
            continue;
        }
        let m = &prep.materials[si.material as usize];
        let gi_here = gi && m.kd != Vec3::ZERO;
        if !m.kind.reflects() && !gi_here {
            continue;
        }
        let (p, n, d, off) = (sf.p(j), sf.n(j), sf.d(j), sf.offset[j]);
        let key = if sampled { current.keys[j] } else { 0 };
        let pk = pixel_key(prep, tile, si.pixel);
        // A reflection of weight `w`: one mirror ray, or glossy samples from the Ns lobe.
        let mut reflect = |w: Vec3, counts: &mut RayCounts| {
            if m.glossy && glossy_level {
                let share = w / s.glossy_samples as f32;
                if !keep(share) {
                    return;
                }
                let r = (d - n * (2.0 * d.dot(n))).as_dvec3();
                for i in 0..s.glossy_samples {
                    let (child, dir) = glossy_direction(&pk, key, i, r, n.as_dvec3(), m.ns as f64);
                    if let Some(dir) = dir {
                        emit(p + n * off, dir.as_vec3(), si.pixel, share, child, false);
                        counts.glossy += 1;
                    }
                }
            } else if keep(w) {
                let r = d - n * (2.0 * d.dot(n));
                let child = if sampled {
                    child_key(key, slot::REFLECT)
                } else {
                    0
                };
                emit(p + n * off, r, si.pixel, w, child, false);
                counts.reflection += 1;
            }
        };
        match m.kind {
            MaterialKind::Mirror => reflect(si.weight * m.ks, counts),
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                let (n1, n2) = if si.entering {
                    (1.0, m.ni)
                } else {
                    (m.ni, 1.0)
                };
                let (reflectance, transmitted) = refract_f32(d, n, n1, n2);
                if reflectance > 0.0 {
                    reflect(si.weight * reflectance, counts);
                }
                if let (MaterialKind::Glass, Some(t)) = (m.kind, transmitted) {
                    let tw = si.weight * m.tf * (1.0 - reflectance);
                    if keep(tw) {
                        let child = if sampled {
                            child_key(key, slot::REFRACT)
                        } else {
                            0
                        };
                        emit(p - n * off, t, si.pixel, tw, child, false);
                        counts.refraction += 1;
                    }
                }
            }
            _ => {}
        }
        if gi_here {
            let (n64, kd) = (n.as_dvec3(), m.kd.as_dvec3());
            for i in 0..s.gi_samples {
                if let Some((child, dir, w)) =
                    diffuse_child(&pk, key, i, s.gi_samples, level, n64, kd)
                {
                    let cw = si.weight * w.as_vec3();
                    if keep(cw) {
                        emit(p + n * off, dir.as_vec3(), si.pixel, cw, child, true);
                        counts.diffuse += 1;
                    }
                }
            }
        }
    }
    k
}

/// The nearest hit of every pixel centre's camera ray, row-major: (scene triangle index or
/// [`NO_HIT`], distance). For checking the packet kernels against the reference.
pub fn primary_hits(prep: &Prepared) -> Vec<(u32, f32)> {
    let s = &prep.scene.settings;
    let cam = &prep.scene.camera;
    (0..s.height)
        .into_par_iter()
        .flat_map_iter(|y| {
            let mut rays = RaySoa::default();
            let mut hits = HitSoa::default();
            rays.reset(s.width as usize, 8);
            let mut slices = rays.slices();
            for x in 0..s.width {
                let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, s.width, s.height);
                slices.set(x as usize, cam.eye.as_vec3(), d.as_vec3(), f32::INFINITY);
            }
            rays.finish(s.width as usize, 8);
            trace_closest::<wide::f32x8>(&prep.accel, &rays, &mut hits);
            (0..s.width as usize)
                .map(|i| match hits.tri[i] {
                    NO_HIT => (NO_HIT, f32::INFINITY),
                    t => (prep.accel.tris.source[t as usize], hits.t[i]),
                })
                .collect::<Vec<_>>()
        })
        .collect()
}
