//! Run time against error: the figures behind `lancer bench` and PERF.md's accuracy table.
//!
//! For one scene, each variant is rendered `runs` times (median time) and compared with its
//! baseline by [`crate::film::compare`]: the packet engine (f32) against the f64 reference, the
//! child-weight cut-offs against the exact packet render, and each maximum depth below the
//! scene's against the scene's own depth. [`svg_plot`] draws time against RMSE.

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
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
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

/// The rows as a Markdown table.
pub fn markdown_table(rows: &[Row]) -> String {
    let mut t = String::from(
        "| variant | render_ms | rays | against | RMSE | max abs | pixels > 0 levels | > 2 levels | largest |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let e = &r.error;
        t.push_str(&format!(
            "| {} | {:.1} | {} | {} | {:.2e} | {:.2e} | {:.3} % | {:.3} % | {} |\n",
            r.label,
            r.render_ms,
            r.rays,
            r.baseline,
            e.rmse,
            e.max_abs,
            e.percent_over_0,
            e.percent_over_2,
            e.max_levels
        ));
    }
    t
}

/// An SVG scatter plot of render time (x, linear) against RMSE (y, logarithmic; exact variants
/// drawn on the bottom line), one colour per group, each point labelled. Baselines compared
/// with themselves (the reference) are left out, so the fast variants fill the width.
pub fn svg_plot(rows: &[Row], title: &str) -> String {
    let rows: Vec<&Row> = rows.iter().filter(|r| r.baseline != "itself").collect();
    let (w, h, left, right, top, bottom) = (760.0, 480.0, 80.0, 220.0, 40.0, 60.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let max_ms = rows.iter().map(|r| r.render_ms).fold(1e-9, f64::max) * 1.05;
    let floor = 1e-7f64;
    let max_err = rows
        .iter()
        .map(|r| r.error.rmse)
        .fold(floor * 10.0, f64::max)
        * 2.0;
    let (lmin, lmax) = (floor.log10(), max_err.log10());
    let x = |ms: f64| left + pw * ms / max_ms;
    let y = |e: f64| top + ph * (1.0 - (e.max(floor).log10() - lmin) / (lmax - lmin));
    let colour = |g: &str| match g {
        "engine" => "#1f77b4",
        "cutoff" => "#d62728",
        "sampling" => "#9467bd",
        _ => "#2ca02c",
    };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{left}\" y=\"22\" font-size=\"14\">{}</text>\n\
         <line x1=\"{left}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{left}\" y1=\"{top}\" x2=\"{left}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">render time (ms)</text>\n\
         <text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">RMSE against baseline (log; bottom line: exact)</text>\n",
        escape(title),
        top + ph,
        left + pw,
        top + ph,
        top + ph,
        left + pw / 2.0,
        h - 20.0,
        top + ph / 2.0,
        top + ph / 2.0
    );
    for i in 0..=4 {
        let ms = max_ms * i as f64 / 4.0;
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{ms:.0}</text>\n",
            x(ms),
            top + ph + 16.0
        ));
    }
    let mut decade = lmin.ceil() as i32;
    while decade as f64 <= lmax {
        let yy = y(10f64.powi(decade));
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{decade}</text>\n<line x1=\"{left}\" y1=\"{yy:.1}\" x2=\"{:.1}\" y2=\"{yy:.1}\" stroke=\"#ddd\"/>\n",
            left - 6.0,
            yy + 4.0,
            left + pw
        ));
        decade += 1;
    }
    for r in &rows {
        let (px, py) = (x(r.render_ms), y(r.error.rmse));
        s.push_str(&format!(
            "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"4\" fill=\"{}\"/>\n<text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            colour(r.group),
            px + 6.0,
            py - 4.0,
            escape(&r.label)
        ));
    }
    s.push_str("</svg>\n");
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
