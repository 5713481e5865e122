//! lancer — *lancer de rayons*: a Whitted ray tracer for triangle scenes.
//!
//! Data flow (see README.md for the user's view):
//!
//! ```text
//! scene file (TOML) + OBJ/MTL ── scene::Scene::load ──> Scene { triangles, materials, lights, area lights, camera, settings }
//!                                                          │
//!                                  render::render(scene, engine)
//!      packet (default): accel::Accel::build ──> TriangleSoa (leaf order) + flattened BVH nodes
//!                        (+ per point light, a tree of only the triangles that can block it)
//!                        render::wavefront: per 16x16 tile, per recursion level:
//!                          RaySoa ─ trace_closest ─> HitSoa ─ gather ─> SurfaceSoa
//!                          per light: shadow rays (N·L > 0) ─ trace_occluded_from ─> Phong in bulk
//!                          area-light samples, occlusion rays ─ trace_occluded ─> added if open
//!                          mirrors/glass/glossy/diffuse ─> next level's RaySoa (compacted, reused)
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
pub use render::{Engine, RayCounts, RenderOutput, render, render_with};
pub use scene::{RenderSettings, Scene};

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
