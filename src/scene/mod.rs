//! The scene: triangles, materials, lights, camera and render settings, as the renderers read
//! them.
//!
//! Data enters through [`Scene::load`]: a TOML scene file (`file`) naming OBJ/MTL meshes
//! (`obj`), or a bare OBJ framed automatically. It leaves as plain arrays: one `[Vec3; 3]` and
//! one material index per triangle, in file order. The renderers build their own acceleration
//! structures from these arrays; nothing here is specific to one engine.

pub mod camera;
pub mod file;
pub mod input;
pub mod light_tables;
pub mod material;
pub mod normals;
pub mod obj;
mod obj_fast;
pub mod obj_parse;
pub mod ply;
mod ply_binary;
pub mod procedural;
pub mod settings;
pub mod texture;

use std::path::Path;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

pub use camera::Camera;
pub use material::{Material, MaterialKind};
pub use settings::{
    Crop, MAX_DEPTH_LIMIT, MAX_IMAGE_SIDE, MAX_RAYS_PER_HIT, MAX_SPP, RenderSettings,
    SettingsOverride,
};

use crate::error::{Error, Result};

/// A point light with no distance fall-off (the seed's convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    pub color: Vec3,
}

/// Largest coordinate magnitude (after placement) a triangle may have to be rendered: the
/// packet engine's Möller–Trumbore multiplies three coordinate differences (t·det =
/// e2·(s × e1)), which for |x| ≤ 1e12 stays below 1e37, inside f32 (3.4e38). Triangles beyond
/// are skipped by the loader with a warning, and by both engines for scenes built in code, so
/// that the engines agree (a triangle at 1e30 would be hit by the f64 reference and missed by
/// the f32 packet engine).
pub const MAX_COORDINATE: f32 = 1e12;

/// Smallest scene extent (the largest side of the triangles' bounds) rendered: below it the
/// products of three coordinate differences in the packet engine's f32 Möller–Trumbore come
/// near f32's smallest normal numbers (the seed room renders like the reference when scaled
/// by 1e-13, extent 1e-12, and not at 1e-14). Both engines refuse smaller scenes, with a
/// margin of a thousand.
pub const MIN_EXTENT: f32 = 1e-9;

/// Whether every vertex of `t` is finite and within [`MAX_COORDINATE`].
pub fn in_range(t: &[Vec3; 3]) -> bool {
    t.iter()
        .all(|v| v.is_finite() && v.abs().max_element() <= MAX_COORDINATE)
}

/// From this level on, diffuse inter-reflection rays play Russian roulette.
pub const RUSSIAN_ROULETTE_LEVEL: u32 = 3;

/// Most rays one camera ray may branch into through sampled children:
/// gi_samples^gi_depth × glossy_samples^glossy_depth (depths capped by max_depth). The packet
/// engine holds a tile's whole level in memory, so this bounds its batches: 256 camera rays
/// per tile times this, about 100 bytes a ray, is some 100 MB per thread.
pub const MAX_BRANCHING: f64 = 4096.0;

/// Most point lights in a scene (each costs a pass over the level's surfaces per level).
pub const MAX_POINT_LIGHTS: usize = 65536;

/// Most area lights in a scene: their samples' random-number dimensions
/// (`render::sampling::slot::LIGHT` + 2·(light·samples + j)) must stay distinct and within u32
/// for up to [`MAX_RAYS_PER_HIT`] samples per light (65 536 · 4096 · 2 = 2²⁹).
pub const MAX_AREA_LIGHTS: usize = 65536;

/// A parallelogram light: `corner`, `corner + edge_a`, `corner + edge_a + edge_b`,
/// `corner + edge_b`, emitting `radiance` from the side `edge_a × edge_b` points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadLight {
    pub corner: Vec3,
    pub edge_a: Vec3,
    pub edge_b: Vec3,
    /// In physical mode W/(m²·sr); otherwise the colour of a point light spread over the quad.
    pub radiance: Vec3,
}

impl QuadLight {
    pub fn normal(&self) -> Vec3 {
        self.edge_a.cross(self.edge_b).normalize_or_zero()
    }

