//! The `lancer` command line: parses flags, calls the library, reports. All rendering logic
//! lives in the library crate.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lancer::accel::{AccelOptions, BuildQuality};
use lancer::render::wavefront::{PacketOptions, PacketWidth};
use lancer::{Engine, Error, Scene, film, render_owned};
use serde::Serialize;

#[derive(Parser)]
#[command(
    name = "lancer",
    version,
    about = "lancer: a Whitted ray tracer for triangle scenes (Phong, hard shadows, mirrors, Fresnel glass)",
    long_about = "lancer renders triangle scenes described by a TOML scene file (see README.md, \
\"Scene files\") or a bare Wavefront OBJ.\n\nExit codes: 0 success, 1 render or input error, 2 usage error."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG (8-bit sRGB) or EXR (linear float) image.
    #[command(
        long_about = "Render a scene to a PNG (8-bit sRGB) or EXR (linear float) image.\n\n\
SCENE is a TOML scene file, or a bare .obj or .ply mesh: then the camera frames the mesh's bounding box in a \
three-quarter view from the front (+z), right (+x) and above (+y), 40 degree vertical field of view \
(--eye, --look-at and --vfov change it), one white point light (0.9) sits \
at the eye, ambient is 0.1, the background black, and the image 640x480 at max depth 5, unless \
flags say otherwise. Settings given as flags override the scene file's [render] table."
    )]
    Render(RenderArgs),
    /// Compare two images (PNG or EXR, same size): RMSE and PSNR on linear values, largest and
    /// mean absolute error, and how many pixels differ by more than 0, 1 and 2 8-bit levels.
    Compare(CompareArgs),
    /// Run time against error for one scene: the packet engine against the reference, the
    /// child-weight cut-offs against the exact render, and lower maximum depths against the
    /// scene's own; a Markdown table on stdout and, with --plot, an SVG of time against RMSE.
    Bench(BenchArgs),
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Scene file (.toml) or bare mesh (.obj), rendered at its own settings unless overridden.
    scene: PathBuf,
    /// Renders per packet-engine variant (the median time is reported); the reference runs once.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    runs: u32,
    /// Image width in pixels (1 to 16384).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: Option<u32>,
    /// Image height in pixels (1 to 16384).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: Option<u32>,
    /// Write an SVG plot of render time against RMSE.
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// Print the rows as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Instead of the engine, cut-off and depth rows: this sample count at each of
    /// `--values`, against a render with `--converged` samples.
    #[arg(long, value_enum, value_name = "COUNT")]
    sampling: Option<lancer::accuracy::SampleCount>,
    /// Sample counts for `--sampling` (1 to 4096 each; default 1,4,16,64,256).
    #[arg(long, value_delimiter = ',', requires = "sampling",
          value_parser = clap::value_parser!(u32).range(1..=4096))]
    values: Option<Vec<u32>>,
    /// Sample count of the converged render for `--sampling` (1 to 65536; default 1024).
    #[arg(long, requires = "sampling", value_parser = clap::value_parser!(u32).range(1..=65536))]
    converged: Option<u32>,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// First image (PNG is decoded from sRGB to linear; EXR is linear).
    a: PathBuf,
    /// Second image, of the same size.
    b: PathBuf,
    /// Write a false-colour picture of the 8-bit difference (black equal, dark blue 1 level,
    /// cyan 2, yellow 3 to 15, red 16 or more).
    #[arg(long, value_name = "OUT.png")]
    diff: Option<PathBuf>,
    /// Print the figures as JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (.toml) or bare mesh (.obj).
    scene: PathBuf,
    /// Output image: .png (8-bit sRGB) or .exr (linear float). Written to a temporary file in
    /// the same directory, then renamed.
    #[arg(short, long)]
    output: PathBuf,
    /// Image width in pixels (1 to 16384).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: Option<u32>,
    /// Image height in pixels (1 to 16384).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: Option<u32>,
    /// Maximum recursion depth (0 to 64): the primary ray is level 0, reflected and refracted
    /// rays are spawned while level < max depth.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=64))]
    max_depth: Option<u32>,
    /// Samples per pixel (1 to 65536); 1 is the pixel centre.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    spp: Option<u32>,
    /// Seed of the sampling random numbers (spp > 1): the same seed gives the same image on any
    /// number of threads.
    #[arg(long)]
    seed: Option<u64>,
    /// Render only the window X,Y,W,H of the image (columns X..X+W, rows Y..Y+H); the output
    /// is W x H and every pixel equals the full render's.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_crop)]
    crop: Option<lancer::scene::Crop>,
    /// Worker threads; 0 means one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Rendering engine: `packet` (SIMD packets, f32) or `reference` (scalar f64 oracle).
    #[arg(long, value_enum, default_value_t = Engine::Packet)]
    engine: Engine,
    /// Packet engine: rays per packet (SIMD lanes); the default is 16 on CPUs with AVX-512,
    /// else 8.
    #[arg(long, value_enum, default_value_t = PacketWidth::default())]
    lanes: PacketWidth,
    /// Packet engine: BVH builder: lancer's binned SAH (default), or an obvhs PLOC preset.
    #[arg(long, value_enum, default_value_t = BuildQuality::default())]
    bvh_quality: BuildQuality,
    /// Packet engine: tile side in pixels (1 to 1024).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1024))]
    tile: u32,
    /// Packet engine: drop reflected/refracted rays whose weight is below W (0 to 1). The
    /// default 0 drops nothing that could change the image; W > 0 trades accuracy for speed
    /// (see PERF.md for the measured error).
    #[arg(long, default_value_t = 0.0, value_name = "W", value_parser = parse_weight)]
    min_weight: f32,
    /// Packet engine: keep glossy and inter-reflection batches, and the mirror and glass
    /// batches of scenes over 65 536 triangles, in spawn order instead of regrouping them by
    /// direction octant (for measurements; the image is the same).
    #[arg(long)]
    no_regroup: bool,
    /// Write the run's figures (times, rays by kind, ...) to this JSON file.
    #[arg(long, value_name = "FILE.json")]
    stats: Option<PathBuf>,
    /// Treat every warning (missing MTL or material, skipped triangles, ...) as an error.
    #[arg(long)]
    strict: bool,
    /// Smooth every mesh's shading normals at ANGLE degrees (0 to 180; 0 is flat): faces
    /// meeting at more than ANGLE keep a sharp crease. Replaces the files' normals and the
    /// scene file's `smooth` keys.
    #[arg(long, value_name = "ANGLE")]
    smooth: Option<f64>,
    /// Camera position X,Y,Z (the scene's coordinates); a light at the old eye (a bare mesh's
    /// headlight) moves with it.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    eye: Option<glam::DVec3>,
    /// The point the camera looks at, X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    look_at: Option<glam::DVec3>,
    /// Vertical field of view in degrees (between 0 and 180).
    #[arg(long, value_name = "DEG")]
    vfov: Option<f64>,
}

