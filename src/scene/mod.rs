//! The scene: triangles, materials, lights, camera and render settings, as the renderers read
//! them.
//!
//! Data enters through [`Scene::load`]: a TOML scene file (`file`) naming OBJ/MTL meshes
//! (`obj`), or a bare OBJ framed automatically. It leaves as plain arrays: one `[Vec3; 3]` and
//! one material index per triangle, in file order. The renderers build their own acceleration
//! structures from these arrays; nothing here is specific to one engine.

pub mod camera;
pub mod file;
pub mod material;
pub mod obj;
pub mod procedural;

use std::path::Path;

use glam::{DVec3, Vec3};

pub use camera::Camera;
pub use material::{Material, MaterialKind};

use crate::error::{Error, Result};

/// Upper bound on image width and height.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Upper bound on `max_depth`.
pub const MAX_DEPTH_LIMIT: u32 = 64;
/// Upper bound on samples per pixel.
pub const MAX_SPP: u32 = 65536;

/// A point light with no distance fall-off (the seed's convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    pub color: Vec3,
}

/// What to render and how; each field can be overridden on the command line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// The primary ray is level 0; reflected and refracted rays are spawned while
    /// level < max_depth.
    pub max_depth: u32,
    /// Samples per pixel; 1 is the pixel centre, more are stratified and jittered.
    pub spp: u32,
    /// Seed of the sampling random numbers (`render::sampling`): another seed, another set of
    /// sample positions; the same seed, the same image.
    pub seed: u64,
    /// Colour of a ray that hits nothing.
    pub background: Vec3,
    /// Ambient light: each hit adds `Ka * ambient`.
    pub ambient: Vec3,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 640,
            height: 480,
            max_depth: 5,
            spp: 1,
            seed: 0,
            background: Vec3::ZERO,
            ambient: Vec3::splat(0.1),
        }
    }
}

impl RenderSettings {
    /// Checks every field's range; the error names the `[render]` key.
    pub fn validate(&self) -> std::result::Result<(), (&'static str, String)> {
        let side = |key, v: u32| {
            if v == 0 || v > MAX_IMAGE_SIDE {
                Err((
                    key,
                    format!("must be between 1 and {MAX_IMAGE_SIDE}, got {v}"),
                ))
            } else {
                Ok(())
            }
        };
        side("width", self.width)?;
        side("height", self.height)?;
        if self.spp == 0 || self.spp > MAX_SPP {
            return Err((
                "spp",
                format!("must be between 1 and {MAX_SPP}, got {}", self.spp),
            ));
        }
        if self.max_depth > MAX_DEPTH_LIMIT {
            return Err((
                "max_depth",
                format!("must be at most {MAX_DEPTH_LIMIT}, got {}", self.max_depth),
            ));
        }
        for (key, c) in [("background", self.background), ("ambient", self.ambient)] {
            if !c.is_finite() || c.min_element() < 0.0 {
                return Err((key, format!("must be finite and non-negative, got {c:?}")));
            }
        }
        Ok(())
    }
}

/// A scene ready to render.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Vertices of each triangle, counter-clockwise seen from the side the normal points to.
    pub triangles: Vec<[Vec3; 3]>,
    /// Index into `materials` for each triangle.
    pub triangle_material: Vec<u32>,
    pub materials: Vec<Material>,
    pub lights: Vec<PointLight>,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Things the loader worked around (missing MTL, skipped triangles...), one line each.
    pub warnings: Vec<String>,
    /// Where the scene file's origin went: every position here (triangles, camera, lights) is
    /// the file's position minus this offset (see [`place`]). Zero for most scenes.
    pub world_offset: DVec3,
}

impl Scene {
    /// Loads a TOML scene file, or a bare `.obj` framed with default camera and light.
    pub fn load(path: &Path) -> Result<Scene> {
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj {
            file::load_bare_obj(path)
        } else {
            file::load_scene_file(path)
        }
    }

    /// Axis-aligned bounds of all triangles (min, max), or `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.triangles.iter().flatten();
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }

    /// Whether any material spawns secondary (reflected or refracted) rays.
    pub fn has_secondary_rays(&self) -> bool {
        self.materials.iter().any(|m| m.kind.reflects())
    }
}

/// The offset subtracted from every position of a scene before it is rounded to f32, so that
/// f32 precision follows the scene's size, not its distance from the file's origin: a scene
/// translated far away (say by 1e4) renders like the original. Positions are translated in f64
/// (exact for f32 inputs and moderate offsets), so the offset is zero unless the scene's centre
/// lies farther from the origin than twice its half extent: then it is the bounds' centre.
pub fn place(triangles: &[[DVec3; 3]]) -> DVec3 {
    let mut it = triangles.iter().flatten();
    let Some(&first) = it.next() else {
        return DVec3::ZERO;
    };
    let (lo, hi) = it.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let centre = (lo + hi) * 0.5;
    let half = ((hi - lo) * 0.5).max_element();
    if centre.abs().max_element() > 2.0 * half {
        centre
    } else {
        DVec3::ZERO
    }
}

/// Triangles moved by `-offset` and rounded to f32; triangles that rounding makes zero-area
/// are dropped (with their material), and counted.
pub fn round_triangles(
    triangles: &[[DVec3; 3]],
    materials: &[u32],
    offset: DVec3,
) -> (Vec<[Vec3; 3]>, Vec<u32>, usize) {
    let mut out = Vec::with_capacity(triangles.len());
    let mut mats = Vec::with_capacity(triangles.len());
    let mut dropped = 0;
    for (t, &m) in triangles.iter().zip(materials) {
        let r = t.map(|v| (v - offset).as_vec3());
        let [a, b, c] = r.map(|v| v.as_dvec3());
        if (b - a).cross(c - a) == DVec3::ZERO {
            dropped += 1;
            continue;
        }
        out.push(r);
        mats.push(m);
    }
    (out, mats, dropped)
}

/// A camera framing `bounds` from the front (+z side), slightly above, with a 40 degree field of
/// view: used for bare OBJ files.
pub fn frame_bounds(lo: Vec3, hi: Vec3) -> Camera {
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let vfov: f64 = 40.0;
    let distance = radius / (vfov.to_radians() * 0.5).sin();
    let eye = centre + DVec3::new(0.0, 0.25, 1.0).normalize() * distance;
    Camera::new(eye, centre, DVec3::Y, vfov).expect("a framed camera is never degenerate")
}

pub(crate) fn invalid_setting(file: &Path, key: &str, message: String) -> Error {
    Error::input(file, Some(format!("[render] {key}")), message)
}
