//! The reference renderer: the oracle every fast path is checked against.
//!
//! One ray at a time, plain recursion, f64 arithmetic, no SIMD and no tricks (the triangle
//! test is the watertight one of Woop et al., see `Triangle::intersect`); it implements the
//! shading of the seed room's specification (`scenes/seed-room.toml`, README) line by line. Scenes of up to
//! [`BRUTE_FORCE_MAX_TRIANGLES`] triangles are intersected by testing every triangle; larger ones
//! use obvhs's single-ray BVH2 traversal over a median-split tree of our own
//! ([`super::reference_tree`]; so the oracle shares neither traversal nor build code with the
//! packet engine), built over triangle boxes padded enough that f32 box tests can never reject
//! a triangle the f64 triangle test would hit. Self-intersection: [`super::offset`].

use glam::{DVec2, DVec3, Vec3A};
use obvhs::{
    aabb::Aabb,
    bvh2::Bvh2,
    ray::{Ray, RayHit},
};
use rayon::prelude::*;

use super::effects::{
    PixelKey, ShadingPoint, SpecularLobe, area_light_point, area_light_term, diffuse_child,
    emitter_seen, glossy_direction, occlusion_direction, phong_term,
};
use super::offset::{offset_distance, shadow_segment, spawn_origin};
use super::reference_tree::median_split_tree;
use super::sampling::{child_key, pixel_sample, root_key, slot};
use super::shading::{fresnel_normal, mirror_normal, reflect};
use super::{Built, Progress, RayCounts, Selection, Traced, path};
use crate::film::Image;
use crate::scene::texture::TextureMap;
use crate::scene::{MaterialKind, Scene};

/// Up to this many triangles, every ray tests every triangle.
pub const BRUTE_FORCE_MAX_TRIANGLES: usize = 64;

/// Relative padding of BVH boxes, as a fraction of the scene's largest coordinate magnitude:
/// far above the f32 rounding of ray origins and directions (about 1e-7 relative).
const BOX_PADDING: f32 = 1e-5;

/// A triangle in f64: its vertices and unit geometric normal (by winding).
#[derive(Clone, Copy, Debug)]
struct Triangle {
    v: [DVec3; 3],
    normal: DVec3,
    /// Shading normals at the corners, when the triangle has its own (`Scene::normals`).
    shading: Option<[DVec3; 3]>,
    /// Texture coordinates at the corners, when its material has texture maps and the
    /// triangle coordinates (`Scene::uvs`).
    uv: Option<[DVec2; 3]>,
    /// Its material has a cut-out map (`map_d`): a hit where its alpha is below 0.5 is not one.
    cutout: bool,
    /// Within `scene::MAX_COORDINATE`: the engines skip triangles beyond it alike.
    in_range: bool,
}

/// A ray set up for the watertight test: origin, the axis permutation that makes the largest
/// direction component z, and the shear that makes the ray run along +z.
#[derive(Clone, Copy, Debug)]
struct ShearedRay {
    o: DVec3,
    k: [usize; 3],
    s: [f64; 3],
}

impl ShearedRay {
    /// `None` for a zero or non-finite direction.
    fn new(o: DVec3, d: DVec3) -> Option<Self> {
        // The axis where |d| is largest becomes z; swapping x and y when d.z < 0 keeps the
        // winding, so the edge functions keep their signs.
        let kz = d.abs().max_position();
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        if d[kz] == 0.0 || !d.is_finite() {
            return None;
        }
        Some(ShearedRay {
            o,
            k: [kx, ky, kz],
            s: [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]],
        })
    }
}

