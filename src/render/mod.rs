//! Rendering: the engines that turn a [`Scene`] into an [`Image`], and what they count.
//!
//! A scene enters through [`render`], which checks the settings and hands the scene to the
//! chosen [`Engine`]. Every engine returns a [`RenderOutput`]: the linear image plus ray counts
//! by kind. `reference` is the oracle: plain recursion in f64, one ray at a time.

pub mod effects;
pub mod memory;
pub mod merge;
pub mod offset;
pub mod parts;
pub mod reference;
pub mod reference_tree;
pub mod sampling;
pub mod shading;
pub mod wavefront;

use std::ops::AddAssign;
use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::film::Image;
use crate::scene::Scene;

/// Which renderer to run, with the options only it reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Engine {
    /// SoA triangles, BVH, SIMD ray packets traced in wavefronts per recursion level (f32).
    Packet(wavefront::PacketOptions),
    /// Scalar f64 Whitted ray tracer: one ray at a time, plain recursion; the oracle.
    Reference,
}

impl Engine {
    /// The packet engine with its default options.
    pub fn packet() -> Self {
        Engine::Packet(wavefront::PacketOptions::default())
    }

    pub fn name(&self) -> &'static str {
        match self {
            Engine::Packet(_) => "packet",
            Engine::Reference => "reference",
        }
    }

    /// The packet engine's options, or `None` for the reference.
    pub fn packet_options(&self) -> Option<&wavefront::PacketOptions> {
        match self {
            Engine::Packet(options) => Some(options),
            Engine::Reference => None,
        }
    }
}

/// What every engine is asked for besides the image, whichever engine it is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Record every pixel's path signature ([`RenderOutput::path_signatures`]), for engine
    /// comparisons.
    pub record_paths: bool,
    /// Render only this part's tiles ([`parts`]); the image keeps the window's size, with
    /// zero outside the part.
    pub part: Option<parts::Part>,
    /// Render only these samples of each pixel, averaged over their count ([`parts`]).
    pub samples: Option<parts::SampleRange>,
    /// Return the image as its 8-bit sRGB encoding only ([`RenderOutput::srgb8`], what a PNG
    /// holds), without a linear film: [`RenderOutput::image`] then has the image's size but
    /// no pixels. The packet engine encodes each tile's rows as it copies them out, so the
    /// float film (12 bytes a pixel) is never made.
    pub srgb8: bool,
}

/// [`RenderOptions`] resolved for a scene: what an engine's trace reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub record_paths: bool,
    /// Return the 8-bit sRGB encoding instead of the linear film ([`RenderOptions::srgb8`]).
    pub srgb8: bool,
    /// The pixels to render; `None` is the whole window.
    pub pixels: Option<parts::PixelSet>,
    /// The samples of each pixel to render (`0..spp` unless a range is asked for).
    pub samples: parts::SampleRange,
}

impl Selection {
    /// Everything, without path signatures.
    pub fn all(scene: &Scene) -> Self {
        Selection {
            record_paths: false,
            srgb8: false,
            pixels: None,
            samples: parts::SampleRange {
                start: 0,
                end: scene.settings.spp,
            },
        }
    }

    /// `options` for `scene`; an error names the `part` or `samples` setting that does not fit.
    pub fn new(scene: &Scene, options: &RenderOptions) -> Result<Self> {
        let spp = scene.settings.spp;
        let samples = options
            .samples
            .unwrap_or(parts::SampleRange { start: 0, end: spp });
        if samples.is_empty() || samples.end > spp {
            return Err(Error::setting(
                "samples",
                format!(
                    "{}..{} is not a non-empty range of the {spp} samples per pixel (0..{spp})",
                    samples.start, samples.end
                ),
            ));
        }
        let pixels = match options.part {
            Some(part) => Some(parts::PixelSet::of_part(scene.settings.window(), part)?),
            None => None,
        };
        Ok(Selection {
            record_paths: options.record_paths,
            srgb8: options.srgb8,
            pixels,
            samples,
        })
    }

