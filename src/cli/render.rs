//! `lancer render`: load, apply the flags, render with a progress bar, write the image
//! atomically, print the summary line and write `--stats`.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lancer::render::RenderOptions;
use lancer::{Error, Scene, film, render_owned};
use serde::Serialize;

use super::args::RenderArgs;
use super::{check_report_path, ms, write_atomically};

#[derive(Serialize)]
pub(super) struct Stats {
    pub(super) scene: String,
    pub(super) engine: &'static str,
    pub(super) threads: usize,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) max_depth: u32,
    pub(super) spp: u32,
    /// The window rendered, [x, y, width, height], when not the whole image.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) crop: Option<[u32; 4]>,
    /// `--part I/N` and `--samples A..B`, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) part: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) samples: Option<String>,
    pub(super) triangles: usize,
    pub(super) load_ms: f64,
    pub(super) build_ms: f64,
    pub(super) render_ms: f64,
    pub(super) write_ms: f64,
    pub(super) total_ms: f64,
    pub(super) rays: lancer::RayCounts,
    /// Packet width of the packet engine.
    pub(super) lanes: Option<usize>,
    pub(super) rays_total: u64,
    pub(super) mrays_per_s: f64,
    pub(super) accel_bytes: usize,
    /// Peak resident memory of the process once the scene was loaded, and at the end (Linux).
    pub(super) peak_rss_load_bytes: Option<u64>,
    pub(super) peak_rss_bytes: Option<u64>,
    /// Packet engine: the most rays one thread held in its level batches at once.
    pub(super) peak_level_rays: usize,
    pub(super) background_pixels: u64,
    pub(super) simd: Vec<&'static str>,
    /// Builds with the `lane-stats` feature: per level, the fraction of packet lanes that
    /// entered the nodes visited, and the lane-visits counted.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(super) lane_utilisation: Vec<LevelUtilisation>,
}

#[derive(Serialize)]
pub(super) struct LevelUtilisation {
    level: u32,
    utilisation: f64,
    lane_visits: u64,
}

pub fn run(args: RenderArgs) -> Result<(), Error> {
    let start = Instant::now();
    let format = film::check_output_path(&args.output)?;
    let is_part = args.part.is_some() || args.samples.is_some();
    if is_part && format != film::OutputFormat::Exr {
        return Err(Error::output(
            &args.output,
            "a part (--part, --samples) is written as .exr, with the header lancer merge reads",
        ));
    }
    if let Some(stats) = &args.stats {
        check_report_path(stats, "json", &[&args.scene, &args.output])?;
    }
    if !lancer::has_tuned_simd() {
        eprintln!(
            "lancer: warning: built without AVX2/FMA ({:?}); a RUSTFLAGS variable may have replaced .cargo/config.toml",
            lancer::simd_features()
        );
    }

    let mut scene = Scene::load_with(&args.scene, &args.settings.load_options())?;
    for w in &scene.warnings {
        if args.strict {
            return Err(Error::Strict(w.clone()));
        }
        eprintln!("lancer: warning: {w}");
    }
    scene.apply(&args.settings.to_override())?;
    let settings = scene.settings;
    let engine = args.packet.engine(args.engine, scene.triangles.len());
    let load_ms = ms(start);
    let peak_rss_load_bytes = lancer::peak_rss_bytes();

    let options = RenderOptions {
        part: args.part,
        samples: args.samples,
        // A PNG holds the sRGB bytes, which the render then encodes band by band.
        srgb8: format == film::OutputFormat::Png,
        ..RenderOptions::default()
    };
    // Before the scene is given up: what the part file's header says.
    let part_header =
        is_part.then(|| lancer::render::merge::part_header(&scene, &engine, &options));
    // Before any thread starts: a render that cannot fit is refused with the figures.
    let planned_threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    lancer::render::memory::check(&scene, &engine, &options, planned_threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Error::setting("--threads", e.to_string()))?;
    let threads = pool.current_num_threads();
    let bar = ProgressBar::with_draw_target(
        Some(settings.window().width as u64 * settings.window().height as u64),
        ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent}% {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let triangles = scene.triangles.len();
    // The scene is given up: the packet engine frees its triangle list as it builds its own.
    let output = pool.install(|| render_owned(scene, engine, options, &|n| bar.inc(n)))?;
    bar.finish_and_clear();

    let write_start = Instant::now();
    match &part_header {
        Some(header) => lancer::render::merge::write_part(&output.image, header, &args.output)?,
        None => film::write_image_encoded(&output.image, output.srgb8.as_deref(), &args.output)?,
    }
    let write_ms = ms(write_start);
    let total_ms = ms(start);

    let rays_total = output.rays.total();
    let stats = Stats {
        scene: args.scene.display().to_string(),
        engine: engine.name(),
        threads,
        width: settings.width,
        height: settings.height,
        max_depth: settings.max_depth,
        spp: settings.spp,
        crop: settings.crop.map(|c| [c.x, c.y, c.width, c.height]),
        part: args.part.map(|p| format!("{}/{}", p.index, p.count)),
        samples: args.samples.map(|r| format!("{}..{}", r.start, r.end)),
        triangles,
        load_ms,
        build_ms: output.build_ms,
        render_ms: output.render_ms,
        write_ms,
        total_ms,
        rays: output.rays,
        lanes: engine.packet_options().map(|p| p.lanes.lanes()),
        rays_total,
        mrays_per_s: rays_total as f64 / (output.render_ms * 1e3).max(1e-9),
        accel_bytes: output.accel_bytes,
        peak_rss_load_bytes,
        peak_rss_bytes: lancer::peak_rss_bytes(),
        peak_level_rays: output.peak_level_rays,
        background_pixels: output.background_pixels,
        simd: lancer::simd_features(),
        lane_utilisation: lancer::accel::lane_stats::take()
            .into_iter()
            .map(|(level, utilisation, lane_visits)| LevelUtilisation {
                level,
                utilisation,
                lane_visits,
            })
            .collect(),
    };
    eprintln!("{}", super::report::render_line(&stats, &args.output));
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats).expect("stats serialise");
        write_atomically(path, json.as_bytes())?;
    }
    Ok(())
}