impl Triangle {
    /// The watertight ray/triangle test of Woop, Benthin and Wald (JCGT 2013): distance along
    /// the ray to the hit in (0, t_max), edges and vertices inclusive.
    ///
    /// The vertices are translated to the ray origin and sheared so the ray runs along +z;
    /// the hit is then a 2D point-in-triangle test at the origin with three edge functions.
    /// An edge shared by two triangles gets the same function, up to an exact sign flip, from
    /// both (it depends only on the edge's two sheared vertices), so no ray passes between
    /// them; Möller–Trumbore in f64 does not have that property, and let rays aimed exactly at
    /// the vertices of a closed mesh escape (`tests/watertight.rs`).
    fn intersect(&self, r: &ShearedRay, t_max: f64) -> Option<f64> {
        if !self.in_range {
            return None;
        }
        let ([kx, ky, kz], [sx, sy, sz]) = (r.k, r.s);
        let [a, b, c] = self.v.map(|v| v - r.o);
        let shear = |p: DVec3| (p[kx] - sx * p[kz], p[ky] - sy * p[kz]);
        let ((ax, ay), (bx, by), (cx, cy)) = (shear(a), shear(b), shear(c));
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let t = (u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz])) / det;
        (t > 0.0 && t < t_max).then_some(t)
    }

    /// Barycentric coordinates of a point `p` of the triangle's plane: the weights of its
    /// three vertices, from p − v0 = b1·e1 + b2·e2 (crossed with e2 and e1).
    fn barycentrics(&self, p: DVec3) -> [f64; 3] {
        let (e1, e2) = (self.v[1] - self.v[0], self.v[2] - self.v[0]);
        let n = e1.cross(e2);
        let q = p - self.v[0];
        let b1 = q.cross(e2).dot(n) / n.dot(n);
        let b2 = e1.cross(q).dot(n) / n.dot(n);
        [1.0 - b1 - b2, b1, b2]
    }

    /// The texture coordinates at a point `p` of the triangle, if it has any.
    fn uv_at(&self, p: DVec3) -> Option<DVec2> {
        let uv = self.uv?;
        let b = self.barycentrics(p);
        Some(uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2])
    }

    /// At a hit point `p` with geometric normal `ng` facing the ray: the shading normal and
    /// the point shadow rays start from. Flat: `ng` and `p`. Smooth: the corner normals
    /// interpolated at `p` and normalised, turned to `ng`'s side (the geometric normal decides
    /// the side), and `p` moved out of the flat facet towards the smooth surface the normals
    /// describe (Hanika, "Hacking the shadow terminator", Ray Tracing Gems II, 2021): the
    /// barycentric mean of `p` projected onto each corner's tangent plane where it lies below
    /// it, so that a coarse mesh's own facets do not shadow its lit side in steps.
    fn shading_at(&self, p: DVec3, ng: DVec3) -> (DVec3, DVec3) {
        let Some(corner) = self.shading else {
            return (ng, p);
        };
        let b = self.barycentrics(p);
        let sum = corner[0] * b[0] + corner[1] * b[1] + corner[2] * b[2];
        let side = if sum.dot(ng) < 0.0 { -1.0 } else { 1.0 };
        let ns = (sum * side).normalize_or_zero();
        if ns == DVec3::ZERO {
            return (ng, p);
        }
        let mut shifted = p;
        for k in 0..3 {
            let nk = corner[k] * side;
            let below = (p - self.v[k]).dot(nk).min(0.0);
            shifted -= nk * (below * b[k]);
        }
        (ns, shifted)
    }
}

/// The scene prepared for the reference renderer.
pub struct Reference<'s> {
    scene: &'s Scene,
    triangles: Vec<Triangle>,
    bvh: Option<Bvh2>,
}

impl Built for Reference<'_> {
    /// The oracle's sizes are not reported: it is not the engine whose memory is tuned.
    fn accel_bytes(&self) -> usize {
        0
    }
}