    /// Whether image pixel (`x`, `y`) is rendered.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        self.pixels.as_ref().is_none_or(|p| p.contains(x, y))
    }
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RayCounts {
    pub primary: u64,
    /// Towards point lights and area-light samples.
    pub shadow: u64,
    pub reflection: u64,
    pub refraction: u64,
    /// Glossy reflection samples.
    pub glossy: u64,
    /// Diffuse inter-reflection samples.
    pub diffuse: u64,
    /// Ambient-occlusion rays.
    pub occlusion: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary
            + self.shadow
            + self.reflection
            + self.refraction
            + self.glossy
            + self.diffuse
            + self.occlusion
    }
}

impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.glossy += o.glossy;
        self.diffuse += o.diffuse;
        self.occlusion += o.occlusion;
    }
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The linear image; without pixels (its size only) when [`RenderOptions::srgb8`] asked
    /// for the sRGB encoding instead.
    pub image: Image,
    /// The image's 8-bit sRGB encoding, RGB interleaved, exactly what [`Image::to_srgb8`]
    /// gives of the linear image, when [`RenderOptions::srgb8`] asks for it.
    pub srgb8: Option<Vec<u8>>,
    pub rays: RayCounts,
    /// Pixels whose primary ray (every sample's) hit nothing.
    pub background_pixels: u64,
    /// Packet engine: the most rays one thread held in its level batches at once (bounded by
    /// `wavefront::LEVEL_RAYS` per level); 0 for the reference, which holds one path.
    pub peak_level_rays: usize,
    /// Time spent building acceleration structures, in milliseconds (part of `render`'s work).
    pub build_ms: f64,
    /// Time spent tracing and shading, in milliseconds.
    pub render_ms: f64,
    /// Bytes of the packet engine's acceleration structure and shading data (triangles,
    /// nodes, shadow trees, normals, texture coordinates, textures); 0 for the reference.
    pub accel_bytes: usize,
    /// Per pixel, a signature of every ray event (see [`path`]), when asked for: two engines
    /// whose signatures agree at a pixel traced the same triangles and occlusions there.
    pub path_signatures: Option<Vec<u64>>,
}

/// What an engine's tracing step returns; [`render_with`] adds the phase times and sizes.
#[derive(Clone, Debug)]
pub struct Traced {
    pub image: Image,
    /// [`RenderOutput::srgb8`].
    pub srgb8: Option<Vec<u8>>,
    pub rays: RayCounts,
    pub background_pixels: u64,
    pub peak_level_rays: usize,
    pub path_signatures: Option<Vec<u64>>,
}

/// Path signatures: each ray event hashes to a 64-bit value and a pixel's signature is their
/// wrapping sum, so it does not depend on the order in which an engine visits the events.
pub mod path {
    /// Triangle id recorded for a ray that hits nothing.
    pub const MISS: u64 = u64::MAX;
    /// A ray that ended on an area light.
    pub const EMITTER: u64 = u64::MAX - 1;

