//! The command line's flags: one struct per subcommand (clap derive), and the parsers of
//! flag values that clap does not know (`X,Y,W,H`, `X,Y,Z`, a weight in [0, 1]).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use lancer::Engine;
use lancer::accel::{AccelOptions, BuildQuality};
use lancer::accuracy::SampleCount;
use lancer::render::parts::{Part, SampleRange};
use lancer::render::wavefront::{PacketOptions, PacketWidth, TraceOrder};
use lancer::scene::{
    Crop, LoadOptions, MAX_DEPTH_LIMIT, MAX_IMAGE_SIDE, MAX_RAYS_PER_HIT, MAX_SPP, SettingsOverride,
};

#[derive(Parser)]
#[command(
    name = "lancer",
    version,
    about = "lancer: a Whitted ray tracer for triangle scenes (Phong, hard shadows, mirrors, Fresnel glass)",
    long_about = "lancer renders triangle scenes described by a TOML scene file (see README.md, \
\"Scene files\") or a bare Wavefront OBJ.\n\nExit codes: 0 success, 1 render or input error, 2 usage error."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
    /// Join part files (`render --part I/N`, `--samples A..B`) into the image one render would
    /// have written: bit-identical for parts of all samples. Refuses missing, duplicate or
    /// foreign parts, and truncated files, unless --allow-missing.
    Merge(MergeArgs),
    /// Run time against error for one scene: the packet engine against the reference, the
    /// child-weight cut-offs against the exact render, and lower maximum depths against the
    /// scene's own; a Markdown table on stdout and, with --plot, an SVG of time against RMSE.
    Bench(BenchArgs),
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scene file (.toml) or bare mesh (.obj, .ply), rendered at its own settings unless
    /// overridden.
    pub scene: PathBuf,
    /// Renders per packet-engine variant (the median time is reported); the reference runs once.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub runs: u32,
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// Write an SVG plot of render time against RMSE.
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<PathBuf>,
    /// Print the rows as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead of the engine, cut-off and depth rows: this sample count at each of
    /// `--values`, against a render with `--converged` samples.
    #[arg(long, value_enum, value_name = "COUNT")]
    pub sampling: Option<SampleCountArg>,
    #[arg(help = format!("Sample counts for `--sampling` (1 to {MAX_RAYS_PER_HIT} each; default 1,4,16,64,256)"))]
    #[arg(long, value_delimiter = ',', requires = "sampling",
          value_parser = clap::value_parser!(u32).range(1..=MAX_RAYS_PER_HIT as i64))]
    pub values: Option<Vec<u32>>,
    #[arg(help = format!("Sample count of the converged render for `--sampling` (1 to {MAX_SPP}; default 1024)"))]
    #[arg(long, requires = "sampling", value_parser = clap::value_parser!(u32).range(1..=MAX_SPP as i64))]
    pub converged: Option<u32>,
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Part files (.exr) written by `lancer render --part` or `--samples`.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output image: .png (8-bit sRGB) or .exr (linear float), written atomically.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Fill the tiles of missing parts with the background colour (and average the sample
    /// ranges present), saying which parts were missing.
    #[arg(long)]
    pub allow_missing: bool,
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// First image (PNG is decoded from sRGB to linear; EXR is linear).
    pub a: PathBuf,
    /// Second image, of the same size.
    pub b: PathBuf,
    /// Write a false-colour picture of the 8-bit difference (black equal, dark blue 1 level,
    /// cyan 2, yellow 3 to 15, red 16 or more).
    #[arg(long, value_name = "OUT.png")]
    pub diff: Option<PathBuf>,
    /// Print the figures as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (.toml) or bare mesh (.obj, .ply).
    pub scene: PathBuf,
    /// Output image: .png (8-bit sRGB) or .exr (linear float). Written to a temporary file in
    /// the same directory, then renamed.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// Worker threads; 0 means one per core.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Rendering engine: `packet` (SIMD packets, f32) or `reference` (scalar f64 oracle).
    #[arg(long, value_enum, default_value_t = EngineArg::Packet)]
    pub engine: EngineArg,
    #[command(flatten)]
    pub packet: PacketArgs,
    /// Render only part I of N (0-based): tiles of 16 pixels dealt out over the parts, every
    /// pixel as in the full render. The output must be .exr: a part file for `lancer merge`.
    #[arg(long, value_name = "I/N", value_parser = parse_part)]
    pub part: Option<Part>,
    /// Render only samples A..B (0 <= A < B <= spp) of each pixel, for `lancer merge` to
    /// average with the other ranges. The output must be .exr.
    #[arg(long, value_name = "A..B", value_parser = parse_samples)]
    pub samples: Option<SampleRange>,
    /// Write the run's figures (times, rays by kind, ...) to this JSON file.
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Treat every warning (missing MTL or material, skipped triangles, ...) as an error.
    #[arg(long)]
    pub strict: bool,
}

