//! The command line as a user meets it: renders, statistics, and every kind of bad input.
//! Bad input must give a message naming the file and the line or key, a non-zero exit code
//! (1 for input and render errors, 2 for usage errors), no panic, and no output file.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::repo;

fn lancer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lancer"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// `lancer render SCENE -o OUT`, nothing else.
fn render_to(scene: &Path, out: &Path) -> Output {
    lancer(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

struct Dir(tempfile::TempDir);

impl Dir {
    fn new() -> Self {
        Dir(tempfile::tempdir().unwrap())
    }
    fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }
    /// Only the files the test wrote, plus any output: no temporary left behind.
    fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.0.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

const TRIANGLE_OBJ: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

fn scene_text(mesh: &str, render_extra: &str) -> String {
    format!(
        "[camera]\neye = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov = 60.0\n\n\
[render]\nwidth = 16\nheight = 12\n{render_extra}\n\n[[light]]\nposition = [0.0, 0.0, 3.0]\n\
color = [1.0, 1.0, 1.0]\n\n[[mesh]]\nfile = \"{mesh}\"\n"
    )
}

#[test]
fn renders_a_png_with_stats() {
    let d = Dir::new();
    let out = d.path("seed.png");
    let stats = d.path("stats.json");
    let o = lancer(&[
        "render",
        repo("scenes/seed-room.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
        "--max-depth",
        "3",
        "--threads",
        "2",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("48 triangles") && err.contains("Mrays/s"),
        "{err}"
    );
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for key in [
        "load_ms",
        "build_ms",
        "render_ms",
        "write_ms",
        "total_ms",
        "triangles",
        "width",
        "height",
        "max_depth",
        "spp",
        "engine",
        "threads",
        "rays",
        "background_pixels",
    ] {
        assert!(json.get(key).is_some(), "stats lack {key}: {json}");
    }
    assert_eq!(json["rays"]["primary"], 64 * 48);
    for kind in ["shadow", "reflection", "refraction"] {
        assert!(json["rays"][kind].as_u64().unwrap() > 0, "{kind}: {json}");
    }
    assert_eq!(
        (json["width"].as_u64(), json["max_depth"].as_u64()),
        (Some(64), Some(3))
    );
    assert_eq!(json["threads"], 2);
    assert_eq!(json["engine"], "packet");
    assert_eq!(json["background_pixels"], 0);
    assert_eq!(d.names(), vec!["seed.png", "stats.json"]);
}

#[test]
fn renders_exr_and_bare_obj() {
    let d = Dir::new();
    let obj = d.file("tri.obj", TRIANGLE_OBJ);
    let out = d.path("tri.exr");
    let o = lancer(&[
        "render",
        obj.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "20",
        "--height",
        "20",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = lancer::film::read_image(&out).unwrap();
    assert_eq!((img.width, img.height), (20, 20));
    // Framed on its bounds: the triangle fills the centre, the corners show the background.
    assert!(img.get(10, 10).max_element() > 0.05, "{}", img.get(10, 10));
    assert_eq!(img.get(0, 0), glam::Vec3::ZERO);
}

#[test]
fn help_explains_every_flag() {
    let o = lancer(&["render", "--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--output",
        "--width",
        "--height",
        "--max-depth",
        "--spp",
        "--threads",
        "--engine",
        "--stats",
        "--strict",
        "bare .obj",
    ] {
        assert!(text.contains(flag), "help lacks {flag}");
    }
    assert!(lancer(&["--help"]).status.success());
}

#[test]
fn non_finite_and_zero_area_triangles_are_skipped_and_counted() {
    let d = Dir::new();
    d.file(
        "mixed.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv nan 0 0\nv 0 inf 0\nv 2 2 0\nv 3 3 0\n\
f 1 2 3\nf 1 2 4\nf 5 2 3\nf 1 6 7\nf 3 3 2\n",
    );
    let scene = d.file("s.toml", &scene_text("mixed.obj", ""));
    let out = d.path("out.png");
    let o = render_to(&scene, &out);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("mixed.obj: skipped 2 triangle(s) with NaN or infinite"),
        "{err}"
    );
    assert!(
        err.contains("mixed.obj: skipped 2 zero-area triangle(s)"),
        "{err}"
    );
    assert!(err.contains("1 triangles"), "{err}");
}

#[test]
fn missing_mtl_or_material_warns_once_and_renders_grey() {
    let d = Dir::new();
    d.file(
        "a.obj",
        &format!("mtllib nowhere.mtl\nusemtl shiny\n{TRIANGLE_OBJ}"),
    );
    let scene = d.file("s.toml", &scene_text("a.obj", ""));
    let out = d.path("out.png");
    let o = render_to(&scene, &out);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("warning").count(), 1, "{err}");
    assert!(
        err.contains("nowhere.mtl") && err.contains("default grey"),
        "{err}"
    );
    std::fs::remove_file(&out).unwrap();

    d.file("m.mtl", "newmtl other\nKd 1 0 0\n");
    d.file(
        "b.obj",
        &format!("mtllib m.mtl\nusemtl shiny\n{TRIANGLE_OBJ}"),
    );
    let scene = d.file("s.toml", &scene_text("b.obj", ""));
    let o = render_to(&scene, &out);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("warning").count(), 1, "{err}");
    assert!(err.contains("material shiny is not defined"), "{err}");
}

#[test]
fn compare_reports_differences_and_rejects_size_mismatch() {
    let d = Dir::new();
    let scene = repo("scenes/materials.toml");
    let render = |out: &Path, width: &str, depth: &str| {
        let o = lancer(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            width,
            "--height",
            "36",
            "--max-depth",
            depth,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (a, b, c) = (d.path("a.png"), d.path("b.png"), d.path("c.exr"));
    render(&a, "64", "8");
    render(&b, "64", "0");
    render(&c, "32", "8");
    let same = lancer(&[
        "compare",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "--json",
    ]);
    assert!(same.status.success());
    let j: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert_eq!(j["pixels_over_0"], 0);
    assert_eq!(j["rmse"], 0.0);
    let diff = d.path("diff.png");
    let o = lancer(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--json",
        "--diff",
        diff.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Without reflections the mirror, Fresnel and glass cubes change.
    assert!(j["pixels_over_2"].as_u64().unwrap() > 50, "{j}");
    assert!(j["rmse"].as_f64().unwrap() > 0.0);
    assert_eq!(image::open(&diff).unwrap().width(), 64);
    let o = lancer(&["compare", a.to_str().unwrap(), c.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("sizes differ") && stderr(&o).contains("c.exr"),
        "{}",
        stderr(&o)
    );
    let o = lancer(&[
        "compare",
        a.to_str().unwrap(),
        d.path("none.png").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("none.png"));
}

#[test]
fn bench_reports_time_against_error() {
    let d = Dir::new();
    let plot = d.path("plot.svg");
    let o = lancer(&[
        "bench",
        repo("scenes/materials.toml").to_str().unwrap(),
        "--runs",
        "1",
        "--width",
        "64",
        "--height",
        "36",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    let find = |label: &str| {
        rows.iter()
            .find(|r| r["label"].as_str().unwrap().starts_with(label))
            .unwrap_or_else(|| panic!("no row {label}"))
    };
    // The reference against itself is exact; the packet engine is close to it.
    assert_eq!(find("reference")["error"]["rmse"], 0.0);
    assert!(find("packet")["error"]["percent_over_2"].as_f64().unwrap() < 1.0);
    // Depth 0 drops every reflection of the scene's mirror, Fresnel and glass cubes.
    assert!(
        find("max depth 0")["error"]["pixels_over_2"]
            .as_u64()
            .unwrap()
            > 10
    );
    assert!(find("max depth 0")["rays"].as_u64() < find("packet")["rays"].as_u64());
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("max depth 0") && svg.contains("min weight 1/256")
    );
}

#[test]
fn unusable_textures_warn() {
    let d = Dir::new();
    d.file(
        "t.mtl",
        "newmtl tex\nKd 1 1 1\nmap_Kd wood.png\nnewmtl lamp\nKd 1 1 1\nKe 5 5 5\n",
    );
    d.file(
        "t.obj",
        &format!("mtllib t.mtl\nusemtl tex\n{TRIANGLE_OBJ}usemtl lamp\nf 1 3 2\n"),
    );
    let scene = d.file("s.toml", &scene_text("t.obj", ""));
    let out = d.path("out.png");
    let o = render_to(&scene, &out);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("t.mtl: line 3: material tex: `map_Kd wood.png`: wood.png: cannot open"),
        "{err}"
    );
    // Emission (Ke) is supported: no warning for the lamp.
    assert!(!err.contains("material lamp"), "{err}");
}

#[test]
fn every_sampled_effect_renders_in_both_engines() {
    let d = Dir::new();
    d.file("tri.obj", TRIANGLE_OBJ);
    let with = |name: &str, render: &str, tail: &str| {
        d.file(name, &format!("{}{tail}", scene_text("tri.obj", render)))
    };
    // And a valid scene with every sampled effect renders, in both engines.
    let all = with(
        "all.toml",
        "spp = 4\ngi_samples = 2\ngi_depth = 2\nao_samples = 4\nlight_samples = 4",
        "\n[[area_light]]\ncorner = [-0.5, 2, 0.5]\nedge_a = [1, 0, 0]\nedge_b = [0, 0, -1]\npower = [3, 3, 3]\n\n[material.shiny]\nKs = [0.5, 0.5, 0.5]\nillum = 3\nglossy = true\nNs = 50\n",
    );
    for engine in ["packet", "reference"] {
        let out = d.path(&format!("all-{engine}.png"));
        let stats = d.path(&format!("all-{engine}.json"));
        let o = lancer(&[
            "render",
            all.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--engine",
            engine,
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        for key in ["diffuse", "occlusion", "shadow"] {
            assert!(
                json["rays"][key].as_u64().unwrap() > 0,
                "{engine}: {key}: {json}"
            );
        }
    }
}

#[test]
fn bench_reports_sample_count_against_error() {
    let o = lancer(&[
        "bench",
        repo("scenes/cornell-box-physical.toml").to_str().unwrap(),
        "--sampling",
        "light-samples",
        "--values",
        "1,4,16",
        "--converged",
        "256",
        "--runs",
        "1",
        "--width",
        "24",
        "--height",
        "24",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rmse: Vec<f64> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["error"]["rmse"].as_f64().unwrap())
        .collect();
    // More light samples, less error against the converged render.
    assert_eq!(rmse.len(), 3);
    assert!(
        rmse[0] > rmse[1] && rmse[1] > rmse[2] && rmse[2] > 0.0,
        "{rmse:?}"
    );
    assert_eq!(rows[0]["label"], "light_samples 1");
    assert_eq!(rows[0]["baseline"], "light_samples 256");
}

#[test]
fn triangles_beyond_the_coordinate_range_are_skipped_with_a_warning() {
    let d = Dir::new();
    d.file(
        "far.obj",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv -1e30 -1e30 -5\nv 1e30 -1e30 -5\nv 0 1e30 -5\nf 1 2 3\nf 4 5 6\n",
    );
    let scene = d.file("far.toml", &scene_text("far.obj", ""));
    let out = d.path("out.png");
    let o = render_to(&scene, &out);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("far.toml: skipped 1 triangle(s) of its meshes with a coordinate beyond"),
        "{err}"
    );
}

#[test]
fn a_crop_window_renders_its_size() {
    let d = Dir::new();
    d.file("tri.obj", TRIANGLE_OBJ);
    let ok = d.file("ok.toml", &scene_text("tri.obj", ""));
    let out = d.path("window.png");
    let o = lancer(&[
        "render",
        ok.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--crop",
        "4,2,8,6",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = lancer::film::read_image(&out).unwrap();
    assert_eq!((img.width, img.height), (8, 6));
}

#[test]
fn both_trace_orders_render_and_a_bad_one_is_refused() {
    let d = Dir::new();
    d.file("tri.obj", TRIANGLE_OBJ);
    let ok = d.file("ok.toml", &scene_text("tri.obj", ""));
    let render = |order: &str, name: &str| {
        let out = d.path(name);
        let o = lancer(&[
            "render",
            ok.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--order",
            order,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        lancer::film::read_image(&out).unwrap()
    };
    // One triangle, no glass: no pixel's sums can come in another order.
    let (level, depth) = (
        render("level", "level.png"),
        render("depth-first", "depth.png"),
    );
    assert!(level.pixels == depth.pixels);
    let o = lancer(&[
        "render",
        ok.to_str().unwrap(),
        "-o",
        "x.png",
        "--order",
        "sideways",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--order"), "{}", stderr(&o));
}

#[test]
fn a_bare_mesh_renders_smooth_from_a_view_given_by_flags() {
    let d = Dir::new();
    let mesh = repo("scenes/shapes/sphere.obj");
    let out = d.path("s.png");
    let o = lancer(&[
        "render",
        mesh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
        "--smooth",
        "80",
        "--eye",
        "0,-3,0.5",
        "--look-at",
        "0,0,0",
        "--vfov",
        "50",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.exists());
}

/// A render expected to fail: the scene (a file of the fixture directory, or a path), flags,
/// output file name, exit code and the fragments the message must hold.
struct Failure {
    scene: String,
    flags: &'static [&'static str],
    output: &'static str,
    code: i32,
    fragments: &'static [&'static str],
}

fn fails(
    scene: &str,
    flags: &'static [&'static str],
    code: i32,
    fragments: &'static [&'static str],
) -> Failure {
    Failure {
        scene: scene.to_string(),
        flags,
        output: "out.png",
        code,
        fragments,
    }
}

/// Every kind of bad input, one row each: exit code 1 for input and render errors, 2 for
/// usage errors, the message naming the file and the line or key (or the flag), no panic, and
/// no file written (no image, no temporary).
#[test]
fn bad_input_fails_cleanly() {
    let d = Dir::new();
    d.file("tri.obj", TRIANGLE_OBJ);
    let scene = |name: &str, render: &str, tail: &str| {
        d.file(name, &format!("{}{tail}", scene_text("tri.obj", render)));
    };
    scene("ok.toml", "", "");
    d.file("missing-mesh.toml", &scene_text("missing.obj", ""));
    // The unclosed array on line 2 is detected where the next key starts.
    d.file(
        "syntax.toml",
        "[camera]\neye = [0.0, 0.0, 3.0\nlook_at = 1\n",
    );
    scene("unknown.toml", "colour_depth = 8", "");
    scene("wrong.toml", "spp = \"many\"", "");
    d.file("nocam.toml", "[[mesh]]\nfile = \"tri.obj\"\n");
    scene("spp.toml", "spp = 0", "");
    scene("depth.toml", "max_depth = 65", "");
    scene("background.toml", "background = [1.0, -1.0, 0.0]", "");
    for (name, w, h) in [
        ("w0.toml", 0, 12),
        ("w16385.toml", 16385, 12),
        ("h0.toml", 16, 0),
    ] {
        let text = scene_text("tri.obj", "")
            .replace("width = 16", &format!("width = {w}"))
            .replace("height = 12", &format!("height = {h}"));
        d.file(name, &text);
    }
    for (name, obj) in [
        ("range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n"),
        ("neg", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n"),
        ("garbage", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n"),
        (
            "mixed",
            "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv nan 0 0\nv 0 inf 0\nv 2 2 0\nv 3 3 0\n\
f 1 2 3\nf 1 2 4\nf 5 2 3\nf 1 6 7\nf 3 3 2\n",
        ),
        (
            "nomtl",
            &format!("mtllib nowhere.mtl\nusemtl shiny\n{TRIANGLE_OBJ}"),
        ),
        (
            "textured",
            &format!("mtllib t.mtl\nusemtl tex\n{TRIANGLE_OBJ}"),
        ),
        (
            "far",
            "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv -1e30 -1e30 -5\nv 1e30 -1e30 -5\nv 0 1e30 -5\nf 1 2 3\nf 4 5 6\n",
        ),
    ] {
        d.file(&format!("{name}.obj"), obj);
        d.file(
            &format!("{name}.toml"),
            &scene_text(&format!("{name}.obj"), ""),
        );
    }
    d.file("t.mtl", "newmtl tex\nKd 1 1 1\nmap_Kd wood.png\n");
    d.file(
        "override.toml",
        &format!("{}material = \"nothing\"\n", scene_text("tri.obj", "")),
    );
    scene(
        "both.toml",
        "",
        "\n[[area_light]]\ncorner = [0, 1, 0]\nedge_a = [1, 0, 0]\nedge_b = [0, 0, 1]\nradiance = [1, 1, 1]\npower = [1, 1, 1]\n",
    );
    scene(
        "flat.toml",
        "",
        "\n[[area_light]]\ncorner = [0, 1, 0]\nedge_a = [1, 0, 0]\nedge_b = [2, 0, 0]\npower = [1, 1, 1]\n",
    );
    scene(
        "branch.toml",
        "max_depth = 8\ngi_samples = 64\ngi_depth = 5",
        "",
    );
    scene("ao.toml", "ao_samples = 4\nao_distance = -1.0", "");
    scene("rough.toml", "", "\n[material.grey]\nroughness = 1.5\n");
    // The scene's image is 16 x 12: a window reaching column 18 is outside it.
    scene("crop.toml", "crop = [10, 0, 8, 4]", "");
    let sphere = repo("scenes/shapes/sphere.obj")
        .to_str()
        .unwrap()
        .to_string();
    let bad_output = |output: &'static str, fragments: &'static [&'static str]| Failure {
        output,
        ..fails("ok.toml", &[], 1, fragments)
    };

    let table = [
        // Files that are not there.
        fails(
            "nope.toml",
            &[],
            1,
            &["nope.toml", "cannot read scene file"],
        ),
        fails(
            "missing-mesh.toml",
            &[],
            1,
            &["missing-mesh.toml", "mesh[0].file", "missing.obj"],
        ),
        fails("nope.obj", &[], 1, &["nope.obj", "does not exist"]),
        // TOML: line and column, or the key.
        fails(
            "syntax.toml",
            &[],
            1,
            &["syntax.toml", "line 3, column 1", "comma"],
        ),
        fails(
            "unknown.toml",
            &[],
            1,
            &["unknown.toml", "line 9", "colour_depth"],
        ),
        fails("wrong.toml", &[], 1, &["wrong.toml", "line 9", "spp"]),
        fails("nocam.toml", &[], 1, &["nocam.toml", "camera"]),
        fails(
            "override.toml",
            &[],
            1,
            &["override.toml", "mesh[0].material", "nothing"],
        ),
        // Settings out of range in the file name their key.
        fails("spp.toml", &[], 1, &["spp.toml", "[render] spp"]),
        fails("depth.toml", &[], 1, &["depth.toml", "[render] max_depth"]),
        fails(
            "background.toml",
            &[],
            1,
            &["background.toml", "[render] background"],
        ),
        fails("w0.toml", &[], 1, &["w0.toml", "[render] width"]),
        fails("w16385.toml", &[], 1, &["w16385.toml", "[render] width"]),
        fails("h0.toml", &[], 1, &["h0.toml", "[render] height"]),
        fails(
            "crop.toml",
            &[],
            1,
            &["crop.toml", "[render] crop", "inside the 16x12"],
        ),
        fails(
            "both.toml",
            &[],
            1,
            &["both.toml", "area_light[0].radiance", "exactly one"],
        ),
        fails(
            "flat.toml",
            &[],
            1,
            &["flat.toml", "area_light[0].edge_b", "non-zero area"],
        ),
        fails(
            "branch.toml",
            &[],
            1,
            &["branch.toml", "[render] gi_samples", "64^5 × 8^0"],
        ),
        fails(
            "ao.toml",
            &[],
            1,
            &["ao.toml", "[render] ao_distance", "positive"],
        ),
        fails(
            "rough.toml",
            &[],
            1,
            &["rough.toml", "[material.grey] roughness", "(0, 1]"],
        ),
        // Flags out of range are usage errors naming the flag.
        fails("ok.toml", &["--width", "0"], 2, &["--width"]),
        fails("ok.toml", &["--height", "16385"], 2, &["--height"]),
        fails("ok.toml", &["--spp", "0"], 2, &["--spp"]),
        fails("ok.toml", &["--max-depth", "65"], 2, &["--max-depth"]),
        fails("ok.toml", &["--engine", "gpu"], 2, &["--engine"]),
        fails("ok.toml", &["--bogus"], 2, &["--bogus"]),
        fails("ok.toml", &["--crop", "1,2,3"], 2, &["X,Y,W,H"]),
        fails(&sphere, &["--eye", "1,2"], 2, &["--eye", "X,Y,Z"]),
        // Flags in range whose value is still unusable are render errors naming the setting.
        fails(&sphere, &["--smooth", "200"], 1, &["smooth", "180"]),
        fails(&sphere, &["--smooth", "nan"], 1, &["smooth"]),
        fails(
            &sphere,
            &["--eye", "1,1,1", "--look-at", "1,1,1"],
            1,
            &["view", "same point"],
        ),
        fails(&sphere, &["--vfov", "0"], 1, &["view", "vfov"]),
        // OBJ errors name the line.
        fails(
            "range.toml",
            &[],
            1,
            &["range.obj", "line 5", "out of range"],
        ),
        fails("neg.toml", &[], 1, &["neg.obj", "line 4", "out of range"]),
        fails("garbage.toml", &[], 1, &["garbage.obj", "line 2"]),
        // Warnings are errors under --strict.
        fails("mixed.toml", &["--strict"], 1, &["--strict", "mixed.obj"]),
        fails("nomtl.toml", &["--strict"], 1, &["nowhere.mtl"]),
        fails("textured.toml", &["--strict"], 1, &["wood.png", "--strict"]),
        fails("far.toml", &["--strict"], 1, &["beyond"]),
        // Outputs that cannot be written fail before rendering.
        bad_output("out.jpg", &["unknown output extension .jpg"]),
        bad_output("out", &["(none)"]),
        bad_output(
            "no/such/dir/out.png",
            &["output directory", "does not exist"],
        ),
    ];
    for (row, case) in table.iter().enumerate() {
        let scene = d.path(&case.scene);
        let out = d.path(case.output);
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(case.flags);
        let before = d.names();
        let o = lancer(&args);
        let err = stderr(&o);
        assert_eq!(
            o.status.code(),
            Some(case.code),
            "row {row}: {args:?}: {err}"
        );
        for f in case.fragments {
            assert!(
                err.contains(f),
                "row {row}: {args:?}: message lacks {f:?}: {err}"
            );
        }
        assert!(!err.contains("panicked"), "row {row}: {err}");
        assert_eq!(d.names(), before, "row {row}: files changed on failure");
    }
}
