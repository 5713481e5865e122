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

use super::offset::{shadow_t_max_f32, spawn_origin_f32};
use super::shading::{reflect, refract};
use super::{Progress, RayCounts, RenderOutput, path, sample_offset};
use crate::accel::packet::{trace_closest, trace_occluded};
use crate::accel::{Accel, AccelOptions, HitSoa, Lanes, NO_HIT, RaySoa};
use crate::film::Image;
use crate::scene::{MaterialKind, Scene};

/// Lanes per packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PacketWidth {
    #[value(name = "4")]
    Four,
    #[value(name = "8")]
    Eight,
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
}

impl Default for PacketOptions {
    fn default() -> Self {
        PacketOptions {
            tile: 16,
            width: PacketWidth::Eight,
            accel: AccelOptions::default(),
            min_weight: 0.0,
            record_paths: false,
        }
    }
}

/// Per-material constants in the form the shading loops read.
#[derive(Clone, Copy, Debug)]
struct ShadeMaterial {
    kind: MaterialKind,
    kd: Vec3,
    /// Ks where the material has a highlight, else zero.
    ks_highlight: Vec3,
    ks: Vec3,
    ns: f32,
    ni: f32,
    tf: Vec3,
    /// Ka × ambient.
    ambient: Vec3,
}

/// A scene prepared once for the packet engine: what it contains decides what is skipped.
pub struct Prepared<'s> {
    pub scene: &'s Scene,
    pub accel: Accel,
    materials: Vec<ShadeMaterial>,
    /// Some material reflects or refracts: levels above 0 can exist.
    secondary: bool,
    options: PacketOptions,
}

impl<'s> Prepared<'s> {
    pub fn new(scene: &'s Scene, options: PacketOptions) -> Self {
        let accel = Accel::build(&scene.triangles, &scene.triangle_material, options.accel);
        let ambient = scene.settings.ambient;
        let materials = scene
            .materials
            .iter()
            .map(|m| ShadeMaterial {
                kind: m.kind,
                kd: m.kd,
                ks_highlight: if m.kind.has_highlight() {
                    m.ks
                } else {
                    Vec3::ZERO
                },
                ks: m.ks,
                ns: m.ns,
                ni: m.ni,
                tf: m.tf,
                ambient: m.ka * ambient,
            })
            .collect();
        Prepared {
            scene,
            accel,
            materials,
            secondary: scene.has_secondary_rays(),
            options,
        }
    }
}

/// Rays of one level: geometry for the kernels, plus where each one's colour goes.
#[derive(Default)]
struct RayBatch {
    rays: RaySoa,
    pixel: Vec<u32>,
    weight: Vec<Vec3>,
}

impl RayBatch {
    fn clear(&mut self) {
        self.rays.clear();
        self.pixel.clear();
        self.weight.clear();
    }

    fn push(&mut self, o: Vec3, d: Vec3, pixel: u32, weight: Vec3) {
        self.rays.push(o, d, f32::INFINITY);
        self.pixel.push(pixel);
        self.weight.push(weight);
    }
}

/// Hits that need lighting: point, normal facing the ray, the ray, its material and weight.
#[derive(Default)]
struct SurfaceBatch {
    p: Vec<Vec3>,
    n: Vec<Vec3>,
    d: Vec<Vec3>,
    /// The incoming ray's origin (the offset rule scales with it).
    from: Vec<Vec3>,
    entering: Vec<bool>,
    material: Vec<u32>,
    pixel: Vec<u32>,
    weight: Vec<Vec3>,
}

impl SurfaceBatch {
    fn clear(&mut self) {
        self.p.clear();
        self.n.clear();
        self.d.clear();
        self.from.clear();
        self.entering.clear();
        self.material.clear();
        self.pixel.clear();
        self.weight.clear();
    }
}

/// Shadow rays towards one light, one per surface with N·L > 0.
#[derive(Default)]
struct ShadowBatch {
    rays: RaySoa,
    surface: Vec<u32>,
    n_dot_l: Vec<f32>,
    /// Unit direction from the hit point to the light (for the mirror direction R).
    l: [Vec<f32>; 3],
}

impl ShadowBatch {
    fn clear(&mut self) {
        self.rays.clear();
        self.surface.clear();
        self.n_dot_l.clear();
        for a in &mut self.l {
            a.clear();
        }
    }
}