pub fn parse_part(s: &str) -> Result<Part, String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| "expected I/N (part I of N, 0-based)".to_string())?;
    let (index, count) = (
        i.trim().parse::<u32>().map_err(|e| format!("I: {e}"))?,
        n.trim().parse::<u32>().map_err(|e| format!("N: {e}"))?,
    );
    if count == 0 || index >= count {
        return Err(format!("part {index}/{count}: I must be 0 to N - 1"));
    }
    Ok(Part { index, count })
}

pub fn parse_samples(s: &str) -> Result<SampleRange, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| "expected A..B (samples A to B - 1)".to_string())?;
    let (start, end) = (
        a.trim().parse::<u32>().map_err(|e| format!("A: {e}"))?,
        b.trim().parse::<u32>().map_err(|e| format!("B: {e}"))?,
    );
    if start >= end {
        return Err(format!("{start}..{end} is empty: A must be below B"));
    }
    Ok(SampleRange { start, end })
}

/// The flags that change a loaded scene, shared by every subcommand that renders: they
/// become one [`SettingsOverride`] (and the load's [`LoadOptions`]).
#[derive(clap::Args)]
pub struct SettingsArgs {
    #[arg(help = format!("Image width in pixels (1 to {MAX_IMAGE_SIDE})"))]
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_IMAGE_SIDE as i64))]
    pub width: Option<u32>,
    #[arg(help = format!("Image height in pixels (1 to {MAX_IMAGE_SIDE})"))]
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_IMAGE_SIDE as i64))]
    pub height: Option<u32>,
    #[arg(help = format!("Maximum recursion depth (0 to {MAX_DEPTH_LIMIT}): the primary ray is level 0, reflected and refracted rays are spawned while level < max depth"))]
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=MAX_DEPTH_LIMIT as i64))]
    pub max_depth: Option<u32>,
    #[arg(help = format!("Samples per pixel (1 to {MAX_SPP}); 1 is the pixel centre"))]
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_SPP as i64))]
    pub spp: Option<u32>,
    /// Seed of the sampling random numbers (spp > 1): the same seed gives the same image on any
    /// number of threads.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Render only the window X,Y,W,H of the image (columns X..X+W, rows Y..Y+H); the output
    /// is W x H and every pixel equals the full render's.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_crop)]
    pub crop: Option<Crop>,
    /// Smooth every mesh's shading normals at ANGLE degrees (0 to 180; 0 is flat): faces
    /// meeting at more than ANGLE keep a sharp crease. Replaces the files' normals and the
    /// scene file's `smooth` keys.
    #[arg(long, value_name = "ANGLE")]
    pub smooth: Option<f64>,
    /// Camera position X,Y,Z (the scene's coordinates); a light at the old eye (a bare mesh's
    /// headlight) moves with it.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<glam::DVec3>,
    /// The point the camera looks at, X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub look_at: Option<glam::DVec3>,
    /// Vertical field of view in degrees (between 0 and 180).
    #[arg(long, value_name = "DEG")]
    pub vfov: Option<f64>,
}

impl SettingsArgs {
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions {
            smooth: self.smooth,
        }
    }

    pub fn to_override(&self) -> SettingsOverride {
        SettingsOverride {
            width: self.width,
            height: self.height,
            max_depth: self.max_depth,
            spp: self.spp,
            seed: self.seed,
            crop: self.crop,
            eye: self.eye,
            look_at: self.look_at,
            vfov: self.vfov,
        }
    }
}