    pub fn area(&self) -> f32 {
        self.edge_a.cross(self.edge_b).length()
    }
}

/// A scene ready to render.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Vertices of each triangle, counter-clockwise seen from the side the normal points to.
    pub triangles: Vec<[Vec3; 3]>,
    /// Index into `materials` for each triangle.
    pub triangle_material: Vec<u32>,
    /// Shading normals at each triangle's corners (unit, any side: the engines turn them to
    /// the side of the geometric normal that faces the ray), [`normals::FLAT`] for a triangle
    /// shaded with its face normal; empty when every triangle is (`normals`).
    pub normals: Vec<[Vec3; 3]>,
    /// Texture coordinates at each triangle's corners ([`obj::NO_UV`] for a triangle
    /// without), empty when no triangle has any.
    pub uvs: Vec<[glam::Vec2; 3]>,
    pub materials: Vec<Material>,
    /// The images materials' texture maps index (`Material::maps`).
    pub textures: Vec<texture::Texture>,
    pub lights: Vec<PointLight>,
    pub area_lights: Vec<QuadLight>,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Things the loader worked around (missing MTL, skipped triangles...), one line each.
    pub warnings: Vec<String>,
    /// Where the scene file's origin went: every position here (triangles, camera, lights) is
    /// the file's position minus this offset (see [`place`]). Zero for most scenes.
    pub world_offset: DVec3,
    /// The camera was framed automatically (a bare mesh): [`Scene::set_view`] frames it again
    /// for the image's proportions.
    pub framed: bool,
}

/// What a caller may change about how a scene is loaded.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// Smoothing angle in degrees for every mesh, replacing the `[[mesh]] smooth` keys and the
    /// files' normals (0: flat); `None` keeps what the scene says.
    pub smooth: Option<f64>,
}

impl Scene {
    /// Loads a TOML scene file, or a bare mesh (`.obj`, `.ply`) framed with default camera and
    /// light.
    pub fn load(path: &Path) -> Result<Scene> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// [`Scene::load`] with `options`.
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Scene> {
        let is_mesh = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj") || e.eq_ignore_ascii_case("ply"));
        // Each loader checks the extent from the bounds its rounding pass folded.
        if is_mesh {
            file::load_bare_mesh(path, options)
        } else {
            file::load_scene_file(path, options)
        }
    }

    /// Replaces the camera's eye, look-at point and vertical field of view (each `None` keeps
    /// the scene's), given in the scene file's coordinates (before [`place`]); call it once the
    /// image size is set. A camera framed automatically ([`Scene::framed`]) is framed again
    /// for the image's proportions and the field of view when neither point is given. A point
    /// light at the old eye (a bare mesh's headlight) moves with the eye. A degenerate view is
    /// an error naming the `view` setting, and changes nothing.
    pub fn set_view(
        &mut self,
        eye: Option<DVec3>,
        look_at: Option<DVec3>,
        vfov: Option<f64>,
    ) -> Result<()> {
        let c = self.camera;
        let vfov = vfov.unwrap_or(c.vfov);
        let camera = if self.framed && eye.is_none() && look_at.is_none() {
            if !(vfov > 0.0 && vfov < 180.0) {
                return Err(Error::setting(
                    "view",
                    format!("vfov must be in (0, 180) degrees, got {vfov}"),
                ));
            }
            let (lo, hi) = self.bounds().unwrap_or((Vec3::ZERO, Vec3::ONE));
            let s = &self.settings;
            frame_mesh(
                &self.triangles,
                lo,
                hi,
                vfov,
                s.width as f64 / s.height as f64,
            )
        } else {
            let placed = |p: DVec3| p - self.world_offset;
            Camera::new(
                eye.map_or(c.eye, placed),
                look_at.map_or(c.look_at, placed),
                c.up,
                vfov,
            )
            .map_err(|e| match e {
                Error::Setting { message, .. } => Error::setting("view", message),
                other => other,
            })?
        };
        let new_eye = camera.eye;
        let old_eye = c.eye.as_vec3();
        for light in &mut self.lights {
            if light.position == old_eye {
                light.position = new_eye.as_vec3();
            }
        }
        self.camera = camera;
        Ok(())
    }

