//! Run time against error: the figures behind `lancer bench` and PERF.md's accuracy table.
//!
//! For one scene, each variant is rendered `runs` times (median time) and compared with its
//! baseline by [`crate::film::compare`]: the packet engine (f32) against the f64 reference, the
//! child-weight cut-offs against the exact packet render, and each maximum depth below the
//! scene's against the scene's own depth. The CLI reports the rows (`lancer bench`: a Markdown
//! table, JSON, an SVG plot).

use serde::Serialize;

use crate::error::Result;
use crate::film::compare::{Comparison, compare};
use crate::render::wavefront::PacketOptions;
use crate::render::{Engine, RenderOutput, render_with};
use crate::scene::{RenderSettings, Scene};

/// One variant: what it is, its median render time, rays traced, and its error.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// `engine`, `cutoff`, `depth` or `sampling`.
    pub group: &'static str,
    pub label: String,
    pub render_ms: f64,
    pub rays: u64,
    /// What the error is measured against.
    pub baseline: String,
    pub error: Comparison,
}

fn timed(
    scene: &Scene,
    engine: Engine,
    options: PacketOptions,
    runs: usize,
) -> Result<(RenderOutput, f64)> {
    let mut times = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs.max(1) {
        let out = render_with(scene, engine, options, &|_| {})?;
        times.push(out.render_ms);
        last = Some(out);
    }
    times.sort_by(f64::total_cmp);
    Ok((last.expect("at least one run"), times[times.len() / 2]))
}

/// The run-time-against-error rows for `scene` (its own settings; `runs` renders per variant).
pub fn run_time_vs_error(scene: &Scene, runs: usize) -> Result<Vec<Row>> {
    let exact = PacketOptions::default();
    let mut rows = Vec::new();
    let (reference, ref_ms) = timed(scene, Engine::Reference, exact, 1)?;
    let (packet, packet_ms) = timed(scene, Engine::Packet, exact, runs)?;
    rows.push(Row {
        group: "engine",
        label: "reference (f64, scalar)".into(),
        render_ms: ref_ms,
        rays: reference.rays.total(),
        baseline: "itself".into(),
        error: compare(&reference.image, &reference.image)?,
    });
    rows.push(Row {
        group: "engine",
        label: "packet (f32, SIMD)".into(),
        render_ms: packet_ms,
        rays: packet.rays.total(),
        baseline: "reference".into(),
        error: compare(&reference.image, &packet.image)?,
    });
    for (label, w) in [
        ("1/4096", 1.0 / 4096.0),
        ("1/1024", 1.0 / 1024.0),
        ("1/256", 1.0 / 256.0),
    ] {
        let options = PacketOptions {
            min_weight: w,
            ..exact
        };
        let (out, ms) = timed(scene, Engine::Packet, options, runs)?;
        rows.push(Row {
            group: "cutoff",
            label: format!("min weight {label}"),
            render_ms: ms,
            rays: out.rays.total(),
            baseline: "packet, no cut-off".into(),
            error: compare(&packet.image, &out.image)?,
        });
    }
    let full = scene.settings.max_depth;
    for depth in [0, 1, 2, 3, 5, 8, 10, 12].into_iter().filter(|&d| d < full) {
        let mut s = scene.clone();
        s.settings.max_depth = depth;
        let (out, ms) = timed(&s, Engine::Packet, exact, runs)?;
        rows.push(Row {
            group: "depth",
            label: format!("max depth {depth}"),
            render_ms: ms,
            rays: out.rays.total(),
            baseline: format!("packet, max depth {full}"),
            error: compare(&packet.image, &out.image)?,
        });
    }
    Ok(rows)
}

/// A sample count `lancer bench --sampling` can vary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleCount {
    Spp,
    GlossySamples,
    GiSamples,
    LightSamples,
    AoSamples,
}

impl SampleCount {
    /// The `[render]` key.
    pub fn key(self) -> &'static str {
        match self {
            SampleCount::Spp => "spp",
            SampleCount::GlossySamples => "glossy_samples",
            SampleCount::GiSamples => "gi_samples",
            SampleCount::LightSamples => "light_samples",
            SampleCount::AoSamples => "ao_samples",
        }
    }

    /// Sets this count in `s`.
    pub fn set(self, s: &mut RenderSettings, n: u32) {
        *match self {
            SampleCount::Spp => &mut s.spp,
            SampleCount::GlossySamples => &mut s.glossy_samples,
            SampleCount::GiSamples => &mut s.gi_samples,
            SampleCount::LightSamples => &mut s.light_samples,
            SampleCount::AoSamples => &mut s.ao_samples,
        } = n;
    }
}

/// Sample count against time and error: `scene` rendered (packet engine, `runs` times each)
/// with `count` set to each of `values`, every render compared with one made with `converged`
/// samples and everything else the same. The random numbers are keyed on what they are for,
/// so the renders differ only by the samples they take.
pub fn sampling_rows(
    scene: &Scene,
    count: SampleCount,
    values: &[u32],
    converged: u32,
    runs: usize,
) -> Result<Vec<Row>> {
    let exact = PacketOptions::default();
    let mut converged_scene = scene.clone();
    count.set(&mut converged_scene.settings, converged);
    let (reference, _) = timed(&converged_scene, Engine::Packet, exact, 1)?;
    let mut rows = Vec::new();
    for &n in values {
        let mut s = scene.clone();
        count.set(&mut s.settings, n);
        let (out, ms) = timed(&s, Engine::Packet, exact, runs)?;
        rows.push(Row {
            group: "sampling",
            label: format!("{} {n}", count.key()),
            render_ms: ms,
            rays: out.rays.total(),
            baseline: format!("{} {converged}", count.key()),
            error: compare(&reference.image, &out.image)?,
        });
    }
    Ok(rows)
}
