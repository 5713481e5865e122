//! lancer — *lancer de rayons*: a Whitted ray tracer for triangle scenes.
//!
//! Data flow (see README.md for the user's view):
//!
//! ```text
//! scene file (TOML) + OBJ/MTL ── scene::Scene::load ──> Scene { triangles, normals, materials, lights, area lights, camera, settings }
//!                                                          │
//!                  Scene::apply(SettingsOverride) (the command line's flags)
//!                                                          │
//!                                  render::render(scene, Engine::Packet(options) | Engine::Reference)
//!      packet (default): accel::Accel::build ──> TriangleSoa (leaf order) + flattened BVH nodes
//!                        (+ per point light, a tree of only the triangles that can block it)
//!                        render::wavefront: per 16x16 tile, per recursion level:
//!                          RaySoa ─ trace_closest ─> HitSoa ─ gather ─> SurfaceSoa (shading normals in SIMD)
//!                          per light: shadow rays (N·L > 0) ─ trace_occluded_from ─> Phong in bulk
//!                          area-light samples, occlusion rays ─ trace_occluded ─> added if open
//!                          mirrors/glass/glossy/diffuse ─> next level's RaySoa (compacted, reused)
//!                        (--order depth-first, flat Whitted scenes: packet by packet instead,
//!                         each camera packet's reflection/refraction packets depth first)
//!      reference:        f64, one ray at a time, plain recursion (the oracle)
//!      both:             render::effects + render::sampling: the same keyed random samples
//!                                                          ▼
//!                                  RenderOutput { film::Image (linear RGB), ray counts, times }
//!                                                          │
//!                                  film::write_image ──> PNG (8-bit sRGB) or EXR (linear float)
//! ```
//!
//! Modules by responsibility: [`scene`] (files, camera, lights, materials), [`accel`] (SoA
//! triangles, BVH, packet kernels), [`mod@render`] (engines, shading, the self-intersection rule),
//! [`film`] (pixels, colour, image I/O).

pub mod accel;
pub mod accuracy;
pub mod error;
pub mod film;
pub mod render;
pub mod scene;

pub use error::{Error, Result};
pub use film::Image;
pub use render::{
    Engine, RayCounts, RenderOptions, RenderOutput, render, render_owned, render_with,
};
pub use scene::{RenderSettings, Scene, SettingsOverride};

/// The SIMD features this build was compiled with (`target-cpu=native` through
/// `.cargo/config.toml`); the packet engine needs AVX2 and FMA to be fast on x86-64.
pub fn simd_features() -> Vec<&'static str> {
    let mut v = Vec::new();
    if cfg!(target_feature = "sse4.1") {
        v.push("sse4.1");
    }
    if cfg!(target_feature = "avx") {
        v.push("avx");
    }
    if cfg!(target_feature = "avx2") {
        v.push("avx2");
    }
    if cfg!(target_feature = "fma") {
        v.push("fma");
    }
    v
}

/// Whether the build has the SIMD features the packet engine is tuned for. False when, for
/// instance, a `RUSTFLAGS` variable in the environment replaced `.cargo/config.toml`.
pub fn has_tuned_simd() -> bool {
    !cfg!(target_arch = "x86_64") || (cfg!(target_feature = "avx2") && cfg!(target_feature = "fma"))
}

/// The process's peak resident memory so far (`VmHWM` in `/proc/self/status`), where the
/// system reports it (Linux); `None` elsewhere.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Below this size glibc's malloc serves allocations from its heaps; above, by `mmap`.
const MMAP_THRESHOLD: i32 = 128 << 10;

/// Keeps the allocator from holding on to freed memory: glibc raises its mmap threshold each
/// time a large block is freed (up to 32 MiB), after which the builder's and loader's
/// temporaries of a few MiB come from heaps that keep their pages when freed; on the
/// million-triangle scene that held some 40 MiB more at the peak (PERF.md). Fixing the
/// threshold at its initial value returns every large block to the system when it is freed.
/// Returns whether the setting was applied (only with glibc). Call it before other threads
/// start.
pub fn release_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: `mallopt` only changes glibc's allocator parameters; it takes two plain
        // integers, dereferences no pointer of ours and is documented as safe to call at any
        // time (it takes the allocator's lock). M_MMAP_THRESHOLD with a value below
        // HEAP_MAX / 2 (32 MiB) is accepted. Exercised by `tests::allocator_setting_applies`.
        unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn allocator_setting_applies() {
        let applied = super::release_freed_memory();
        assert_eq!(applied, cfg!(all(target_os = "linux", target_env = "gnu")));
        // Allocating and freeing a large block afterwards still works.
        let v = vec![1u8; 64 << 20];
        assert_eq!(v.iter().map(|&b| b as usize).sum::<usize>(), 64 << 20);
    }
}