    /// Whether some triangle has shading normals of its own.
    pub fn has_shading_normals(&self) -> bool {
        !self.normals.is_empty()
    }

    /// Axis-aligned bounds of all triangles (min, max), or `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        if self.triangles.is_empty() {
            return None;
        }
        let corners = |t: &[Vec3; 3]| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
        Some(self.triangles.par_iter().map(corners).reduce(
            || (Vec3::INFINITY, Vec3::NEG_INFINITY),
            |(a, b), (c, d)| (a.min(c), b.max(d)),
        ))
    }

    /// Whether the scene is at least [`MIN_EXTENT`] across; the error ([`Error::Setting`],
    /// key `scene`) says what to do.
    pub fn check_extent(&self) -> Result<()> {
        match extent_problem(self.bounds()) {
            None => Ok(()),
            Some(message) => Err(Error::setting("scene", message)),
        }
    }

    /// How many rays one camera ray can branch into through sampled children, and whether
    /// that is within [`MAX_BRANCHING`]; the error ([`Error::Setting`]) names the key to
    /// lower. Glossy samples count only where some reflecting material is glossy.
    pub fn check_branching(&self) -> Result<()> {
        let s = &self.settings;
        let glossy = self.materials.iter().any(|m| m.glossy && m.kind.reflects());
        let gi_levels = s.gi_depth.min(s.max_depth) as i32;
        let glossy_levels = if glossy {
            s.glossy_depth.min(s.max_depth) as i32
        } else {
            0
        };
        let branching = (s.gi_samples.max(1) as f64).powi(gi_levels)
            * (s.glossy_samples as f64).powi(glossy_levels);
        if branching <= MAX_BRANCHING {
            return Ok(());
        }
        let key = if s.gi_samples > 1 {
            "gi_samples"
        } else {
            "glossy_samples"
        };
        Err(Error::setting(
            key,
            format!(
                "gi_samples^gi_depth × glossy_samples^glossy_depth = {}^{gi_levels} × {}^{glossy_levels} rays per camera ray is more than {MAX_BRANCHING}: lower the depths or the samples (gi_samples = 1 with more spp is path tracing)",
                s.gi_samples, s.glossy_samples
            ),
        ))
    }

    /// Whether any material spawns secondary (reflected or refracted) rays, or diffuse
    /// inter-reflection is on.
    pub fn has_secondary_rays(&self) -> bool {
        self.materials.iter().any(|m| m.kind.reflects()) || self.settings.gi_samples > 0
    }
}

/// The offset subtracted from every position of a scene before it is rounded to f32, so that
/// f32 precision follows the scene's size, not its distance from the file's origin: a scene
/// translated far away (say by 1e4) renders like the original. Positions are translated in f64
/// (exact for f32 inputs and moderate offsets), so the offset is zero unless the scene's centre
/// lies farther from the origin than twice its half extent: then it is the bounds' centre.
pub fn place(mesh: &obj::LoadedMesh) -> Placement {
    if mesh.triangles.is_empty() {
        return Placement {
            offset: DVec3::ZERO,
            corner_bounds: None,
        };
    }
    // Bounds of the corners (not of every vertex: unused and skipped ones do not count), as
    // the loader folded them, or folded here.
    let (lo, hi) = mesh.corner_bounds.unwrap_or_else(|| corner_bounds(mesh));
    let centre = (lo + hi) * 0.5;
    let half = ((hi - lo) * 0.5).max_element();
    let offset = if centre.abs().max_element() > 2.0 * half {
        centre
    } else {
        DVec3::ZERO
    };
    Placement {
        offset,
        corner_bounds: Some((lo, hi)),
    }
}

/// The bounds of `mesh`'s triangles' corners (min, max), on every core.
pub fn corner_bounds(mesh: &obj::LoadedMesh) -> (DVec3, DVec3) {
    let p = &mesh.positions;
    let bounds = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (a.min(b).min(c), a.max(b).max(c))
    };
    mesh.triangles.par_iter().map(bounds).reduce(
        || (DVec3::INFINITY, DVec3::NEG_INFINITY),
        |(a, b), (c, d)| (a.min(c), b.max(d)),
    )
}