#[derive(Serialize)]
struct Stats {
    scene: String,
    engine: &'static str,
    threads: usize,
    width: u32,
    height: u32,
    max_depth: u32,
    spp: u32,
    /// The window rendered, [x, y, width, height], when not the whole image.
    #[serde(skip_serializing_if = "Option::is_none")]
    crop: Option<[u32; 4]>,
    triangles: usize,
    load_ms: f64,
    build_ms: f64,
    render_ms: f64,
    write_ms: f64,
    total_ms: f64,
    rays: lancer::RayCounts,
    /// Packet width of the packet engine.
    lanes: Option<usize>,
    rays_total: u64,
    mrays_per_s: f64,
    accel_bytes: usize,
    /// Peak resident memory of the process once the scene was loaded, and at the end (Linux).
    peak_rss_load_bytes: Option<u64>,
    peak_rss_bytes: Option<u64>,
    /// Packet engine: the most rays one thread held in its level batches at once.
    peak_level_rays: usize,
    background_pixels: u64,
    simd: Vec<&'static str>,
    /// Builds with the `lane-stats` feature: per level, the fraction of packet lanes that
    /// entered the nodes visited, and the lane-visits counted.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    lane_utilisation: Vec<LevelUtilisation>,
}

#[derive(Serialize)]
struct LevelUtilisation {
    level: u32,
    utilisation: f64,
    lane_visits: u64,
}

fn main() -> ExitCode {
    lancer::release_freed_memory();
    // SIGINT or SIGTERM: remove the temporary file being written, exit 130 (interrupted).
    let _ = ctrlc::set_handler(|| {
        lancer::film::cleanup::remove_all();
        std::process::exit(130);
    });
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => run_render(args),
        Command::Compare(args) => run_compare(args),
        Command::Bench(args) => run_bench(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lancer: error: {e}");
            ExitCode::from(1)
        }
    }
}

