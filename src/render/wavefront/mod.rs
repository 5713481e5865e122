//! The packet engine: wavefronts of ray packets per recursion level, tile by tile.
//!
//! The image is cut into bands of `tile` rows (rayon runs bands in parallel; each band is a
//! contiguous slice of the image, so no locking) and each band into `tile`-wide tiles. A tile
//! is rendered level by level (`render_tile`):
//!
//! 1. level 0 is the camera rays, in 4 x 4 (16 lanes), 4 x 2 or 2 x 2 pixel blocks so that
//!    consecutive packets are coherent;
//! 2. the whole batch is traced to nearest hits ([`trace_closest`]);
//! 3. `gather_surfaces`: misses add the background, constant materials their colour, every
//!    other hit its emitted and ambient terms and a surface record (`batches::SurfaceSoa`);
//! 4. `light_surfaces`: for each point light a shadow batch holds the surfaces with N·L > 0;
//!    it is traced for occlusion from the light, through that light's occluder tree, and the
//!    Phong terms (computed SIMD over the batch) of the unblocked ones are added; area-light
//!    samples and occlusion rays follow (`sampled`);
//! 5. mirrors, glass, glossy and diffuse surfaces spawn the next level's rays into a compacted
//!    batch (`spawn`).
//!
//! With [`TraceOrder::DepthFirst`] a flat Whitted scene's tile is traced packet by packet
//! instead (`depth_first`), through the same per-packet shading helpers, and the tiles are
//! larger unless the options say otherwise ([`LEVEL_TILE`], [`DEPTH_FIRST_TILE`]).
//!
//! Every buffer lives in a per-thread [`Scratch`] reused across levels and tiles: no
//! allocation per ray. Weights multiply down the levels, so each level adds
//! `weight × local shading` straight into the tile's accumulators.

mod batches;
mod depth_first;
#[doc(hidden)]
pub mod passes;
mod prepare;
mod sampled;
mod shade;
mod shadows;
mod spawn;

pub use batches::Scratch;
pub use prepare::Prepared;

use batches::{RayBatch, RayInfo};
use sampled::{scattered_shadows, see_emitters};
use shade::{gather_surfaces, light_surfaces};
use spawn::{regroup_by_octant, spawn_sampled, spawn_whitted};

use glam::Vec3;
use rayon::prelude::*;

use super::sampling::pixel_sample;
use super::sampling::root_key;
use super::{Progress, RayCounts, Traced};
use crate::accel::lanes::{MAX_LANES, arr3};
use crate::accel::packet::trace_closest;
use crate::accel::{AccelOptions, HitSoa, Lanes, NO_HIT, RaySoa};
use crate::film::Image;

/// Lanes per packet. The default is 16 where the build has AVX-512 (one register) or AVX2
/// (two): measured fastest on both (PERF.md, sessions 2 and 12: on a Zen 3, 16 lanes in two
/// AVX2 registers rendered the seed room in 0.92-0.93 of the time of 8 and the 1 M-triangle
/// case in 0.98-0.99), else 8.
///
/// [`PacketWidth::for_triangles`], the CLI's default, picks 32 for small scenes on AVX-512.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PacketWidth {
    Four,
    Eight,
    Sixteen,
    ThirtyTwo,
}

impl Default for PacketWidth {
    fn default() -> Self {
        if cfg!(any(target_feature = "avx512f", target_feature = "avx2")) {
            PacketWidth::Sixteen
        } else {
            PacketWidth::Eight
        }
    }
}

/// Scenes of at most this many triangles get 32 lanes by default where the build has
/// AVX-512 ([`PacketWidth::for_triangles`]).
pub const WIDE_PACKET_SCENE: usize = 1 << 19;

impl PacketWidth {
    /// The default width for a scene of `triangles` triangles: 32 lanes (two AVX-512
    /// registers) for scenes of at most [`WIDE_PACKET_SCENE`] triangles where the build has
    /// AVX-512, else [`PacketWidth::default`]. On a Zen 5 (PERF.md, session 18), 32 lanes
    /// rendered the seed room in 0.96-0.97 of the time of 16 lanes, the Cornell box, glossy
    /// room and small meshes in 0.91-0.98, spheres of 100 k, 300 k and 500 k triangles in the
    /// room in 0.96, 0.99 and 0.99, and the 1 M-triangle sphere in 1.02: a larger packet
    /// shares each node and triangle test between more rays, until the mesh no longer fits in
    /// the caches.
    pub fn for_triangles(triangles: usize) -> Self {
        if cfg!(target_feature = "avx512f") && triangles <= WIDE_PACKET_SCENE {
            PacketWidth::ThirtyTwo
        } else {
            PacketWidth::default()
        }
    }