/// Where [`place`] puts a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// What [`round_triangles`] subtracts from every position.
    pub offset: DVec3,
    /// The bounds of the triangles' corners before that (min, max); `None` without triangles.
    pub corner_bounds: Option<(DVec3, DVec3)>,
}

/// What [`round_triangles`] makes of a loaded mesh.
pub struct Rounded {
    pub triangles: Vec<[Vec3; 3]>,
    pub materials: Vec<u32>,
    /// The kept triangles' shading normals (empty when flat) and texture coordinates (empty
    /// when none).
    pub normals: Vec<[Vec3; 3]>,
    pub uvs: Vec<[glam::Vec2; 3]>,
    /// Triangles that rounding made zero-area, dropped.
    pub dropped: usize,
    /// Triangles beyond [`MAX_COORDINATE`], dropped.
    pub too_far: usize,
    /// Bounds of the kept triangles, `None` when none is kept (what [`Scene::bounds`] gives
    /// of the result, computed in the same pass).
    pub bounds: Option<(Vec3, Vec3)>,
}

/// The triangles moved by `-offset` and rounded to f32, with their materials (on every core);
/// triangles that rounding makes zero-area are dropped and counted, and so are triangles
/// beyond [`MAX_COORDINATE`]. One pass over the triangles gathers the corners and each
/// triangle's fate. When none is dropped, the bounds are those of `placement`, moved and
/// rounded: `x -> f32(x - offset)` never decreases (both steps round to nearest), so it maps
/// the least and the greatest corner coordinate to the least and the greatest rounded one.
/// Otherwise a second pass folds the kept triangles' bounds.
pub fn round_triangles(mesh: obj::LoadedMesh, placement: &Placement) -> Rounded {
    let offset = placement.offset;
    let rounded: Vec<Vec3> = mesh
        .positions
        .par_iter()
        .map(|&v| (v - offset).as_vec3())
        .collect();
    // Fate: 0 kept, 1 zero area once rounded, 2 beyond the coordinate range; the rare dropped
    // ones go afterwards. The corners are gathered into a fresh array on every core, not
    // into one zero-filled first: most of this pass' time is the page faults on that array
    // (36 MB for a million triangles), and this way both cores take them (PERF.md).
    let fate_of = |r: &[Vec3; 3]| {
        let [a, b, c] = r.map(|v| v.as_dvec3());
        if !in_range(r) {
            2u8
        } else if (b - a).cross(c - a) == DVec3::ZERO {
            1
        } else {
            0
        }
    };
    let (out, fate): (Vec<[Vec3; 3]>, Vec<u8>) = mesh
        .triangles
        .par_iter()
        .map(|t| {
            let r = t.map(|i| rounded[i as usize]);
            (r, fate_of(&r))
        })
        .unzip();
    let dropped = fate.iter().filter(|&&f| f == 1).count();
    let too_far = fate.iter().filter(|&&f| f == 2).count();
    let rounded_bounds =
        |(lo, hi): (DVec3, DVec3)| ((lo - offset).as_vec3(), (hi - offset).as_vec3());
    let (lo, hi) = match placement.corner_bounds {
        Some(b) if dropped + too_far == 0 => rounded_bounds(b),
        _ => kept_bounds(&out, &fate),
    };
    drop(rounded);
    let (mut out, mut mats, mut normals, mut uvs) = (out, mesh.materials, mesh.normals, mesh.uvs);
    if dropped + too_far > 0 {
        keep_kept(&mut out, &fate);
        keep_kept(&mut mats, &fate);
        if !normals.is_empty() {
            keep_kept(&mut normals, &fate);
        }
        if !uvs.is_empty() {
            keep_kept(&mut uvs, &fate);
        }
    }
    Rounded {
        bounds: (!out.is_empty()).then_some((lo, hi)),
        triangles: out,
        materials: mats,
        normals,
        uvs,
        dropped,
        too_far,
    }
}