/// Writes `text` to standard output. A reader that has gone away (`lancer compare A B | head`)
/// ends the program quietly with success, as ripgrep does, instead of a panic.
fn print_out(text: &str) -> Result<(), Error> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(Error::output(
            Path::new("<standard output>"),
            format!("cannot write: {e}"),
        )),
    }
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn run_render(args: RenderArgs) -> Result<(), Error> {
    let start = Instant::now();
    film::check_output_path(&args.output)?;
    if let Some(stats) = &args.stats {
        check_report_path(stats, "json", &[&args.scene, &args.output])?;
    }
    if !lancer::has_tuned_simd() {
        eprintln!(
            "lancer: warning: built without AVX2/FMA ({:?}); a RUSTFLAGS variable may have replaced .cargo/config.toml",
            lancer::simd_features()
        );
    }

    let load = lancer::scene::LoadOptions {
        smooth: args.smooth,
    };
    let mut scene = Scene::load_with(&args.scene, &load)?;
    for w in &scene.warnings {
        if args.strict {
            return Err(Error::Strict(w.clone()));
        }
        eprintln!("lancer: warning: {w}");
    }
    let s = &mut scene.settings;
    s.width = args.width.unwrap_or(s.width);
    s.height = args.height.unwrap_or(s.height);
    s.max_depth = args.max_depth.unwrap_or(s.max_depth);
    s.spp = args.spp.unwrap_or(s.spp);
    s.seed = args.seed.unwrap_or(s.seed);
    if args.crop.is_some() {
        s.crop = args.crop;
    }
    // Once the image size is known: a bare mesh's view is framed for it.
    scene.set_view(args.eye, args.look_at, args.vfov)?;
    let settings = scene.settings;
    let load_ms = ms(start);
    let peak_rss_load_bytes = lancer::peak_rss_bytes();

    let options = PacketOptions {
        tile: args.tile,
        width: args.lanes,
        min_weight: args.min_weight,
        regroup: !args.no_regroup,
        accel: AccelOptions {
            quality: args.bvh_quality,
            ..AccelOptions::default()
        },
        ..PacketOptions::default()
    };
    // Before any thread starts: a render that cannot fit is refused with the figures.
    let planned_threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    lancer::render::memory::check(
        &scene,
        &options,
        planned_threads,
        args.engine == Engine::Packet,
    )?;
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
    let output = pool.install(|| render_owned(scene, args.engine, options, &|n| bar.inc(n)))?;
    bar.finish_and_clear();

    let write_start = Instant::now();
    film::write_image(&output.image, &args.output)?;
    let write_ms = ms(write_start);
    let total_ms = ms(start);

    let rays_total = output.rays.total();
    let stats = Stats {
        scene: args.scene.display().to_string(),
        engine: args.engine.name(),
        threads,
        width: settings.width,
        height: settings.height,
        max_depth: settings.max_depth,
        spp: settings.spp,
        crop: settings.crop.map(|c| [c.x, c.y, c.width, c.height]),
        triangles,
        load_ms,
        build_ms: output.build_ms,
        render_ms: output.render_ms,
        write_ms,
        total_ms,
        rays: output.rays,
        lanes: (args.engine == Engine::Packet).then_some(args.lanes.lanes()),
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
    let r = &stats.rays;
    eprintln!(
        "lancer: {} triangles, {}x{} depth {} spp {}, {} engine, {} threads | load {:.1} ms, build {:.1} ms, render {:.1} ms, write {:.1} ms, total {:.1} ms | rays {} primary, {} shadow, {} reflection, {} refraction{} | {:.2} Mrays/s | {} background pixels -> {}",
        stats.triangles,
        stats.width,
        stats.height,
        stats.max_depth,
        stats.spp,
        stats.engine,
        threads,
        load_ms,
        stats.build_ms,
        stats.render_ms,
        write_ms,
        total_ms,
        r.primary,
        r.shadow,
        r.reflection,
        r.refraction,
        [
            (r.glossy, "glossy"),
            (r.diffuse, "diffuse"),
            (r.occlusion, "occlusion")
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, k)| format!(", {n} {k}"))
        .collect::<String>(),
        stats.mrays_per_s,
        stats.background_pixels,
        args.output.display()
    );
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats).expect("stats serialise");
        write_atomically(path, json.as_bytes())?;
    }
    Ok(())
}