    pub fn lanes(self) -> usize {
        match self {
            PacketWidth::Four => 4,
            PacketWidth::Eight => 8,
            PacketWidth::Sixteen => 16,
            PacketWidth::ThirtyTwo => 32,
        }
    }
}

/// How the packet engine runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PacketOptions {
    /// Side of a square tile in pixels (the bands are this many rows high); `None`: the
    /// order's own, [`LEVEL_TILE`] or [`DEPTH_FIRST_TILE`].
    pub tile: Option<u32>,
    /// Rays per packet (SIMD lanes).
    pub lanes: PacketWidth,
    pub accel: AccelOptions,
    /// Drop a child ray whose largest weight component is below this. 0 (the default) drops
    /// only children of weight exactly zero, which cannot change the image.
    pub min_weight: f32,
    /// Reorder sampled (glossy, inter-reflection) batches by ray direction octant: 10-18 %
    /// faster on the glossy seed room and a 74k-triangle cathedral with inter-reflection
    /// (PERF.md); the image is the same.
    pub regroup: bool,
    /// In what order a tile's rays are traced.
    pub order: TraceOrder,
}

/// The tile side level by level: a tile's batches stay in the caches (PERF.md: 64 measured
/// 1.17x slower on the seed room).
pub const LEVEL_TILE: u32 = 16;

/// The tile side depth first, which holds no batches but those of the rays it defers: fewer,
/// larger tiles drain fuller deferred batches and pay each tile's fixed costs less often
/// (PERF.md: against 16, the seed room 0.954, the 1 M case 0.958).
pub const DEPTH_FIRST_TILE: u32 = 64;

/// In what order the packet engine traces a tile's rays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TraceOrder {
    /// As wavefronts, one per recursion level: each level's whole batch traced to its nearest
    /// hits, shaded pass by pass, its children compacted into the next level's batch.
    #[default]
    Level,
    /// Packet by packet, depth first (`depth_first`): each camera packet traced and shaded
    /// with its shadow packets, then its reflection and refraction packets, recursively.
    /// Flat Whitted scenes only; others are traced level by level.
    DepthFirst,
}

impl Default for PacketOptions {
    fn default() -> Self {
        PacketOptions {
            tile: None,
            lanes: PacketWidth::default(),
            accel: AccelOptions::default(),
            min_weight: 0.0,
            regroup: true,
            order: TraceOrder::Level,
        }
    }
}

/// Traces a prepared scene with packets of its options' lane count, on the current rayon
/// pool (`render::render_with` times it).
pub fn trace(prep: &Prepared, progress: Progress) -> Traced {
    match prep.options.lanes {
        PacketWidth::Four => render_prepared::<wide::f32x4>(prep, progress),
        PacketWidth::Eight => render_prepared::<wide::f32x8>(prep, progress),
        PacketWidth::Sixteen => render_prepared::<wide::f32x16>(prep, progress),
        PacketWidth::ThirtyTwo => render_prepared::<crate::accel::lanes::F32x32>(prep, progress),
    }
}

/// What one band of tiles adds to the totals.
struct BandTotals {
    rays: RayCounts,
    background_pixels: u64,
    path_signatures: Vec<u64>,
    peak_level_rays: usize,
}