/// The bounds of the triangles of `tris` whose `fate` is 0 (kept), on every core.
fn kept_bounds(tris: &[[Vec3; 3]], fate: &[u8]) -> (Vec3, Vec3) {
    let empty = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    tris.par_iter()
        .zip(fate)
        .filter(|(_, f)| **f == 0)
        .fold(
            || empty,
            |(lo, hi), (r, _)| {
                (
                    lo.min(r[0]).min(r[1]).min(r[2]),
                    hi.max(r[0]).max(r[1]).max(r[2]),
                )
            },
        )
        .reduce(|| empty, |(a, b), (c, d)| (a.min(c), b.max(d)))
}

/// What [`Scene::check_extent`] refuses in a scene of bounds `bounds` (`None`: no
/// triangle, accepted), said as the error's message.
pub(crate) fn extent_problem(bounds: Option<(Vec3, Vec3)>) -> Option<String> {
    let (lo, hi) = bounds?;
    let extent = (hi - lo).max_element();
    if extent >= MIN_EXTENT {
        return None;
    }
    Some(format!(
        "the scene is {extent:e} across, less than {MIN_EXTENT:e}: single-precision intersection cannot resolve it; scale the meshes up ([[mesh]] scale) with the camera and lights"
    ))
}

/// Keeps the items of `v` whose `fate` is 0 (kept), in order.
pub(crate) fn keep_kept<T>(v: &mut Vec<T>, fate: &[u8]) {
    let mut keep = fate.iter().map(|&f| f == 0);
    v.retain(|_| keep.next().unwrap_or(false));
}