impl<'s> Reference<'s> {
    /// Converts the triangles to f64 and, above the brute-force limit, builds the BVH.
    pub fn new(scene: &'s Scene) -> Self {
        let triangles: Vec<Triangle> = scene
            .triangles
            .iter()
            .map(|t| {
                let v = t.map(|v| v.as_dvec3());
                Triangle {
                    v,
                    normal: (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero(),
                    shading: None,
                    uv: None,
                    cutout: false,
                    in_range: crate::scene::in_range(t),
                }
            })
            .collect();
        let mut triangles = triangles;
        for (tri, n) in triangles.iter_mut().zip(&scene.normals) {
            if !crate::scene::normals::is_flat(n) {
                tri.shading = Some(n.map(|v| v.as_dvec3()));
            }
        }
        for ((tri, uv), &m) in triangles
            .iter_mut()
            .zip(&scene.uvs)
            .zip(&scene.triangle_material)
        {
            let maps = scene.materials[m as usize].maps;
            if maps.any() && !uv[0].x.is_nan() {
                tri.uv = Some(uv.map(|t| t.as_dvec2()));
                tri.cutout = maps.d.is_some();
            }
        }
        let bvh = (triangles.len() > BRUTE_FORCE_MAX_TRIANGLES).then(|| {
            let (lo, hi) = scene.bounds().expect("non-empty scene");
            let magnitude = lo
                .abs()
                .max(hi.abs())
                .max_element()
                .max(scene.camera.eye.abs().max_element() as f32);
            let pad = Vec3A::splat(magnitude * BOX_PADDING);
            let boxes: Vec<Aabb> = scene
                .triangles
                .iter()
                .map(|t| {
                    let lo = Vec3A::from(t[0].min(t[1]).min(t[2]));
                    let hi = Vec3A::from(t[0].max(t[1]).max(t[2]));
                    Aabb::new(lo - pad, hi + pad)
                })
                .collect();
            median_split_tree(&boxes)
        });
        Reference {
            scene,
            triangles,
            bvh,
        }
    }

    /// The nearest hit along the ray (distance, triangle index), if any.
    pub fn closest(&self, o: DVec3, d: DVec3) -> Option<(f64, usize)> {
        let r = ShearedRay::new(o, d)?;
        let mut best: Option<(f64, usize)> = None;
        match &self.bvh {
            None => {
                for (i, tri) in self.triangles.iter().enumerate() {
                    let t_max = best.map_or(f64::INFINITY, |b| b.0);
                    if let Some(t) = tri.intersect(&r, t_max)
                        && self.opaque(i, o, d, t)
                    {
                        best = Some((t, i));
                    }
                }
            }
            Some(bvh) => {
                let ray = Ray::new(o.as_vec3a(), d.as_vec3a(), 0.0, f32::INFINITY);
                let mut hit = RayHit::none();
                bvh.ray_traverse(ray, &mut hit, |_, id| {
                    let i = bvh.primitive_indices[id] as usize;
                    let t_max = best.map_or(f64::INFINITY, |b| b.0);
                    match self.triangles[i].intersect(&r, t_max) {
                        Some(t) if self.opaque(i, o, d, t) => {
                            best = Some((t, i));
                            // Round up so the traversal never prunes a box the f64 hit needs.
                            (t as f32) * (1.0 + 8.0 * f32::EPSILON)
                        }
                        _ => f32::INFINITY,
                    }
                });
            }
        }
        best
    }

    /// Whether the hit at distance `t` along the ray from `o` along `d` on triangle `i` is
    /// there: always, but on a cut-out where the `map_d` alpha is below 0.5.
    fn opaque(&self, i: usize, o: DVec3, d: DVec3, t: f64) -> bool {
        let tri = &self.triangles[i];
        if !tri.cutout {
            return true;
        }
        let m = &self.scene.materials[self.scene.triangle_material[i] as usize];
        let (Some(map), Some(uv)) = (m.maps.d, tri.uv_at(o + d * t)) else {
            return true;
        };
        let (u, v) = map.at(uv.x, uv.y);
        self.scene.textures[map.texture as usize].sample(u, v)[3] >= 0.5
    }

    /// Whether anything lies along the ray strictly between `t_min` and `t_max`.
    pub fn occluded(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
        let Some(r) = ShearedRay::new(o, d) else {
            return false;
        };
        match &self.bvh {
            None => self.triangles.iter().enumerate().any(|(i, tri)| {
                tri.intersect(&r, t_max)
                    .is_some_and(|t| t > t_min && self.opaque(i, o, d, t))
            }),
            Some(bvh) => {
                let ray = Ray::new(o.as_vec3a(), d.as_vec3a(), 0.0, t_max as f32 * 1.0001);
                !bvh.ray_traverse_miss(ray, |_, id| {
                    let i = bvh.primitive_indices[id] as usize;
                    match self.triangles[i].intersect(&r, t_max) {
                        Some(t) if t > t_min && self.opaque(i, o, d, t) => 0.0,
                        _ => f32::INFINITY,
                    }
                })
            }
        }
    }

    /// The colour seen along a ray of recursion `level` (the primary ray is level 0), for
    /// pixel (0, 0), sample 0.
    pub fn trace(&self, o: DVec3, d: DVec3, level: u32, rays: &mut RayCounts) -> DVec3 {
        let ray = RayPath {
            pixel: self.pixel_key(0, 0),
            key: root_key(0),
            diffuse: false,
        };
        self.trace_hit(o, d, level, ray, rays, &mut 0).0
    }

    fn pixel_key(&self, x: u32, y: u32) -> PixelKey {
        PixelKey {
            seed: self.scene.settings.seed,
            x,
            y,
        }
    }

    /// [`Self::trace`] for the ray `ray` names, and whether the ray hit anything; adds the
    /// events of the ray's tree to the path signature `sig` (see [`super::path`]).
    pub fn trace_hit(
        &self,
        o: DVec3,
        d: DVec3,
        level: u32,
        ray: RayPath,
        rays: &mut RayCounts,
        sig: &mut u64,
    ) -> (DVec3, bool) {
        let scene = self.scene;
        let s = &scene.settings;
        let hit = self.closest(o, d);
        // Area lights are seen by every ray but those of diffuse inter-reflection (which
        // gather the lights' light by sampling them instead).
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        if let Some((_, radiance)) = emitter_seen(&scene.area_lights, o, d, t_hit) {
            *sig = sig.wrapping_add(path::hit(level, path::EMITTER));
            let seen = if ray.diffuse { DVec3::ZERO } else { radiance };
            return (seen, true);
        }
        let Some((t, id)) = hit else {
            *sig = sig.wrapping_add(path::hit(level, path::MISS));
            return (s.background.as_dvec3(), false);
        };
        *sig = sig.wrapping_add(path::hit(level, id as u64));
        let tri = &self.triangles[id];
        let m = &scene.materials[scene.triangle_material[id] as usize];
        let p = o + d * t;
        let entering = tri.normal.dot(d) < 0.0;
        // The geometric normal decides the side (entering, offsets, what light can reach);
        // the shading normal `n` the shading.
        let ng = if entering { tri.normal } else { -tri.normal };
        let (n, shadow_p) = tri.shading_at(p, ng);
        // Texture maps multiply Kd, Ka (map_Ka, else map_Kd) and Ks at the hit.
        let (mut kd_map, mut ka_map, mut ks_map) = (DVec3::ONE, DVec3::ONE, DVec3::ONE);
        if let Some(uv) = tri.uv_at(p) {
            let sample = |map: Option<TextureMap>| {
                map.map_or(DVec3::ONE, |map| {
                    let (u, v) = map.at(uv.x, uv.y);
                    let c = scene.textures[map.texture as usize].sample(u, v);
                    DVec3::new(c[0], c[1], c[2])
                })
            };
            kd_map = sample(m.maps.kd);
            ka_map = sample(m.maps.ka.or(m.maps.kd));
            ks_map = sample(m.maps.ks);
        }
        if m.kind == MaterialKind::Constant {
            return (m.kd.as_dvec3() * kd_map, true);
        }
        let (ks, ns) = (m.ks.as_dvec3() * ks_map, m.ns as f64);
        // Fresnel mirrors and glass split the light at their surface (once, for the diffuse
        // share below and the rays they spawn), about `mirror_n`.
        let mut mirror_n = mirror_normal(d, n, ng);
        let fresnel =
            matches!(m.kind, MaterialKind::FresnelMirror | MaterialKind::Glass).then(|| {
                let ni = m.ni as f64;
                let (n1, n2) = if entering { (1.0, ni) } else { (ni, 1.0) };
                let (normal, split) = fresnel_normal(d, n, ng, n1, n2);
                mirror_n = normal;
                split
            });
        let kd = kd_map
            * match (s.physical, &fresnel) {
                (false, _) => m.kd.as_dvec3(),
                // Physical mode: glass has no diffuse part, a Fresnel mirror's is what the
                // reflection leaves, (1 − F)·Kd/π.
                (true, Some(r)) if m.kind == MaterialKind::FresnelMirror => {
                    m.kd.as_dvec3() * (1.0 - r.reflectance)
                }
                (true, _) => m.physical_kd().as_dvec3(),
            };
        let point = ShadingPoint {
            p,
            n,
            d,
            kd,
            ks,
            ns,
            highlight: m.lit_highlight(s.physical),
        };
        let pk = ray.pixel;
        // Shadow rays leave from the terminator-corrected point, by the offset of the hit's.
        let so = shadow_p + ng * offset_distance(p.abs().max_element().max(o.abs().max_element()));
        let mut colour = m.ke.as_dvec3();

        // Ambient, times the unoccluded fraction of the occlusion rays when they are on.
        let ambient = m.ka.as_dvec3() * ka_map * s.ambient.as_dvec3();
        if !s.physical && ambient != DVec3::ZERO {
            let mut open = 1.0;
            if s.ao_samples > 0 {
                let mut unblocked = 0;
                for i in 0..s.ao_samples {
                    let dir = occlusion_direction(&pk, ray.key, i, ng);
                    rays.occlusion += 1;
                    let blocked = self.occluded(so, dir, 0.0, s.ao_distance as f64);
                    *sig = sig.wrapping_add(path::occlusion(level, i, blocked));
                    unblocked += !blocked as u32;
                }
                open = unblocked as f64 / s.ao_samples as f64;
            }
            colour += ambient * open;
        }

        for (li, light) in scene.lights.iter().enumerate() {
            let lp = light.position.as_dvec3();
            let l = (lp - p).normalize_or_zero();
            let n_dot_l = n.dot(l);
            // The shading normal decides what faces the light; light from behind the geometric
            // surface is left to the shadow ray (README, "Smooth shading").
            if n_dot_l <= 0.0 {
                continue;
            }
            rays.shadow += 1;
            let to_light = lp - so;
            let dist = to_light.length();
            let (t_min, t_max) = shadow_segment(so, lp, dist);
            let blocked = self.occluded(so, to_light / dist, t_min, t_max);
            *sig = sig.wrapping_add(path::shadow(level, li, blocked));
            if blocked {
                continue;
            }
            let mut radiance_in = light.color.as_dvec3();
            if s.physical {
                radiance_in /= (lp - p).length_squared();
            }
            colour += phong_term(s.physical, &point, l, n_dot_l, radiance_in);
        }

        for (qi, quad) in scene.area_lights.iter().enumerate() {
            let samples = s.light_samples;
            for j in 0..samples {
                let q = area_light_point(&pk, ray.key, qi, j, samples, quad);
                let Some(term) = area_light_term(s.physical, quad, samples, q, &point) else {
                    continue;
                };
                rays.shadow += 1;
                let to_light = q - so;
                let dist = to_light.length();
                let (t_min, t_max) = shadow_segment(so, q, dist);
                let blocked = self.occluded(so, to_light / dist, t_min, t_max);
                *sig = sig.wrapping_add(path::area_shadow(level, qi, j, blocked));
                if !blocked {
                    colour += term;
                }
            }
        }

        if level >= s.max_depth {
            return (colour, true);
        }
        let mut child = |weight: DVec3,
                         dir: DVec3,
                         side: DVec3,
                         key: u64,
                         diffuse: bool,
                         rays: &mut RayCounts| {
            if weight == DVec3::ZERO {
                return DVec3::ZERO;
            }
            let origin = spawn_origin(p, o, side);
            let path = RayPath {
                pixel: pk,
                key,
                diffuse,
            };
            weight * self.trace_hit(origin, dir, level + 1, path, rays, sig).0
        };
        // A reflection of weight `w`: one mirror ray, or glossy samples from the Ns lobe.
        let glossy = m.glossy && level < s.glossy_depth;
        let reflection = |w: DVec3, rays: &mut RayCounts, child: &mut SpawnChild| {
            let r = reflect(d, mirror_n);
            if !glossy {
                rays.reflection += 1;
                return child(w, r, ng, child_key(ray.key, slot::REFLECT), false, rays);
            }
            let mut sum = DVec3::ZERO;
            let share = w / s.glossy_samples as f64;
            for i in 0..s.glossy_samples {
                let (key, dir) = glossy_direction(&pk, ray.key, i, r, ng, ns);
                if let Some(dir) = dir {
                    rays.glossy += 1;
                    sum += child(share, dir, ng, key, false, rays);
                }
            }
            sum
        };
        match (m.kind, fresnel) {
            (MaterialKind::Mirror, _) if ks != DVec3::ZERO => {
                colour += reflection(ks, rays, &mut child);
            }
            // Fresnel mirrors and glass.
            (_, Some(r)) => {
                if r.reflectance > 0.0 {
                    colour += reflection(DVec3::splat(r.reflectance), rays, &mut child);
                }
                if let (MaterialKind::Glass, Some(dir)) = (m.kind, r.transmitted) {
                    let weight = m.tf.as_dvec3() * (1.0 - r.reflectance);
                    if weight != DVec3::ZERO {
                        rays.refraction += 1;
                        let key = child_key(ray.key, slot::REFRACT);
                        colour += child(weight, dir, -ng, key, false, rays);
                    }
                }
            }
            _ => {}
        }
        // Physical mode samples a Phong material's lobe with its diffuse part.
        let lobe = (s.physical && m.kind == MaterialKind::Phong).then(|| SpecularLobe {
            r: reflect(d, mirror_n),
            ks,
            ns,
        });
        let lobe_ks = lobe.map_or(DVec3::ZERO, |l| l.ks);
        if s.gi_samples > 0 && level < s.gi_depth && (kd != DVec3::ZERO || lobe_ks != DVec3::ZERO) {
            for i in 0..s.gi_samples {
                if let Some((key, dir, w)) =
                    diffuse_child(&pk, ray.key, i, s.gi_samples, level, (n, ng), kd, lobe)
                {
                    rays.diffuse += 1;
                    colour += child(w, dir, ng, key, true, rays);
                }
            }
        }
        (colour, true)
    }
}

/// Traces a child ray: (weight, direction, side of the surface it leaves by, path key,
/// whether diffuse inter-reflection spawned it, ray counts) -> weighted colour.
type SpawnChild<'a> = dyn FnMut(DVec3, DVec3, DVec3, u64, bool, &mut RayCounts) -> DVec3 + 'a;

/// What names a ray for its random numbers: its pixel, its path key, and whether it was
/// spawned by diffuse inter-reflection (such rays do not see area lights: those are sampled).
#[derive(Clone, Copy, Debug)]
pub struct RayPath {
    pub pixel: PixelKey,
    pub key: u64,
    pub diffuse: bool,
}

/// Traces the whole image, rows in parallel on the current rayon pool
/// (`render::render_with` builds the oracle and times both steps).
pub fn trace(reference: &Reference, selection: &Selection, progress: Progress) -> Traced {
    let record_paths = selection.record_paths;
    let samples = selection.samples;
    let scene = reference.scene;
    let s = &scene.settings;
    let (w, h) = (s.width, s.height);
    let window = s.window();
    let eye = scene.camera.eye;
    type Row = (Vec<glam::Vec3>, Vec<u64>, RayCounts, u64);
    let rows: Vec<Row> = (window.y..window.y + window.height)
        .into_par_iter()
        .map(|y| {
            let mut rays = RayCounts::default();
            let mut background = 0;
            let cols = window.x..window.x + window.width;
            let mut sigs = Vec::with_capacity(if record_paths { cols.len() } else { 0 });
            let row = cols
                .map(|x| {
                    let mut sig = 0u64;
                    if !selection.contains(x, y) {
                        if record_paths {
                            sigs.push(sig);
                        }
                        return glam::Vec3::ZERO;
                    }
                    let mut sum = DVec3::ZERO;
                    let mut all_missed = true;
                    for i in samples.start..samples.end {
                        let (dx, dy) = pixel_sample(s.seed, x, y, i, s.spp);
                        let d = scene.camera.direction(x as f64 + dx, y as f64 + dy, w, h);
                        rays.primary += 1;
                        let ray = RayPath {
                            pixel: reference.pixel_key(x, y),
                            key: root_key(i),
                            diffuse: false,
                        };
                        let (colour, hit) =
                            reference.trace_hit(eye, d, 0, ray, &mut rays, &mut sig);
                        all_missed &= !hit;
                        sum += colour;
                    }
                    background += all_missed as u64;
                    if record_paths {
                        sigs.push(sig);
                    }
                    (sum / samples.len() as f64).as_vec3()
                })
                .collect();
            progress(window.width as u64);
            (row, sigs, rays, background)
        })
        .collect();
    let cw = window.width as usize;
    let mut image = Image::new(window.width, window.height);
    let mut rays = RayCounts::default();
    let mut background_pixels = 0;
    let mut signatures = Vec::new();
    for (y, (row, sigs, r, b)) in rows.into_iter().enumerate() {
        image.pixels[y * cw..(y + 1) * cw].copy_from_slice(&row);
        signatures.extend(sigs);
        rays += r;
        background_pixels += b;
    }
    // The same output as the packet engine's: the encoding instead of the film.
    let srgb8 = selection.srgb8.then(|| {
        let bytes = image.to_srgb8();
        image.pixels = Vec::new();
        bytes
    });
    Traced {
        srgb8,
        image,
        rays,
        background_pixels,
        peak_level_rays: 0,
        path_signatures: record_paths.then_some(signatures),
    }
}
