//! Render settings: what the scene file's `[render]` table holds, their limits, and the one
//! override shape every subcommand applies over them.
//!
//! A [`RenderSettings`] is deserialised straight from the `[render]` table (defaults for the
//! keys left out); a [`SettingsOverride`] (the command line's flags, or a job's) replaces
//! some fields and the view, through [`Scene::apply`]; [`RenderSettings::validate`] checks
//! the result before any engine reads it.

use glam::{DVec3, Vec3};
use serde::Deserialize;

use super::Scene;
use crate::error::{Error, Result};

/// Upper bound on image width and height.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Upper bound on `max_depth`.
pub const MAX_DEPTH_LIMIT: u32 = 64;
/// Upper bound on samples per pixel.
pub const MAX_SPP: u32 = 65536;

/// What to render and how: the scene file's `[render]` table, read directly (a key left out
/// keeps its default, an unknown key is an error), then changed by a [`SettingsOverride`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    #[serde(with = "rgb")]
    pub background: Vec3,
    /// Ambient light: each hit adds `Ka * ambient` (times the unoccluded fraction when
    /// `ao_samples > 0`; nothing in physical mode).
    #[serde(with = "rgb")]
    pub ambient: Vec3,
    /// Reflected rays per glossy hit, and the levels below which glossy hits sample
    /// (deeper ones reflect as a perfect mirror).
    pub glossy_samples: u32,
    pub glossy_depth: u32,
    /// Diffuse inter-reflection: cosine-distributed rays per diffuse hit (0 = off), spawned at
    /// hits of level below `gi_depth`; past level [`super::RUSSIAN_ROULETTE_LEVEL`] a ray survives
    /// with the probability of its material's largest Kd component (and is weighted up).
    pub gi_samples: u32,
    pub gi_depth: u32,
    /// Physically based shading: Lambertian Kd/π, energy-normalised highlight
    /// Ks·(Ns + 2)/(2π)·cos^Ns, inverse-square point lights, no ambient (README, "Physical mode").
    pub physical: bool,
    /// Ambient occlusion: rays per hit (0 = off) and their length.
    pub ao_samples: u32,
    pub ao_distance: f32,
    /// Shadow rays per hit and area light, stratified over the quad.
    pub light_samples: u32,
    /// Render only this window of the image (the output is the window's size); every pixel
    /// is the same as in the full render.
    pub crop: Option<Crop>,
}

/// A window of the image: columns `x..x + width`, rows `y..y + height`; in a scene file
/// `crop = [x, y, width, height]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(from = "[u32; 4]")]
pub struct Crop {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl RenderSettings {
    /// The window rendered: the crop, or the whole image.
    pub fn window(&self) -> Crop {
        self.crop.unwrap_or(Crop {
            x: 0,
            y: 0,
            width: self.width,
            height: self.height,
        })
    }
}

/// Most sampled rays of one kind per hit (glossy, diffuse, occlusion, area-light shadow).
pub const MAX_RAYS_PER_HIT: u32 = 4096;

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
            glossy_samples: 8,
            glossy_depth: 1,
            gi_samples: 0,
            gi_depth: 1,
            physical: false,
            ao_samples: 0,
            ao_distance: 1.0,
            light_samples: 16,
            crop: None,
        }
    }
}

impl RenderSettings {
    /// Checks every field's range; the error ([`Error::Setting`]) names the `[render]` key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, message: String| Err(Error::setting(key, message));
        for (key, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return bad(
                    key,
                    format!("must be between 1 and {MAX_IMAGE_SIDE}, got {v}"),
                );
            }
        }
        if self.spp == 0 || self.spp > MAX_SPP {
            return bad(
                "spp",
                format!("must be between 1 and {MAX_SPP}, got {}", self.spp),
            );
        }
        for (key, v) in [
            ("max_depth", self.max_depth),
            ("glossy_depth", self.glossy_depth),
            ("gi_depth", self.gi_depth),
        ] {
            if v > MAX_DEPTH_LIMIT {
                return bad(key, format!("must be at most {MAX_DEPTH_LIMIT}, got {v}"));
            }
        }
        for (key, v) in [
            ("glossy_samples", self.glossy_samples),
            ("gi_samples", self.gi_samples),
            ("ao_samples", self.ao_samples),
            ("light_samples", self.light_samples),
        ] {
            if v > MAX_RAYS_PER_HIT {
                return bad(key, format!("must be at most {MAX_RAYS_PER_HIT}, got {v}"));
            }
        }
        for (key, v) in [
            ("light_samples", self.light_samples),
            ("glossy_samples", self.glossy_samples),
        ] {
            if v == 0 {
                return bad(key, "must be at least 1".to_string());
            }
        }
        if let Some(c) = self.crop {
            let inside = c.width > 0
                && c.height > 0
                && c.x as u64 + c.width as u64 <= self.width as u64
                && c.y as u64 + c.height as u64 <= self.height as u64;
            if !inside {
                return bad(
                    "crop",
                    format!(
                        "the window {}x{} at ({}, {}) must be non-empty and inside the {}x{} image",
                        c.width, c.height, c.x, c.y, self.width, self.height
                    ),
                );
            }
        }
        if !self.ao_distance.is_finite() || self.ao_distance <= 0.0 {
            return bad(
                "ao_distance",
                format!("must be finite and positive, got {}", self.ao_distance),
            );
        }
        for (key, c) in [("background", self.background), ("ambient", self.ambient)] {
            if !c.is_finite() || c.min_element() < 0.0 {
                return bad(key, format!("must be finite and non-negative, got {c:?}"));
            }
        }
        Ok(())
    }
}

impl From<[u32; 4]> for Crop {
    fn from([x, y, width, height]: [u32; 4]) -> Self {
        Crop {
            x,
            y,
            width,
            height,
        }
    }
}

/// A colour written `[r, g, b]`.
mod rgb {
    use glam::Vec3;
    use serde::{Deserialize, Deserializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec3, D::Error> {
        <[f32; 3]>::deserialize(d).map(Vec3::from)
    }
}

/// What a command line (or a job) changes in a loaded scene: each `Some` replaces the scene
/// file's value. The view (eye, look-at point, field of view) is in the scene file's
/// coordinates; see [`Scene::set_view`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SettingsOverride {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub max_depth: Option<u32>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub crop: Option<Crop>,
    pub eye: Option<DVec3>,
    pub look_at: Option<DVec3>,
    pub vfov: Option<f64>,
}

impl SettingsOverride {
    /// `settings` with this override's fields replaced (the view is the scene's).
    pub fn applied_to(&self, settings: RenderSettings) -> RenderSettings {
        RenderSettings {
            width: self.width.unwrap_or(settings.width),
            height: self.height.unwrap_or(settings.height),
            max_depth: self.max_depth.unwrap_or(settings.max_depth),
            spp: self.spp.unwrap_or(settings.spp),
            seed: self.seed.unwrap_or(settings.seed),
            crop: self.crop.or(settings.crop),
            ..settings
        }
    }
}

impl Scene {
    /// Applies `o`: the settings first, then the view, so that a bare mesh's view is framed
    /// for the new image size. The new settings are validated; on an error (naming the
    /// `[render]` key, or `view`) the scene is left as it was.
    pub fn apply(&mut self, o: &SettingsOverride) -> Result<()> {
        let before = self.settings;
        self.settings = o.applied_to(before);
        let result = self
            .settings
            .validate()
            .and_then(|()| self.set_view(o.eye, o.look_at, o.vfov));
        if result.is_err() {
            self.settings = before;
        }
        result
    }
}
