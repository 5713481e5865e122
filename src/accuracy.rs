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
use crate::render::{Engine, RenderOutput, render};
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

/// `runs` renders of one variant: the last one's output and the median render time.
struct MedianRun {
    output: RenderOutput,
    render_ms: f64,
}

fn timed(scene: &Scene, engine: Engine, runs: usize) -> Result<MedianRun> {
    let mut times = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs.max(1) {
        let out = render(scene, engine, &|_| {})?;
        times.push(out.render_ms);
        last = Some(out);
    }
    times.sort_by(f64::total_cmp);
    Ok(MedianRun {
        output: last.expect("at least one run"),
        render_ms: times[times.len() / 2],
    })
}

/// The run-time-against-error rows for `scene` (its own settings; `runs` renders per variant).
pub fn run_time_vs_error(scene: &Scene, runs: usize) -> Result<Vec<Row>> {
    let exact = PacketOptions::default();
    let mut rows = Vec::new();
    let reference = timed(scene, Engine::Reference, 1)?;
    let packet = timed(scene, Engine::Packet(exact), runs)?;
    rows.push(Row {
        group: "engine",
        label: "reference (f64, scalar)".into(),
        render_ms: reference.render_ms,
        rays: reference.output.rays.total(),
        baseline: "itself".into(),
        error: compare(&reference.output.image, &reference.output.image)?,
    });
    rows.push(Row {
        group: "engine",
        label: "packet (f32, SIMD)".into(),
        render_ms: packet.render_ms,
        rays: packet.output.rays.total(),
        baseline: "reference".into(),
        error: compare(&reference.output.image, &packet.output.image)?,
    });
    let packet = packet.output;
    for (label, w) in [
        ("1/4096", 1.0 / 4096.0),
        ("1/1024", 1.0 / 1024.0),
        ("1/256", 1.0 / 256.0),
    ] {
        let options = PacketOptions {
            min_weight: w,
            ..exact
        };
        let run = timed(scene, Engine::Packet(options), runs)?;
        rows.push(Row {
            group: "cutoff",
            label: format!("min weight {label}"),
            render_ms: run.render_ms,
            rays: run.output.rays.total(),
            baseline: "packet, no cut-off".into(),
            error: compare(&packet.image, &run.output.image)?,
        });
    }
    let full = scene.settings.max_depth;
    for depth in [0, 1, 2, 3, 5, 8, 10, 12].into_iter().filter(|&d| d < full) {
        let mut s = scene.clone();
        s.settings.max_depth = depth;
        let run = timed(&s, Engine::Packet(exact), runs)?;
        rows.push(Row {
            group: "depth",
            label: format!("max depth {depth}"),
            render_ms: run.render_ms,
            rays: run.output.rays.total(),
            baseline: format!("packet, max depth {full}"),
            error: compare(&packet.image, &run.output.image)?,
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
    let mut converged_scene = scene.clone();
    count.set(&mut converged_scene.settings, converged);
    let reference = timed(&converged_scene, Engine::packet(), 1)?.output;
    let mut rows = Vec::new();
    for &n in values {
        let mut s = scene.clone();
        count.set(&mut s.settings, n);
        let run = timed(&s, Engine::packet(), runs)?;
        rows.push(Row {
            group: "sampling",
            label: format!("{} {n}", count.key()),
            render_ms: run.render_ms,
            rays: run.output.rays.total(),
            baseline: format!("{} {converged}", count.key()),
            error: compare(&reference.image, &run.output.image)?,
        });
    }
    Ok(rows)
}
