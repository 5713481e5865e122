//! What a render may hold in memory, estimated before it starts, and the check that refuses a
//! render that cannot fit (rather than letting the kernel's OOM killer find out).
//!
//! The bound, as README.md ("Memory") states it:
//! - the film: 12 bytes per pixel of the window (16 more with path signatures), plus 3 per
//!   pixel for a PNG's 8-bit copy; 3 only when the packet engine keeps the sRGB bytes alone
//!   (`RenderOptions::srgb8`, the command line's PNG);
//! - the scene and its trees: about [`BYTES_PER_TRIANGLE`] per triangle, and the shading
//!   normals (36 bytes a triangle) of scenes that have them;
//! - per thread (packet engine): the tile's camera rays, and per level at most one chunk of
//!   [`LEVEL_RAYS`] rays waiting (or one packet's children, when a ray can branch
//!   into more than `LEVEL_RAYS / lanes`), plus one chunk's hits, surfaces and scattered
//!   shadow rays; the reference holds one path per thread.
//!
//! Nothing else grows with the image, the depth or the branching.

use super::wavefront::LEVEL_RAYS;
use super::{Engine, RenderOptions};
use crate::error::{Error, Result};
use crate::scene::Scene;

/// Bytes of one ray in a level batch (origin, direction, t_max, pixel and weight, path key
/// and flags) and of its hit and surface in the shading passes (with the geometric normal and
/// shadow point of smooth scenes), rounded up.
const RAY_BYTES: u64 = 64;
const SURFACE_BYTES: u64 = 136;
/// Scattered shadow rays are traced in chunks of this many (`wavefront::sampled`).
const SCATTERED_RAYS: u64 = 1 << 16;
const SCATTERED_BYTES: u64 = 48;
/// Scene triangle, its material, SoA copy, tree nodes and the build's temporaries: an upper
/// bound for either entry point (a borrowed scene keeps its 40-byte list beside the 60-byte
/// arrays, 32-byte nodes and the builder's 28 bytes; `render_owned` peaks at 68-86 bytes a
/// triangle on large meshes, PERF.md session 4).
pub const BYTES_PER_TRIANGLE: u64 = 200;

/// The estimate, by part, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    pub film: u64,
    pub scene: u64,
    pub per_thread: u64,
    pub threads: u64,
}

impl MemoryEstimate {
    pub fn total(&self) -> u64 {
        self.film + self.scene + self.per_thread * self.threads
    }
}

/// The bound for rendering `scene` with `engine` and `options` on `threads` threads.
pub fn estimate(
    scene: &Scene,
    engine: &Engine,
    options: &RenderOptions,
    threads: usize,
) -> MemoryEstimate {
    let s = &scene.settings;
    let window = s.window();
    let pixels = window.width as u64 * window.height as u64;
    // The reference makes its film and encodes it at the end; the packet engine encodes as it
    // goes.
    let colour = if options.srgb8 && engine.packet_options().is_some() {
        3
    } else {
        12 + 3
    };
    let film = pixels * (colour + if options.record_paths { 16 } else { 0 });
    let scene_bytes = scene.triangles.len() as u64 * BYTES_PER_TRIANGLE
        + std::mem::size_of_val(&scene.normals[..]) as u64;
    let per_thread = if let Some(packet) = engine.packet_options() {
        let lanes = packet.lanes.lanes() as u64;
        // The larger of the orders' own tiles where none is given (the estimate is a bound).
        let tile = (packet.tile)
            .unwrap_or(super::wavefront::DEPTH_FIRST_TILE)
            .max(1) as u64;
        let branching = 2 + s.glossy_samples as u64 + s.gi_samples as u64;
        let chunk = (LEVEL_RAYS as u64).max(lanes * branching);
        let levels = s.max_depth as u64 + 1;
        (tile * tile + levels * chunk) * RAY_BYTES
            + chunk * SURFACE_BYTES
            + SCATTERED_RAYS * SCATTERED_BYTES
            + tile * tile * 40 // the tile's accumulators
    } else {
        1 << 20
    };
    MemoryEstimate {
        film,
        scene: scene_bytes,
        per_thread,
        threads: threads.max(1) as u64,
    }
}

/// Memory the system says it can still give (`MemAvailable` in `/proc/meminfo`), where it
/// says (Linux).
pub fn available_bytes() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses a render whose [`estimate`] exceeds the memory available, naming the figures and
/// what to lower.
pub fn check(
    scene: &Scene,
    engine: &Engine,
    options: &RenderOptions,
    threads: usize,
) -> Result<()> {
    let e = estimate(scene, engine, options, threads);
    let Some(available) = available_bytes() else {
        return Ok(());
    };
    if e.total() <= available {
        return Ok(());
    }
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    Err(Error::setting(
        "memory",
        format!(
            "this render may need {:.0} MiB (film {:.0} MiB, scene {:.0} MiB, {} threads × {:.0} MiB) but {:.0} MiB are available: lower the image size, the thread count or the tile size",
            mib(e.total()),
            mib(e.film),
            mib(e.scene),
            e.threads,
            mib(e.per_thread),
            mib(available)
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_does_not_grow_with_branching_beyond_a_packet() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-room.toml");
        let mut scene = Scene::load(&path).unwrap();
        let (engine, options) = (Engine::packet(), RenderOptions::default());
        let base = estimate(&scene, &engine, &options, 2);
        // The seed room: film 1080² × 15 bytes, a few MiB per thread.
        assert_eq!(base.film, 1080 * 1080 * 15);
        let srgb8 = RenderOptions {
            srgb8: true,
            ..RenderOptions::default()
        };
        assert_eq!(estimate(&scene, &engine, &srgb8, 2).film, 1080 * 1080 * 3);
        let reference = estimate(&scene, &Engine::Reference, &srgb8, 2);
        assert_eq!(reference.film, 1080 * 1080 * 15);
        assert!(base.per_thread < 32 << 20, "{base:?}");
        scene.settings.gi_samples = 4096;
        let gi = estimate(&scene, &engine, &options, 2);
        assert!(
            gi.per_thread < 8 * base.per_thread,
            "{gi:?} against {base:?}"
        );
    }
}