/// Everything a thread needs to render tiles, reused from tile to tile.
#[derive(Default)]
pub struct Scratch {
    current: RayBatch,
    next: RayBatch,
    hits: HitSoa,
    surfaces: SurfaceBatch,
    shadow: ShadowBatch,
    blocked: Vec<u8>,
    stack: Vec<u32>,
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
    };
    RenderOutput {
        image,
        rays,
        background_pixels,
        build_ms,
        render_ms: render_start.elapsed().as_secs_f64() * 1e3,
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
    let eye = scene.camera.eye;
    let sample_weight = Vec3::splat(1.0 / s.spp as f32);
    let max_level = if prep.secondary { s.max_depth } else { 0 };
    for sample in 0..s.spp {
        let (dx, dy) = sample_offset(sample, s.spp);
        sc.current.clear();
        for by in (0..th).step_by(2) {
            for bx in (0..tw).step_by(4) {
                for yy in by..(by + 2).min(th) {
                    for xx in bx..(bx + 4).min(tw) {
                        let fx = (x0 + xx) as f64 + dx;
                        let fy = (y0 + yy) as f64 + dy;
                        let d = scene.camera.direction(fx, fy, s.width, s.height);
                        sc.current
                            .push(eye.as_vec3(), d.as_vec3(), yy * tw + xx, sample_weight);
                    }
                }
            }
        }
        sc.rays.primary += sc.current.pixel.len() as u64;
        let mut level = 0;
        loop {
            sc.current.rays.pad(L::N);
            trace_closest::<L>(&prep.accel, &sc.current.rays, &mut sc.hits, &mut sc.stack);
            if level == 0 {
                for (i, &px) in sc.current.pixel.iter().enumerate() {
                    sc.any_hit[px as usize] |= sc.hits.tri[i] != NO_HIT;
                }
            }
            shade_level::<L>(prep, sc, level, level < max_level);
            if sc.next.pixel.is_empty() {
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
fn shade_level<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32, spawn: bool) {
    let scene = prep.scene;
    let tris = &prep.accel.tris;
    let background = scene.settings.background;
    let record = prep.options.record_paths;
    let batch = &sc.current;
    let surf = &mut sc.surfaces;
    surf.clear();
    for i in 0..batch.pixel.len() {
        let (px, w) = (batch.pixel[i] as usize, batch.weight[i]);
        let tri = sc.hits.tri[i];
        if record {
            let id = if tri == NO_HIT {
                path::MISS
            } else {
                tris.source[tri as usize] as u64
            };
            sc.path[px] = sc.path[px].wrapping_add(path::hit(level, id));
        }
        if tri == NO_HIT {
            sc.accum[px] += w * background;
            continue;
        }
        let m = &prep.materials[tris.material[tri as usize] as usize];
        if m.kind == MaterialKind::Constant {
            sc.accum[px] += w * m.kd;
            continue;
        }
        let (o, d) = (batch.rays.origin(i), batch.rays.dir(i));
        let p = o + d * sc.hits.t[i];
        let normal = tris.normal(tri as usize);
        let entering = normal.dot(d) < 0.0;
        sc.accum[px] += w * m.ambient;
        surf.p.push(p);
        surf.n.push(if entering { normal } else { -normal });
        surf.d.push(d);
        surf.from.push(o);
        surf.entering.push(entering);
        surf.material.push(tris.material[tri as usize]);
        surf.pixel.push(px as u32);
        surf.weight.push(w);
    }

    for (li, light) in scene.lights.iter().enumerate() {
        let sh = &mut sc.shadow;
        sh.clear();
        for j in 0..surf.p.len() {
            let (p, n) = (surf.p[j], surf.n[j]);
            let l = (light.position - p).normalize_or_zero();
            let n_dot_l = n.dot(l);
            if n_dot_l <= 0.0 {
                continue;
            }
            let so = spawn_origin_f32(p, surf.from[j], n);
            let to_light = light.position - so;
            let dist = to_light.length();
            sh.rays.push(
                so,
                to_light / dist,
                shadow_t_max_f32(so, light.position, dist),
            );
            sh.surface.push(j as u32);
            sh.n_dot_l.push(n_dot_l);
            for k in 0..3 {
                sh.l[k].push(l[k]);
            }
        }
        if sh.surface.is_empty() {
            continue;
        }
        sc.rays.shadow += sh.surface.len() as u64;
        sh.rays.pad(L::N);
        let padded = sh.rays.t_max.len();
        sh.n_dot_l.resize(padded, 0.0);
        for a in &mut sh.l {
            a.resize(padded, 0.0);
        }
        trace_occluded::<L>(&prep.accel, &sh.rays, &mut sc.blocked, &mut sc.stack);
        if record {
            for (e, &j) in sh.surface.iter().enumerate() {
                let px = surf.pixel[j as usize] as usize;
                let event = path::shadow(level, li, sc.blocked[e] != 0);
                sc.path[px] = sc.path[px].wrapping_add(event);
            }
        }
        phong_bulk::<L>(prep, surf, sh, &sc.blocked, light.color, &mut sc.accum);
    }

    sc.next.clear();
    if !spawn {
        return;
    }
    let min_weight = prep.options.min_weight;
    let keep = |w: Vec3| w.max_element() > 0.0 && w.max_element() >= min_weight;
    for j in 0..surf.p.len() {
        let m = &prep.materials[surf.material[j] as usize];
        let (p, n, d, w) = (surf.p[j], surf.n[j], surf.d[j], surf.weight[j]);
        let px = surf.pixel[j];
        match m.kind {
            MaterialKind::Mirror => {
                let cw = w * m.ks;
                if keep(cw) && m.ks != Vec3::ZERO {
                    let r = reflect(d.as_dvec3(), n.as_dvec3()).as_vec3();
                    sc.next
                        .push(spawn_origin_f32(p, surf.from[j], n), r, px, cw);
                    sc.rays.reflection += 1;
                }
            }
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                let ni = m.ni as f64;
                let (n1, n2) = if surf.entering[j] {
                    (1.0, ni)
                } else {
                    (ni, 1.0)
                };
                let (d64, n64) = (d.as_dvec3(), n.as_dvec3());
                let r = refract(d64, n64, n1, n2);
                let rw = w * r.reflectance as f32;
                if r.reflectance > 0.0 && keep(rw) {
                    let dir = reflect(d64, n64).as_vec3();
                    sc.next
                        .push(spawn_origin_f32(p, surf.from[j], n), dir, px, rw);
                    sc.rays.reflection += 1;
                }
                if let (MaterialKind::Glass, Some(t)) = (m.kind, r.transmitted) {
                    let tw = w * m.tf * (1.0 - r.reflectance) as f32;
                    if keep(tw) {
                        sc.next
                            .push(spawn_origin_f32(p, surf.from[j], -n), t.as_vec3(), px, tw);
                        sc.rays.refraction += 1;
                    }
                }
            }
            _ => {}
        }
    }
}

/// Diffuse and highlight of one light for every unblocked shadow ray, `L` lanes at a time:
/// `accum += weight × I × (Kd·N·L + Ks·max(0, R·V)^Ns)`.
fn phong_bulk<L: Lanes>(
    prep: &Prepared,
    surf: &SurfaceBatch,
    sh: &ShadowBatch,
    blocked: &[u8],
    intensity: Vec3,
    accum: &mut [Vec3],
) {
    let count = sh.surface.len();
    let mut lane_n = [[0.0f32; 16]; 3];
    let mut lane_d = [[0.0f32; 16]; 3];
    let mut lane_ns = [0.0f32; 16];
    let mut out_diffuse = [0.0f32; 16];
    let mut out_spec = [0.0f32; 16];
    for start in (0..count).step_by(L::N) {
        let lanes = (count - start).min(L::N);
        for lane in 0..lanes {
            let j = sh.surface[start + lane] as usize;
            let m = &prep.materials[surf.material[j] as usize];
            for k in 0..3 {
                lane_n[k][lane] = surf.n[j][k];
                lane_d[k][lane] = surf.d[j][k];
            }
            lane_ns[lane] = m.ns;
        }
        for lane in lanes..L::N {
            for k in 0..3 {
                lane_n[k][lane] = 0.0;
                lane_d[k][lane] = 0.0;
            }
            lane_ns[lane] = 1.0;
        }
        let n = [0, 1, 2].map(|k| L::load(&lane_n[k]));
        let d = [0, 1, 2].map(|k| L::load(&lane_d[k]));
        let l = [0, 1, 2].map(|k| L::load(&sh.l[k][start..]));
        let n_dot_l = L::load(&sh.n_dot_l[start..]);
        // R = 2 (N·L) N − L; V = −D, so R·V = −(R·D).
        let two_ndl = n_dot_l + n_dot_l;
        let r = [0, 1, 2].map(|k| two_ndl * n[k] - l[k]);
        let r_dot_v = -(r[0] * d[0] + r[1] * d[1] + r[2] * d[2]);
        let positive = r_dot_v.gt(L::splat(0.0));
        let base = positive.select(r_dot_v, L::splat(0.5));
        let spec = positive.select(base.powf(L::load(&lane_ns)), L::splat(0.0));
        n_dot_l.store(&mut out_diffuse);
        spec.store(&mut out_spec);
        for lane in 0..lanes {
            let e = start + lane;
            if blocked[e] != 0 {
                continue;
            }
            let j = sh.surface[e] as usize;
            let m = &prep.materials[surf.material[j] as usize];
            let local = m.kd * out_diffuse[lane] + m.ks_highlight * out_spec[lane];
            accum[surf.pixel[j] as usize] += surf.weight[j] * intensity * local;
        }
    }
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
            let mut stack = Vec::new();
            for x in 0..s.width {
                let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, s.width, s.height);
                rays.push(cam.eye.as_vec3(), d.as_vec3(), f32::INFINITY);
            }
            rays.pad(8);
            trace_closest::<wide::f32x8>(&prep.accel, &rays, &mut hits, &mut stack);
            (0..s.width as usize)
                .map(|i| match hits.tri[i] {
                    NO_HIT => (NO_HIT, f32::INFINITY),
                    t => (prep.accel.tris.source[t as usize], hits.t[i]),
                })
                .collect::<Vec<_>>()
        })
        .collect()
}
