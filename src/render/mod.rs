//! Rendering: the engines that turn a [`Scene`] into an [`Image`], and what they count.
//!
//! A scene enters through [`render`], which checks the settings and hands the scene to the
//! chosen [`Engine`]. Every engine returns a [`RenderOutput`]: the linear image plus ray counts
//! by kind. `reference` is the oracle: plain recursion in f64, one ray at a time.

pub mod offset;
pub mod reference;
pub mod shading;

use std::ops::AddAssign;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::film::Image;
use crate::scene::Scene;

/// Which renderer to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Scalar f64 Whitted ray tracer: one ray at a time, plain recursion; the oracle.
    Reference,
}

impl Engine {
    pub fn name(self) -> &'static str {
        match self {
            Engine::Reference => "reference",
        }
    }
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RayCounts {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
    pub refraction: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection + self.refraction
    }
}

impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
    }
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub image: Image,
    pub rays: RayCounts,
    /// Pixels whose primary ray (every sample's) hit nothing.
    pub background_pixels: u64,
    /// Time spent building acceleration structures, in milliseconds (part of `render`'s work).
    pub build_ms: f64,
    /// Time spent tracing and shading, in milliseconds.
    pub render_ms: f64,
}

/// Called by engines as pixels finish, with the number just finished; must be cheap.
pub type Progress<'a> = &'a (dyn Fn(u64) + Sync);

/// Renders `scene` with `engine` on the current rayon pool.
pub fn render(scene: &Scene, engine: Engine, progress: Progress) -> Result<RenderOutput> {
    scene
        .settings
        .validate()
        .map_err(|(key, message)| Error::setting(key, message))?;
    match engine {
        Engine::Reference => Ok(reference::render(scene, progress)),
    }
}