/// The packet engine's flags.
#[derive(clap::Args)]
pub struct PacketArgs {
    /// Packet engine: rays per packet (SIMD lanes). The default depends on the build and the
    /// scene: 32 with AVX-512 for scenes of at most 524,288 triangles, else 16 with AVX2 or
    /// AVX-512, else 8.
    #[arg(long, value_enum)]
    pub lanes: Option<LanesArg>,
    /// Packet engine: BVH builder: lancer's binned SAH (default), or an obvhs PLOC preset.
    #[arg(long, value_enum, default_value_t = BuildQuality::default().into())]
    pub bvh_quality: BvhArg,
    /// Packet engine: tile side in pixels (1 to 1024). Default: 16 level by level, 64 depth
    /// first.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub tile: Option<u32>,
    /// Packet engine: drop reflected/refracted rays whose weight is below W (0 to 1). The
    /// default 0 drops nothing that could change the image; W > 0 trades accuracy for speed
    /// (see PERF.md for the measured error).
    #[arg(long, default_value_t = 0.0, value_name = "W", value_parser = parse_weight)]
    pub min_weight: f32,
    /// Packet engine: keep glossy and inter-reflection batches, and the mirror and glass
    /// batches of scenes over 65 536 triangles, in spawn order instead of regrouping them by
    /// direction octant (for measurements; the image is the same).
    #[arg(long)]
    pub no_regroup: bool,
    /// Packet engine: trace each tile's rays level by level as wavefronts (default), or
    /// depth-first packet by packet (flat Whitted scenes; others stay level by level): the
    /// same rays, the sums into glass pixels in another order; 0.60 of level order's time
    /// on the seed room (PERF.md, session 20).
    #[arg(long, value_enum, default_value_t = OrderArg::Level)]
    pub order: OrderArg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OrderArg {
    Level,
    DepthFirst,
}

impl From<OrderArg> for TraceOrder {
    fn from(o: OrderArg) -> TraceOrder {
        match o {
            OrderArg::Level => TraceOrder::Level,
            OrderArg::DepthFirst => TraceOrder::DepthFirst,
        }
    }
}

impl PacketArgs {
    /// The engine `choice` names, with these options when it is the packet engine, for a
    /// scene of `triangles` triangles (the default packet width depends on it).
    pub fn engine(&self, choice: EngineArg, triangles: usize) -> Engine {
        match choice {
            EngineArg::Packet => Engine::Packet(PacketOptions {
                tile: self.tile,
                lanes: self
                    .lanes
                    .map_or_else(|| PacketWidth::for_triangles(triangles), Into::into),
                min_weight: self.min_weight,
                regroup: !self.no_regroup,
                order: self.order.into(),
                accel: AccelOptions {
                    quality: self.bvh_quality.into(),
                    ..AccelOptions::default()
                },
            }),
            EngineArg::Reference => Engine::Reference,
        }
    }
}

pub fn parse_crop(s: &str) -> Result<Crop, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected X,Y,W,H (four whole numbers): {e}"))?;
    match v[..] {
        [x, y, width, height] => Ok(Crop::from([x, y, width, height])),
        _ => Err(format!(
            "expected X,Y,W,H (four whole numbers), got {} values",
            v.len()
        )),
    }
}

pub fn parse_vec3(s: &str) -> Result<glam::DVec3, String> {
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

pub fn parse_weight(s: &str) -> Result<f32, String> {
    let w: f32 = s.parse().map_err(|e| format!("{e}"))?;
    if (0.0..=1.0).contains(&w) {
        Ok(w)
    } else {
        Err(format!("must be between 0 and 1, got {w}"))
    }
}

/// The flag values of the library's choices: clap's `ValueEnum` lives here, the library's
/// enums know nothing of the command line. Each maps one to one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineArg {
    /// SoA triangles, BVH, SIMD ray packets traced in wavefronts per recursion level (f32).
    Packet,
    /// Scalar f64 Whitted ray tracer: one ray at a time, plain recursion; the oracle.
    Reference,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LanesArg {
    #[value(name = "4")]
    Four,
    #[value(name = "8")]
    Eight,
    #[value(name = "16")]
    Sixteen,
    #[value(name = "32")]
    ThirtyTwo,
}

impl From<LanesArg> for PacketWidth {
    fn from(l: LanesArg) -> PacketWidth {
        match l {
            LanesArg::Four => PacketWidth::Four,
            LanesArg::Eight => PacketWidth::Eight,
            LanesArg::Sixteen => PacketWidth::Sixteen,
            LanesArg::ThirtyTwo => PacketWidth::ThirtyTwo,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BvhArg {
    Sah,
    Fastest,
    VeryFast,
    Fast,
    Medium,
    Slow,
}

impl From<BvhArg> for BuildQuality {
    fn from(b: BvhArg) -> BuildQuality {
        match b {
            BvhArg::Sah => BuildQuality::Sah,
            BvhArg::Fastest => BuildQuality::Fastest,
            BvhArg::VeryFast => BuildQuality::VeryFast,
            BvhArg::Fast => BuildQuality::Fast,
            BvhArg::Medium => BuildQuality::Medium,
            BvhArg::Slow => BuildQuality::Slow,
        }
    }
}

impl From<BuildQuality> for BvhArg {
    fn from(b: BuildQuality) -> BvhArg {
        match b {
            BuildQuality::Sah => BvhArg::Sah,
            BuildQuality::Fastest => BvhArg::Fastest,
            BuildQuality::VeryFast => BvhArg::VeryFast,
            BuildQuality::Fast => BvhArg::Fast,
            BuildQuality::Medium => BvhArg::Medium,
            BuildQuality::Slow => BvhArg::Slow,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SampleCountArg {
    Spp,
    GlossySamples,
    GiSamples,
    LightSamples,
    AoSamples,
}

impl From<SampleCountArg> for SampleCount {
    fn from(c: SampleCountArg) -> SampleCount {
        match c {
            SampleCountArg::Spp => SampleCount::Spp,
            SampleCountArg::GlossySamples => SampleCount::GlossySamples,
            SampleCountArg::GiSamples => SampleCount::GiSamples,
            SampleCountArg::LightSamples => SampleCount::LightSamples,
            SampleCountArg::AoSamples => SampleCount::AoSamples,
        }
    }
}