fn run_bench(args: BenchArgs) -> Result<(), Error> {
    if let Some(plot) = &args.plot {
        check_report_path(plot, "svg", &[&args.scene])?;
    }
    let mut scene = Scene::load(&args.scene)?;
    scene.settings.width = args.width.unwrap_or(scene.settings.width);
    scene.settings.height = args.height.unwrap_or(scene.settings.height);
    scene.set_view(None, None, None)?;
    let rows = match args.sampling {
        None => lancer::accuracy::run_time_vs_error(&scene, args.runs as usize)?,
        Some(count) => {
            let values = args.values.clone().unwrap_or(vec![1, 4, 16, 64, 256]);
            let converged = args.converged.unwrap_or(1024);
            for n in values.iter().chain([&converged]) {
                let mut s = scene.settings;
                count.set(&mut s, *n);
                s.validate().map_err(|(key, message)| {
                    Error::setting(format!("--sampling {key}"), message)
                })?;
            }
            lancer::accuracy::sampling_rows(&scene, count, &values, converged, args.runs as usize)?
        }
    };
    if args.json {
        print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&rows).expect("rows serialise")
        ))?;
    } else {
        print_out(&lancer::accuracy::markdown_table(&rows))?;
    }
    if let Some(plot) = &args.plot {
        let title = format!(
            "{}: {}x{}, max depth {}",
            args.scene.display(),
            scene.settings.width,
            scene.settings.height,
            scene.settings.max_depth
        );
        write_atomically(plot, lancer::accuracy::svg_plot(&rows, &title).as_bytes())?;
    }
    Ok(())
}

fn run_compare(args: CompareArgs) -> Result<(), Error> {
    if let Some(diff) = &args.diff {
        film::check_output_path(diff)?;
        if same_file(diff, &args.a) || same_file(diff, &args.b) {
            return Err(Error::output(
                diff,
                "is one of the images compared: choose another --diff path",
            ));
        }
    }
    let a = film::read_image(&args.a)?;
    let b = film::read_image(&args.b)?;
    let c = film::compare::compare(&a, &b).map_err(|e| match e {
        Error::Setting { message, .. } => Error::input(
            &args.b,
            None,
            format!("cannot compare with {}: {message}", args.a.display()),
        ),
        other => other,
    })?;
    if let Some(diff) = &args.diff {
        film::write_image(&film::compare::difference_image(&a, &b)?, diff)?;
    }
    if args.json {
        print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&c).expect("figures serialise")
        ))?;
    } else {
        print_out(&format!(
            "{}x{}: RMSE {:.3e}, PSNR {:.2} dB, max abs {:.3e}, mean abs {:.3e}; pixels differing by > 0 levels: {} ({:.4} %), > 1: {} ({:.4} %), > 2: {} ({:.4} %); largest difference {} levels\n",
            c.width,
            c.height,
            c.rmse,
            c.psnr_db,
            c.max_abs,
            c.mean_abs,
            c.pixels_over_0,
            c.percent_over_0,
            c.pixels_over_1,
            c.percent_over_1,
            c.pixels_over_2,
            c.percent_over_2,
            c.max_levels
        ))?;
    }
    Ok(())
}

fn parse_crop(s: &str) -> Result<lancer::scene::Crop, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected X,Y,W,H (four whole numbers): {e}"))?;
    match v[..] {
        [x, y, width, height] => Ok(lancer::scene::Crop {
            x,
            y,
            width,
            height,
        }),
        _ => Err(format!(
            "expected X,Y,W,H (four whole numbers), got {} values",
            v.len()
        )),
    }
}

fn parse_vec3(s: &str) -> Result<glam::DVec3, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected X,Y,Z (three numbers): {e}"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::DVec3::new(x, y, z)),
        [_, _, _] => Err("expected X,Y,Z (three finite numbers)".to_string()),
        _ => Err(format!(
            "expected X,Y,Z (three numbers), got {} values",
            v.len()
        )),
    }
}

fn parse_weight(s: &str) -> Result<f32, String> {
    let w: f32 = s.parse().map_err(|e| format!("{e}"))?;
    if (0.0..=1.0).contains(&w) {
        Ok(w)
    } else {
        Err(format!("must be between 0 and 1, got {w}"))
    }
}

/// A report (`--stats`, `--plot`) must have the extension `ext`, an existing directory, and
/// must not be one of `inputs` (or the image): a report never overwrites what it reports on.
fn check_report_path(path: &Path, ext: &str, inputs: &[&Path]) -> Result<(), Error> {
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
    {
        return Err(Error::output(
            path,
            format!("a report is written as .{ext}: give a path ending in .{ext}"),
        ));
    }
    if let Some(input) = inputs.iter().find(|i| same_file(path, i)) {
        return Err(Error::output(
            path,
            format!(
                "is also {}: a report never overwrites an input or the image",
                input.display()
            ),
        ));
    }
    // Not a directory, in a directory that exists and takes a new file: as for images.
    film::check_writable(path)
}

/// Whether two paths name the same file (after links), or the same path if neither exists.
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Writes a report checked by [`check_report_path`] before the work began.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    film::write_atomically(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::output(path, format!("cannot write: {e}")))
    })
}