/// Renders a prepared scene with `L`-lane packets.
pub fn render_prepared<L: Lanes>(prep: &Prepared, progress: Progress) -> Traced {
    let s = &prep.scene.settings;
    let window = s.window();
    let depth_first = prep.options.order == TraceOrder::DepthFirst && depth_first::serves(prep);
    let tile = (prep.options.tile)
        .unwrap_or(if depth_first {
            DEPTH_FIRST_TILE
        } else {
            LEVEL_TILE
        })
        .max(1);
    let (w, h) = (window.width, window.height);
    let band_len = (w * tile) as usize;
    let pixel_count = w as usize * h as usize;
    // With `srgb8`, no linear film: each tile's rows are encoded into the sRGB bytes as they
    // are copied out of the scratch (the film's 14 MB at 1080² are never faulted in, PERF.md).
    let srgb_only = prep.selection.srgb8;
    let mut image = if srgb_only {
        Image {
            width: w,
            height: h,
            pixels: Vec::new(),
        }
    } else {
        Image::new(w, h)
    };
    let mut srgb = vec![0u8; if srgb_only { pixel_count * 3 } else { 0 }];
    let outs: Vec<BandOut> = if srgb_only {
        srgb.chunks_mut(band_len * 3).map(BandOut::Srgb8).collect()
    } else {
        image
            .pixels
            .chunks_mut(band_len)
            .map(BandOut::Linear)
            .collect()
    };
    // The scratch batches, one per band in flight, taken and given back: at most one per
    // thread is ever made, and its batches, once grown, are reused by every band it renders.
    // (`map_init` made one per split of the bands, 19 for 68 bands on 2 threads: the pages of
    // each newly grown batch are faulted in again, PERF.md.)
    let scratches = std::sync::Mutex::new(Vec::<Scratch>::new());
    let totals = outs
        .into_par_iter()
        .enumerate()
        .map(|(band, mut out)| {
            let taken = scratches.lock().ok().and_then(|mut s| s.pop());
            let mut scratch = taken.unwrap_or_default();
            let scratch = &mut scratch;
            scratch.rays = RayCounts::default();
            scratch.background = 0;
            let y0 = window.y + band as u32 * tile;
            let band_pixels = out.pixels();
            let th = (band_pixels / w as usize) as u32;
            let mut band_path = vec![
                0u64;
                if prep.selection.record_paths {
                    band_pixels
                } else {
                    0
                }
            ];
            let x_end = window.x + w;
            for x0 in (window.x..x_end).step_by(tile as usize) {
                let tw = tile.min(x_end - x0);
                if !prep.selection.contains(x0, y0) {
                    continue;
                }
                if depth_first {
                    depth_first::render_tile::<L>(prep, scratch, (x0, y0, tw, th));
                } else {
                    render_tile::<L>(prep, scratch, x0, y0, tw, th);
                }
                for yy in 0..th {
                    let (dst, src) = ((yy * w + x0 - window.x) as usize, (yy * tw) as usize);
                    let row = &scratch.accum[src..src + tw as usize];
                    match &mut out {
                        BandOut::Linear(p) => p[dst..dst + tw as usize].copy_from_slice(row),
                        BandOut::Srgb8(b) => crate::film::encode_srgb8_into(
                            row,
                            &mut b[3 * dst..3 * (dst + tw as usize)],
                        ),
                    }
                    if prep.selection.record_paths {
                        band_path[dst..dst + tw as usize]
                            .copy_from_slice(&scratch.path[src..src + tw as usize]);
                    }
                }
            }
            progress(band_pixels as u64);
            let totals = BandTotals {
                rays: scratch.rays,
                background_pixels: scratch.background,
                path_signatures: band_path,
                peak_level_rays: scratch.peak_held,
            };
            if let Ok(mut s) = scratches.lock() {
                s.push(std::mem::take(scratch));
            }
            totals
        })
        .collect::<Vec<_>>();
    let mut rays = RayCounts::default();
    let (mut background, mut peak) = (0, 0);
    let mut path = Vec::new();
    for band in totals {
        rays += band.rays;
        background += band.background_pixels;
        path.extend(band.path_signatures);
        peak = peak.max(band.peak_level_rays);
    }
    Traced {
        srgb8: prep.selection.srgb8.then_some(srgb),
        image,
        rays,
        background_pixels: background,
        path_signatures: prep.selection.record_paths.then_some(path),
        peak_level_rays: peak,
    }
}

/// Where a band's finished pixels go: the linear film, or (without one) their sRGB bytes.
enum BandOut<'a> {
    Linear(&'a mut [Vec3]),
    Srgb8(&'a mut [u8]),
}

impl BandOut<'_> {
    fn pixels(&self) -> usize {
        match self {
            BandOut::Linear(p) => p.len(),
            BandOut::Srgb8(b) => b.len() / 3,
        }
    }
}