/// The first view of a bare mesh: from the front (+z), 30 degrees to the right (+x) and 20
/// degrees above (+y up, as OBJ files are written), with a vertical field of view of `vfov`
/// degrees, as close as every vertex of `triangles` allows in an image of `aspect` (width
/// over height) with a 5 % margin each side, and the model centred. A three-quarter view
/// shows the model's depth, which a view along an axis hides.
///
/// The camera looks along −`dir` from `look_at + dir·D`, `look_at = c + a·right + b·up` for
/// the bounds' centre `c`. A vertex at `c + q` with frame coordinates (x, y, z) = (q·right,
/// q·up, q·dir) is in the frame when |x − a| ≤ t·(D − z) and |y − b| ≤ t_v·(D − z), t_v the
/// frame's half-height over its distance and t = t_v·aspect its half-width's. For a fixed D some `a` fits every vertex iff
/// max(x − t(D − z)) ≤ min(x + t(D − z)): the smallest such D is
/// (max(x/t + z) + max(−x/t + z))/2, and the middle of the interval,
/// a = (max(x + tz) + min(x − tz))/2, centres the model; the same for y, t_v and b.
pub fn frame_mesh(triangles: &[[Vec3; 3]], lo: Vec3, hi: Vec3, vfov: f64, aspect: f64) -> Camera {
    let centre = (lo.as_dvec3() + hi.as_dvec3()) * 0.5;
    let (azimuth, elevation) = (30f64.to_radians(), 20f64.to_radians());
    let dir = DVec3::new(
        azimuth.sin() * elevation.cos(),
        elevation.sin(),
        azimuth.cos() * elevation.cos(),
    );
    let right = DVec3::Y.cross(dir).normalize();
    let up = dir.cross(right);
    let tv = (vfov.to_radians() * 0.5).tan() / 1.1;
    let th = tv * aspect;
    // Per axis (x with th, y with tv): max(u/t + z), max(−u/t + z), max(u + tz), −min(u − tz).
    type Extremes = [f64; 8];
    let of_vertex = |v: Vec3| -> Extremes {
        let q = v.as_dvec3() - centre;
        let (x, y, z) = (q.dot(right), q.dot(up), q.dot(dir));
        [
            x / th + z,
            -x / th + z,
            x + th * z,
            -(x - th * z),
            y / tv + z,
            -y / tv + z,
            y + tv * z,
            -(y - tv * z),
        ]
    };
    let join = |a: Extremes, b: Extremes| std::array::from_fn(|k| a[k].max(b[k]));
    let e = triangles
        .par_iter()
        .map(|tri| {
            join(
                join(of_vertex(tri[0]), of_vertex(tri[1])),
                of_vertex(tri[2]),
            )
        })
        .reduce(|| [f64::NEG_INFINITY; 8], join);
    let extent = (hi - lo).max_element() as f64;
    if triangles.is_empty() || !e.iter().all(|v| v.is_finite()) {
        return Camera::new(centre + dir * (1.0 + extent), centre, DVec3::Y, vfov)
            .expect("a framed camera is never degenerate");
    }
    let distance = ((e[0] + e[1]) * 0.5).max((e[4] + e[5]) * 0.5);
    let distance = distance.max(1e-6 * (1.0 + extent));
    let (mut a, mut b) = ((e[2] - e[3]) * 0.5, (e[6] - e[7]) * 0.5);
    // The axis that sets the distance is centred on the screen by the choice above; the other
    // only within its slack: centre its projection (x − a)/(D − z) too, in a few steps (each
    // shift changes the projection a little; the extent fits, so centring keeps it inside).
    for _ in 0..4 {
        let screen = |v: Vec3| {
            let q = v.as_dvec3() - centre;
            let depth = distance - q.dot(dir);
            [(q.dot(right) - a) / depth, (q.dot(up) - b) / depth]
        };
        let bounds = |v: Vec3| {
            let [x, y] = screen(v);
            [x, -x, y, -y]
        };
        let join4 = |p: [f64; 4], q: [f64; 4]| std::array::from_fn(|k| p[k].max(q[k]));
        let m = triangles
            .par_iter()
            .map(|tri| join4(join4(bounds(tri[0]), bounds(tri[1])), bounds(tri[2])))
            .reduce(|| [f64::NEG_INFINITY; 4], join4);
        a += (m[0] - m[1]) * 0.5 * distance;
        b += (m[2] - m[3]) * 0.5 * distance;
    }
    let look_at = centre + right * a + up * b;
    Camera::new(look_at + dir * distance, look_at, DVec3::Y, vfov)
        .expect("a framed camera is never degenerate")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mesh of `n` triangles with corners spread around `centre` by up to `spread`
    /// (xorshift, fixed seed), some coordinates exactly `centre` (signed zeros at the origin).
    fn scattered(n: usize, centre: DVec3, spread: f64, seed: u64) -> obj::LoadedMesh {
        let mut state = seed;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let positions: Vec<DVec3> = (0..3 * n)
            .map(|i| {
                let p = DVec3::new(next(), next(), next()) * spread;
                centre
                    + if i % 7 == 0 {
                        p * DVec3::new(0.0, -0.0, 1.0)
                    } else {
                        p
                    }
            })
            .collect();
        obj::LoadedMesh {
            triangles: (0..n as u32)
                .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
                .collect(),
            materials: vec![0; n],
            positions,
            ..Default::default()
        }
    }

    #[test]
    fn rounded_bounds_are_the_kept_triangles_bounds() {
        // Near the origin (no offset) and far from it (an offset), with and without a
        // triangle that rounding makes zero-area (the bounds then come from the pass that
        // skips it), the bounds equal those folded over the kept triangles.
        for (k, (centre, spread)) in [
            (DVec3::ZERO, 1.0),
            (DVec3::new(1e4, -3e3, 7.5), 2.0),
            (DVec3::new(-2.5e6, 1e6, 0.0), 100.0),
        ]
        .into_iter()
        .enumerate()
        {
            for flat in [false, true] {
                let mut mesh = scattered(500, centre, spread, 0x9e37_79b9 + k as u64);
                if flat {
                    // Three corners apart by less than f32 resolves at this size.
                    let c = centre + DVec3::splat(spread * 2.0);
                    let tiny = spread * 1e-12;
                    let base = mesh.positions.len() as u32;
                    mesh.positions
                        .extend([c, c + DVec3::X * tiny, c + DVec3::Y * tiny]);
                    mesh.triangles.push([base, base + 1, base + 2]);
                    mesh.materials.push(0);
                }
                let placement = place(&mesh);
                let r = round_triangles(mesh, &placement);
                assert_eq!(r.dropped, usize::from(flat));
                let (lo, hi) = kept_bounds(&r.triangles, &vec![0; r.triangles.len()]);
                assert_eq!(r.bounds, Some((lo, hi)), "centre {centre}, flat {flat}");
            }
        }
    }
}