    fn mix(mut z: u64) -> u64 {
        // splitmix64's finaliser.
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A ray of recursion `level` whose nearest hit is scene triangle `tri` (or [`MISS`]).
    pub fn hit(level: u32, tri: u64) -> u64 {
        mix(tri.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ level as u64)
    }

    /// Sample `j` of the shadow rays towards area light `light`, blocked or not.
    pub fn area_shadow(level: u32, light: usize, j: u32, blocked: bool) -> u64 {
        mix(shadow(level, light, blocked) ^ 0x8ebc_6af0_9c88_c6e3 ^ ((j as u64) << 8))
    }

    /// Ambient-occlusion ray `i`, blocked or not.
    pub fn occlusion(level: u32, i: u32, blocked: bool) -> u64 {
        mix(shadow(level, 0, blocked) ^ 0x5897_4a2c_4e2b_0d1f ^ ((i as u64) << 8))
    }

    /// A shadow ray cast at recursion `level` towards light `light`, blocked or not.
    pub fn shadow(level: u32, light: usize, blocked: bool) -> u64 {
        mix(0xa076_1d64_78bd_642f ^ ((level as u64) << 32) ^ ((light as u64) << 1) ^ blocked as u64)
    }
}

/// Called by engines as pixels finish, with the number just finished; must be cheap.
pub type Progress<'a> = &'a (dyn Fn(u64) + Sync);

/// Renders `scene` with `engine` on the current rayon pool, without path signatures.
pub fn render(scene: &Scene, engine: Engine, progress: Progress) -> Result<RenderOutput> {
    render_with(scene, engine, RenderOptions::default(), progress)
}

/// [`render`] with the engine-neutral options.
pub fn render_with(
    scene: &Scene,
    engine: Engine,
    options: RenderOptions,
    progress: Progress,
) -> Result<RenderOutput> {
    check_renderable(scene, &engine, &options)?;
    let selection = Selection::new(scene, &options)?;
    let build_start = Instant::now();
    Ok(match engine {
        Engine::Packet(packet) => {
            let prepared = wavefront::Prepared::new(scene, packet).with_selection(selection);
            timed(build_start, &prepared, |p| wavefront::trace(p, progress))
        }
        Engine::Reference => {
            let oracle = reference::Reference::new(scene);
            timed(build_start, &oracle, |r| {
                reference::trace(r, &selection, progress)
            })
        }
    })
}

/// [`render_with`] of a scene given up by its owner: the packet engine consumes its triangle
/// list while it builds its own arrays, so the peak memory of a large mesh holds it once (the
/// command line renders this way). The same image as [`render_with`].
pub fn render_owned(
    mut scene: Scene,
    engine: Engine,
    options: RenderOptions,
    progress: Progress,
) -> Result<RenderOutput> {
    check_renderable(&scene, &engine, &options)?;
    let selection = Selection::new(&scene, &options)?;
    let build_start = Instant::now();
    Ok(match engine {
        Engine::Packet(packet) => {
            let triangles = std::mem::take(&mut scene.triangles);
            let materials = std::mem::take(&mut scene.triangle_material);
            let prepared = wavefront::Prepared::from_owned(&scene, triangles, materials, packet)
                .with_selection(selection);
            timed(build_start, &prepared, |p| wavefront::trace(p, progress))
        }
        Engine::Reference => {
            let oracle = reference::Reference::new(&scene);
            timed(build_start, &oracle, |r| {
                reference::trace(r, &selection, progress)
            })
        }
    })
}

/// What an engine built before tracing, as far as the output reports it.
pub trait Built {
    /// Bytes of the structures built for tracing (0 when the engine does not count them).
    fn accel_bytes(&self) -> usize;
}

/// The one place the phases are timed: `build_start` is when the engine began building
/// `built`; tracing is `trace(built)`.
fn timed<B: Built>(
    build_start: Instant,
    built: &B,
    trace: impl FnOnce(&B) -> Traced,
) -> RenderOutput {
    let build_ms = build_start.elapsed().as_secs_f64() * 1e3;
    let render_start = Instant::now();
    let traced = trace(built);
    RenderOutput {
        image: traced.image,
        srgb8: traced.srgb8,
        rays: traced.rays,
        background_pixels: traced.background_pixels,
        peak_level_rays: traced.peak_level_rays,
        build_ms,
        render_ms: render_start.elapsed().as_secs_f64() * 1e3,
        accel_bytes: built.accel_bytes(),
        path_signatures: traced.path_signatures,
    }
}

/// What both entry points refuse before rendering: invalid settings, too much branching, a
/// scene too small to place, more memory than there is, too many lights.
fn check_renderable(scene: &Scene, engine: &Engine, options: &RenderOptions) -> Result<()> {
    scene.settings.validate()?;
    scene.check_branching()?;
    scene.check_extent()?;
    memory::check(scene, engine, options, rayon::current_num_threads())?;
    for (key, count, limit) in [
        ("light", scene.lights.len(), crate::scene::MAX_POINT_LIGHTS),
        (
            "area_light",
            scene.area_lights.len(),
            crate::scene::MAX_AREA_LIGHTS,
        ),
    ] {
        if count > limit {
            return Err(Error::setting(
                key,
                format!("{count} lights: at most {limit} are supported"),
            ));
        }
    }
    Ok(())
}