/// Renders the `tw` x `th` tile at (`x0`, `y0`) into `scratch.accum` (row-major, `tw` wide).
#[inline(never)]
fn render_tile<L: Lanes>(prep: &Prepared, sc: &mut Scratch, x0: u32, y0: u32, tw: u32, th: u32) {
    let scene = prep.scene;
    let s = &scene.settings;
    begin_tile(sc, (x0, y0, tw, th));
    let max_level = if prep.secondary { s.max_depth } else { 0 };
    for sample in prep.selection.samples.start..prep.selection.samples.end {
        camera_batch::<L>(prep, sc, (x0, y0, tw, th), sample);
        sc.rays.primary += sc.current.len() as u64;
        trace_levels::<L>(prep, sc, max_level);
    }
    sc.background += sc.any_hit.iter().filter(|h| !**h).count() as u64;
}

/// Clears the per-pixel accumulators for the `tw` x `th` tile at (`x0`, `y0`).
pub(super) fn begin_tile(sc: &mut Scratch, (x0, y0, tw, th): (u32, u32, u32, u32)) {
    let n = (tw * th) as usize;
    sc.accum.clear();
    sc.accum.resize(n, Vec3::ZERO);
    sc.any_hit.clear();
    sc.any_hit.resize(n, false);
    sc.path.clear();
    sc.path.resize(n, 0);
    sc.tile = (x0, y0, tw);
}

/// Camera rays a block of one packet at a time: 2 x 2, 4 x 2, 4 x 4 or 8 x 4 pixels of a tile,
/// directions computed in f32 lanes (the reference computes the same formula,
/// `Camera::direction`, in f64: the two differ by f32 rounding).
struct CameraBlocks {
    eye: Vec3,
    base: Vec3,
    rx: Vec3,
    uy: Vec3,
    seed: u64,
    spp: u32,
    sample_weight: Vec3,
    /// Block width and height in pixels.
    size: (u32, u32),
}

impl CameraBlocks {
    fn new<L: Lanes>(prep: &Prepared) -> Self {
        let scene = prep.scene;
        let s = &scene.settings;
        let (right, up, forward) = scene.camera.frame();
        let tan = scene.camera.tan_half_fov();
        let aspect = s.width as f64 / s.height as f64;
        let (kx, ky) = (
            2.0 * tan * aspect / s.width as f64,
            2.0 * tan / s.height as f64,
        );
        // d = forward + right (fx kx − tan aspect) + up (tan − fy ky), then normalised.
        CameraBlocks {
            eye: scene.camera.eye.as_vec3(),
            base: (forward - right * (tan * aspect) + up * tan).as_vec3(),
            rx: (right * kx).as_vec3(),
            uy: (up * -ky).as_vec3(),
            seed: s.seed,
            spp: s.spp,
            sample_weight: Vec3::splat(1.0 / prep.selection.samples.len() as f32),
            size: match L::N {
                4 => (2, 2),
                8 => (4, 2),
                16 => (4, 4),
                _ => (8, 4),
            },
        }
    }

    /// Sample `sample`'s rays of the block at (`bx`, `by`) of the `tw` x `th` tile at (`x0`,
    /// `y0`), row by row: their unit directions and, per lane, the pixel (within the tile) and
    /// weight; returns how many lanes are rays (fewer at the tile's right and bottom edges).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn block<L: Lanes>(
        &self,
        (x0, y0, tw, th): (u32, u32, u32, u32),
        (bx, by): (u32, u32),
        sample: u32,
        info: &mut [RayInfo; MAX_LANES],
    ) -> ([L; 3], usize) {
        let (bw, bh) = self.size;
        let mut fxs = [0.0f32; MAX_LANES];
        let mut fys = [0.0f32; MAX_LANES];
        let mut c = 0;
        let centred = self.spp <= 1;
        for yy in by..(by + bh).min(th) {
            for xx in bx..(bx + bw).min(tw) {
                let (x, y) = (x0 + xx, y0 + yy);
                (fxs[c], fys[c]) = if centred {
                    // `pixel_sample`'s (0.5, 0.5) without f64: a side is at most 16384
                    // (`MAX_IMAGE_SIDE`), so x + 0.5 is exact in f32 as in f64.
                    (x as f32 + 0.5, y as f32 + 0.5)
                } else {
                    let (dx, dy) = pixel_sample(self.seed, x, y, sample, self.spp);
                    ((x as f64 + dx) as f32, (y as f64 + dy) as f32)
                };
                info[c] = RayInfo {
                    pixel: yy * tw + xx,
                    weight: self.sample_weight,
                };
                c += 1;
            }
        }
        let (fx, fy) = (L::load(&fxs), L::load(&fys));
        let d = arr3(|a| {
            fx.mul_add(
                L::splat(self.rx[a]),
                fy.mul_add(L::splat(self.uy[a]), L::splat(self.base[a])),
            )
        });
        let inv = L::splat(1.0) / d[0].mul_add(d[0], d[1].mul_add(d[1], d[2] * d[2])).sqrt();
        (arr3(|a| d[a] * inv), c)
    }
}

/// Sample `sample`'s camera rays of the `tw` x `th` tile at (`x0`, `y0`) into `sc.current`.
pub(super) fn camera_batch<L: Lanes>(
    prep: &Prepared,
    sc: &mut Scratch,
    tile: (u32, u32, u32, u32),
    sample: u32,
) {
    let (_, _, tw, th) = tile;
    let n = (tw * th) as usize;
    let camera = CameraBlocks::new::<L>(prep);
    let eye = camera.eye;
    let (bw, bh) = camera.size;
    sc.current.reset(n, L::N);
    let mut k = 0;
    {
        let mut rays = sc.current.rays.slices();
        let mut info = [RayInfo::default(); MAX_LANES];
        for by in (0..th).step_by(bh as usize) {
            for bx in (0..tw).step_by(bw as usize) {
                let start = k;
                let (d, c) = camera.block::<L>(tile, (bx, by), sample, &mut info);
                sc.current.info[start..start + c].copy_from_slice(&info[..c]);
                if prep.sampled {
                    sc.current.keys[start..start + c].fill(root_key(sample));
                    sc.current.diffuse[start..start + c].fill(false);
                }
                k += c;
                if c == L::N {
                    // A whole block: every row written a packet at a time.
                    for a in 0..3 {
                        d[a].store(&mut rays.d[a][start..]);
                        L::splat(eye[a]).store(&mut rays.o[a][start..]);
                    }
                    L::splat(f32::INFINITY).store(&mut rays.t_max[start..]);
                    continue;
                }
                let mut lanes = [[0.0f32; MAX_LANES]; 3];
                for a in 0..3 {
                    d[a].store(&mut lanes[a]);
                }
                let [lx, ly, lz] = &lanes;
                for (i, ((x, y), z)) in lx.iter().zip(ly).zip(lz).take(c).enumerate() {
                    rays.set(start + i, eye, Vec3::new(*x, *y, *z), f32::INFINITY);
                }
            }
        }
    }
    sc.current.finish(k, L::N);
}

/// Most rays a thread traces at once in one level, children included: a level with more is
/// taken in chunks of `LEVEL_RAYS / children per ray` (at least one packet), the children of
/// each chunk traced before the next chunk, so a thread holds at most one chunk's children
/// per level whatever the depth or branching (a glass slab between two mirrors grows 1.6x a
/// level). No scene of `scenes/` comes near it at the default tile size: their levels are
/// traced whole, in the same order as without chunking.
pub const LEVEL_RAYS: usize = 1 << 14;

/// Traces the camera rays in `sc.current` and every level of children they spawn, below
/// `max_level` (inclusive), depth first over chunks of at most [`LEVEL_RAYS`] rays.
fn trace_levels<L: Lanes>(prep: &Prepared, sc: &mut Scratch, max_level: u32) {
    if sc.pending.is_empty() {
        sc.pending.push(RayBatch::default());
        sc.done.push(0);
    }
    std::mem::swap(&mut sc.current, &mut sc.pending[0]);
    sc.done[0] = 0;
    run_levels::<L>(prep, sc, max_level, 0);
}

/// The loop of [`trace_levels`] from `level`, every level's `pending` batch and its `done`
/// count set: traces what is left of `pending[level]`, descending into the children each
/// chunk spawns and climbing back when a level is done, until level 0 is.
fn run_levels<L: Lanes>(prep: &Prepared, sc: &mut Scratch, max_level: u32, start: usize) {
    let mut level = start;
    loop {
        let total = sc.pending[level].len();
        let start = sc.done[level];
        if start >= total {
            if level == 0 {
                break;
            }
            level -= 1;
            continue;
        }
        let spawn = (level as u32) < max_level;
        let per_ray = if spawn {
            children_per_surface(prep, level as u32)
        } else {
            1
        };
        let chunk = (LEVEL_RAYS / per_ray).max(L::N).next_multiple_of(L::N);
        let end = (start + chunk).min(total);
        if start == 0 && end == total {
            // The whole level at once (the usual case): no copy. `pending[level]` now holds
            // a spare buffer, and the level is marked done whatever that buffer's length.
            std::mem::swap(&mut sc.current, &mut sc.pending[level]);
            sc.done[level] = usize::MAX;
        } else {
            sc.current.copy_from(&sc.pending[level], start..end, L::N);
            sc.done[level] = end;
        }
        trace_and_shade::<L>(prep, sc, level as u32, spawn);
        if sc.next.len() > 0 {
            level += 1;
            if sc.pending.len() <= level {
                sc.pending.push(RayBatch::default());
                sc.done.push(0);
            }
            std::mem::swap(&mut sc.next, &mut sc.pending[level]);
            sc.done[level] = 0;
            let held: usize = (1..=level).map(|l| sc.pending[l].len()).sum();
            sc.peak_held = sc.peak_held.max(held + sc.current.len());
        }
    }
}

/// Traces `sc.current` (rays of recursion `level`) to their nearest hits and shades them.
fn trace_and_shade<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32, spawn: bool) {
    crate::accel::lane_stats::set_level(level);
    trace_closest::<L>(&prep.accel, &sc.current.rays, &mut sc.hits);
    if !prep.scene.area_lights.is_empty() {
        see_emitters(prep, sc);
    }
    if level == 0 {
        let n = sc.current.len();
        for (info, &tri) in sc.current.info[..n].iter().zip(&sc.hits.tri) {
            sc.any_hit[info.pixel as usize] |= tri != NO_HIT;
        }
    }
    shade_level::<L>(prep, sc, level, spawn);
}

/// Children one surface can spawn at `level`: a reflection (or its glossy samples), a
/// refraction, and its inter-reflection samples.
fn children_per_surface(prep: &Prepared, level: u32) -> usize {
    let s = &prep.scene.settings;
    2 + if prep.glossy && level < s.glossy_depth {
        s.glossy_samples as usize
    } else {
        0
    } + if level < s.gi_depth {
        s.gi_samples as usize
    } else {
        0
    }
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
    if spawn {
        spawn_level::<L>(prep, sc, level);
    } else {
        sc.next.reset(0, L::N);
        sc.next.finish(0, L::N);
    }
}

/// The children of the current level's surfaces into `sc.next` (reset for as many as they
/// can spawn), regrouped by direction octant where that measured faster.
pub(super) fn spawn_level<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    sc.next
        .reset(sc.surfaces.len() * children_per_surface(prep, level), L::N);
    let (len, regroup) = if prep.sampled {
        // Only batches that can hold glossy or inter-reflection rays: mirror and glass
        // rays alone measured slower regrouped (PERF.md).
        let regroup = prep.options.regroup && (prep.glossy || prep.scene.settings.gi_samples > 0);
        (spawn_sampled(prep, sc, level), regroup)
    } else {
        // Whitted batches are regrouped in large scenes only: in the seed room their mirror
        // and glass rays stay coherent in tile order and regrouping measured slower (1.02),
        // on the 1 M-triangle sphere, whose reflections scatter, faster (0.89; PERF.md).
        let len = spawn_whitted::<L>(prep, &sc.surfaces, &mut sc.next, &mut sc.rays);
        (len, prep.regroup_whitted)
    };
    if regroup {
        let (next, spare, dest) = (&mut sc.next, &mut sc.spare, &mut sc.regroup_dest);
        regroup_by_octant(next, spare, dest, len, L::N, prep.sampled);
    }
    sc.next.finish(len, L::N);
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
