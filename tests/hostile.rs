//! Hostile but realistic input (the hostile-input issue's table): each case must end quickly
//! with the stated exit code and message, no panic, and no file touched but the output.
//! Rows are numbered as in the issue.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn lancer() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lancer"))
}

fn run(args: &[&str]) -> Output {
    lancer().args(args).output().expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const TRIANGLE_OBJ: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

/// A temporary directory holding `tri.obj`, one triangle.
fn triangle_dir() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tri.obj"), TRIANGLE_OBJ).unwrap();
    d
}

fn scene_text(mesh: &str) -> String {
    format!(
        "[camera]\neye = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov = 60.0\n\n\
[render]\nwidth = 8\nheight = 6\n\n[[light]]\nposition = [0.0, 0.0, 3.0]\n\
color = [1.0, 1.0, 1.0]\n\n[[mesh]]\nfile = \"{mesh}\"\n"
    )
}

struct Case {
    row: u32,
    args: Vec<String>,
    code: i32,
    fragments: Vec<&'static str>,
}

/// Every case: the exit code, each fragment in stderr, no panic, and the directory left with
/// exactly the files it had (no output, no temporary).
fn check(dir: &Path, cases: &[Case]) {
    for c in cases {
        let before = names(dir);
        let args: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let o = run(&args);
        let err = stderr(&o);
        assert_eq!(
            o.status.code(),
            Some(c.code),
            "row {}: {args:?}: {err}",
            c.row
        );
        assert!(!err.contains("panicked"), "row {}: {err}", c.row);
        for f in &c.fragments {
            assert!(err.contains(f), "row {}: `{f}` not in: {err}", c.row);
        }
        assert_eq!(names(dir), before, "row {}: files changed", c.row);
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn case(row: u32, args: &[&str], code: i32, fragments: &[&'static str]) -> Case {
    Case {
        row,
        args: args.iter().map(|a| a.to_string()).collect(),
        code,
        fragments: fragments.to_vec(),
    }
}

#[test]
fn inputs_that_are_not_regular_files_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let out = s(&dir.join("out.png"));
    std::fs::write(
        dir.join("zero.obj"),
        "mtllib /dev/zero\n".to_string() + TRIANGLE_OBJ,
    )
    .unwrap();
    std::fs::create_dir(dir.join("adir.obj")).unwrap();
    std::fs::write(dir.join("dir-mesh.toml"), scene_text("adir.obj")).unwrap();
    let fifo = dir.join("fifo.toml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    std::fs::write(
        dir.join("fifo-mtl.obj"),
        "mtllib fifo.toml\n".to_string() + TRIANGLE_OBJ,
    )
    .unwrap();
    std::os::unix::fs::symlink("loop-b.obj", dir.join("loop-a.obj")).unwrap();
    std::os::unix::fs::symlink("loop-a.obj", dir.join("loop-b.obj")).unwrap();
    let started = Instant::now();
    check(
        dir,
        &[
            case(
                1,
                &["render", "/dev/zero", "-o", &out],
                1,
                &["/dev/zero", "not a regular file"],
            ),
            case(
                1,
                &["render", "/dev/urandom", "-o", &out],
                1,
                &["not a regular file"],
            ),
            case(
                1,
                &["render", &s(&dir.join("zero.obj")), "-o", &out],
                1,
                &["/dev/zero", "not a regular file"],
            ),
            case(
                16,
                &["render", &s(&fifo), "-o", &out],
                1,
                &["fifo.toml", "not a regular file"],
            ),
            case(
                16,
                &["render", &s(&dir.join("fifo-mtl.obj")), "-o", &out],
                1,
                &["fifo.toml", "not a regular file"],
            ),
            case(
                14,
                &["render", &s(&dir.join("dir-mesh.toml")), "-o", &out],
                1,
                &["adir.obj", "a directory"],
            ),
            case(
                14,
                &["render", &s(&dir.join("loop-a.obj")), "-o", &out],
                1,
                &["loop-a.obj", "symbolic links"],
            ),
        ],
    );
    // Not a bound on time, a check that nothing blocked or read without end (each case takes
    // milliseconds; a FIFO with no writer would block forever).
    assert!(started.elapsed() < Duration::from_secs(60));
}

#[test]
fn faces_lines_and_values_are_checked() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let out = s(&dir.join("out.png"));
    std::fs::write(dir.join("two.obj"), "v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap();
    std::fs::write(dir.join("one.obj"), "v 0 0 0\nf 1\n").unwrap();
    // A long line with terminal control bytes: the message quotes a short, escaped part.
    let long = format!("v 0 0 \x1b]0;pwned\x07{}\n", "9".repeat(1 << 20));
    std::fs::write(dir.join("long.obj"), long).unwrap();
    std::fs::write(dir.join("bad.mtl"), "newmtl a\nKd nan 0 0\nNi -1.5\n").unwrap();
    std::fs::write(
        dir.join("bad-mtl.obj"),
        "mtllib bad.mtl\nusemtl a\n".to_string() + TRIANGLE_OBJ,
    )
    .unwrap();
    std::fs::write(dir.join("flat.obj"), "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(dir.join("flat.toml"), scene_text("flat.obj")).unwrap();
    check(
        dir,
        &[
            case(
                15,
                &["render", &s(&dir.join("two.obj")), "-o", &out],
                1,
                &["two.obj", "line 3", "fewer than 3"],
            ),
            case(
                15,
                &["render", &s(&dir.join("one.obj")), "-o", &out],
                1,
                &["line 2", "fewer than 3"],
            ),
            case(
                9,
                &[
                    "render",
                    &s(&dir.join("bad-mtl.obj")),
                    "-o",
                    &out,
                    "--strict",
                ],
                1,
                &["bad.mtl", "line 2", "Kd nan"],
            ),
            case(
                19,
                &["render", &s(&dir.join("flat.toml")), "-o", &out],
                1,
                &["flat.toml", "no usable triangles"],
            ),
        ],
    );
    let o = run(&["render", &s(&dir.join("long.obj")), "-o", &out]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("line 1"), "{err}");
    assert!(
        err.len() < 1000,
        "row 11: the message is {} bytes",
        err.len()
    );
    assert!(
        !err.contains('\x1b') && !err.contains('\x07'),
        "row 11: {err:?}"
    );
    // Row 9 without --strict: warnings naming the lines, and an image with finite pixels.
    let exr = s(&dir.join("ok.exr"));
    let o = run(&["render", &s(&dir.join("bad-mtl.obj")), "-o", &exr]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("line 2") && err.contains("line 3"), "{err}");
    let img = lancer::film::read_image(Path::new(&exr)).unwrap();
    assert!(
        img.pixels
            .iter()
            .all(|p| p.is_finite() && p.min_element() >= 0.0)
    );
}

#[test]
fn reports_never_overwrite_inputs_or_the_image() {
    let d = triangle_dir();
    let dir = d.path();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text("tri.obj")).unwrap();
    let (sc, out) = (s(&scene), s(&dir.join("out.png")));
    std::fs::create_dir(dir.join("sub")).unwrap();
    check(
        dir,
        &[
            case(
                7,
                &["render", &sc, "-o", &out, "--stats", &out],
                1,
                &["out.png", ".json"],
            ),
            case(
                7,
                &[
                    "render",
                    &sc,
                    "-o",
                    &out,
                    "--stats",
                    &s(&dir.join("tri.obj")),
                ],
                1,
                &["tri.obj", ".json"],
            ),
            case(
                7,
                &["bench", &sc, "--plot", &sc, "--runs", "1"],
                1,
                &["scene.toml", ".svg"],
            ),
            case(
                14,
                &[
                    "bench",
                    &sc,
                    "--plot",
                    &s(&dir.join("nodir/x.svg")),
                    "--runs",
                    "1",
                ],
                1,
                &["output directory"],
            ),
            case(
                13,
                &["render", &sc, "-o", &s(&dir.join("sub"))],
                1,
                &["sub", ".png"],
            ),
            case(
                13,
                &["render", &sc, "-o", &s(&dir.join("sub.png/x.png"))],
                1,
                &["does not exist"],
            ),
            case(
                13,
                &["render", &sc, "-o", "/proc/lancer-test.png"],
                1,
                &["/proc/lancer-test.png", "cannot write"],
            ),
            case(20, &["bench", &sc, "--values", "1,2"], 2, &["--sampling"]),
        ],
    );
    // A stats file that is the scene under another name (a link) is refused too.
    std::os::unix::fs::symlink(&scene, dir.join("scene-link.json")).unwrap();
    let o = run(&[
        "render",
        &sc,
        "-o",
        &out,
        "--stats",
        &s(&dir.join("scene-link.json")),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        std::fs::read_to_string(&scene)
            .unwrap()
            .contains("[camera]")
    );
}

#[test]
fn a_closed_pipe_ends_compare_and_bench_quietly() {
    let d = triangle_dir();
    let dir = d.path();
    let scene = s(&dir.join("tri.obj"));
    let img = s(&dir.join("a.png"));
    assert!(
        run(&[
            "render", &scene, "-o", &img, "--width", "8", "--height", "8"
        ])
        .status
        .success()
    );
    for args in [
        vec!["compare", img.as_str(), img.as_str()],
        vec![
            "bench",
            scene.as_str(),
            "--runs",
            "1",
            "--width",
            "8",
            "--height",
            "8",
        ],
    ] {
        let mut child = lancer()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away before anything is written
        let o = child.wait_with_output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "row 6: {args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "row 6: {err}"
        );
    }
}

#[test]
fn replacing_an_output_keeps_its_mode_and_links() {
    use std::os::unix::fs::PermissionsExt;
    let d = triangle_dir();
    let dir = d.path();
    let scene = s(&dir.join("tri.obj"));
    let out = dir.join("out.png");
    std::fs::write(&out, "old").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o600)).unwrap();
    let o = run(&[
        "render",
        &scene,
        "-o",
        &s(&out),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "row 12: the mode became {mode:o}");
    // Through a symbolic link: the link stays, its target gets the image.
    let target = dir.join("target.png");
    std::fs::write(&target, "old").unwrap();
    let link = dir.join("link.png");
    std::os::unix::fs::symlink("target.png", &link).unwrap();
    let o = run(&[
        "render",
        &scene,
        "-o",
        &s(&link),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        lancer::film::read_image(&target).is_ok(),
        "row 12: the target was not written"
    );
}

#[test]
fn a_signal_while_writing_removes_the_temporary_file() {
    let d = triangle_dir();
    let dir = d.path();
    for signal in ["TERM", "INT"] {
        let out = dir.join("out.exr");
        let child = lancer()
            .args([
                "render",
                &s(&dir.join("tri.obj")),
                "-o",
                &s(&out),
                "--width",
                "8",
                "--height",
                "8",
            ])
            .env("LANCER_TEST_HOLD_TEMP_MS", "10000")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for the complete temporary file, then signal.
        let started = Instant::now();
        let tmp: PathBuf = loop {
            let found = names(dir).into_iter().find(|n| n.ends_with(".tmp"));
            if let Some(n) = found {
                break dir.join(n);
            }
            assert!(
                started.elapsed() < Duration::from_secs(30),
                "no temporary file appeared"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        let id = child.id().to_string();
        assert!(
            Command::new("kill")
                .args(["-s", signal, &id])
                .status()
                .unwrap()
                .success()
        );
        let o = child.wait_with_output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(130),
            "row 8: SIG{signal}: {}",
            stderr(&o)
        );
        assert!(!tmp.exists(), "row 8: SIG{signal} left {}", tmp.display());
        assert!(
            !out.exists(),
            "row 8: SIG{signal} left a half-written output"
        );
    }
}

mod common;

/// Row 4: a glass slab between two parallel mirrors: every pass through the slab splits a
/// ray in two, so the rays of a level grow geometrically with the depth. The packet engine
/// takes such levels in chunks: the rays one thread holds stay within the bound whatever
/// the depth, and the image still matches the reference.
#[test]
fn levels_that_grow_with_depth_are_traced_in_bounded_chunks() {
    use common::{cuboid, material, quad, scene, settings};
    use glam::{DVec3, Vec3};
    use lancer::scene::{Camera, MaterialKind};
    let mirror = material(
        "mirror",
        MaterialKind::Mirror,
        Vec3::ZERO,
        Vec3::splat(0.9),
        1.0,
    );
    let mut glass = material("glass", MaterialKind::Glass, Vec3::ZERO, Vec3::ZERO, 1.0);
    glass.ni = 1.5;
    let big = 100.0;
    let left = quad(
        Vec3::new(-2.0, -big, -big),
        Vec3::Y * 2.0 * big,
        Vec3::Z * 2.0 * big,
    )
    .to_vec();
    let right = quad(
        Vec3::new(2.0, -big, -big),
        Vec3::Z * 2.0 * big,
        Vec3::Y * 2.0 * big,
    )
    .to_vec();
    let slab = cuboid(Vec3::new(-0.5, -big, -big), Vec3::new(0.5, big, big));
    let eye = DVec3::new(1.5, 0.0, 0.0);
    let depth = 24;
    let s = scene(
        vec![(left, 0), (right, 0), (slab, 1)],
        vec![mirror, glass],
        vec![],
        Camera::new(eye, eye + DVec3::new(-1.0, 0.05, 0.02), DVec3::Y, 2.0).unwrap(),
        settings(2, 2, depth),
    );
    let packet = lancer::render(&s, lancer::Engine::packet(), &|_| {}).unwrap();
    // The depth-first order hands these 2 x 2 pixels' sparse packets to the same chunked
    // levels (`depth_first::defer`): the same rays, within the same bound.
    let depth_first = lancer::render(
        &s,
        lancer::Engine::Packet(lancer::render::wavefront::PacketOptions {
            order: lancer::render::wavefront::TraceOrder::DepthFirst,
            ..Default::default()
        }),
        &|_| {},
    )
    .unwrap();
    assert_eq!(depth_first.rays, packet.rays);
    let deepest_level = packet.rays.reflection + packet.rays.refraction;
    let bound = (depth as usize + 1) * lancer::render::wavefront::LEVEL_RAYS;
    assert!(
        deepest_level as usize > 4 * lancer::render::wavefront::LEVEL_RAYS,
        "the scene must outgrow one chunk to test anything: {deepest_level} rays"
    );
    for out in [&packet, &depth_first] {
        assert!(
            out.peak_level_rays <= bound,
            "a thread held {} rays (bound {bound})",
            out.peak_level_rays
        );
    }
    let reference = common::render_reference(&s);
    for (a, b) in packet.image.pixels.iter().zip(&reference.image.pixels) {
        assert!((*a - *b).abs().max_element() < 1e-3, "{a} against {b}");
    }
}

#[test]
fn scales_and_counts_beyond_the_limits_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let out = s(&dir.join("out.png"));
    let obj = common::repo("scenes/seed-room.obj");
    // Row 10: the seed room at 1e-16 (both engines refuse it; 1e-13 still renders alike).
    let tiny = format!(
        "[camera]\neye = [0.0, 2.6e-16, 4.6e-16]\nlook_at = [0.0, 1.4e-16, -5.0e-16]\nvfov = 60.0\n\
[render]\nwidth = 8\nheight = 8\n[[mesh]]\nfile = {:?}\nscale = 1e-16\n",
        obj.display().to_string()
    );
    std::fs::write(dir.join("tiny.toml"), tiny).unwrap();
    // Row 17: more point lights than the limit, refused before the TOML is parsed.
    let mut many = scene_text("tri.obj");
    std::fs::write(dir.join("tri.obj"), TRIANGLE_OBJ).unwrap();
    for _ in 0..=lancer::scene::MAX_POINT_LIGHTS {
        many.push_str("[[light]]\nposition = [0.0, 0.0, 3.0]\ncolor = [0.1, 0.1, 0.1]\n");
    }
    std::fs::write(dir.join("many.toml"), many).unwrap();
    let tiny_path = s(&dir.join("tiny.toml"));
    check(
        dir,
        &[
            case(
                10,
                &["render", &tiny_path, "-o", &out],
                1,
                &["tiny.toml", "across"],
            ),
            case(
                10,
                &["render", &tiny_path, "-o", &out, "--engine", "reference"],
                1,
                &["across"],
            ),
            case(
                17,
                &["render", &s(&dir.join("many.toml")), "-o", &out],
                1,
                &["[[light]]", "at most 65536"],
            ),
        ],
    );
}

/// Row 14: messages say what is wrong. A full disk (an 8 KiB tmpfs, where the machine lets the
/// test mount one) names the output and the cause, and leaves nothing behind.
#[test]
fn messages_say_what_is_wrong() {
    let d = triangle_dir();
    let dir = d.path();
    let up = scene_text("tri.obj").replace("vfov = 60.0", "vfov = 60.0\nup = [0.0, 1e-300, 0.0]");
    std::fs::write(dir.join("up.toml"), up).unwrap();
    let side = scene_text("tri.obj").replace("vfov = 60.0", "vfov = 60.0\nup = [0.0, 0.0, 1.0]");
    std::fs::write(dir.join("side.toml"), side).unwrap();
    let out = s(&dir.join("out.png"));
    check(
        dir,
        &[
            case(
                14,
                &["render", &s(&dir.join("up.toml")), "-o", &out],
                1,
                &["[camera]", "is zero"],
            ),
            case(
                14,
                &["render", &s(&dir.join("side.toml")), "-o", &out],
                1,
                &["[camera]", "parallel"],
            ),
        ],
    );
    let full = dir.join("full");
    std::fs::create_dir(&full).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=8k", "tmpfs"])
        .arg(&full)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        println!("full-disk case not run: this machine does not let the test mount a tmpfs");
        return;
    }
    for name in ["x.exr", "x.png"] {
        let o = run(&[
            "render",
            &common::repo("scenes/seed-room.toml").display().to_string(),
            "-o",
            &s(&full.join(name)),
            "--width",
            "300",
            "--height",
            "300",
        ]);
        let err = stderr(&o);
        let left = names(&full);
        let _ = Command::new("umount").arg(&full).status();
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(name) && err.contains("No space left"), "{err}");
        assert!(!err.contains("decoding"), "{err}");
        assert!(left.is_empty(), "left behind: {left:?}");
        let _ = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=8k", "tmpfs"])
            .arg(&full)
            .status();
    }
    let _ = Command::new("umount").arg(&full).status();
}

/// The memory bound: a render whose estimate exceeds what the system has available is
/// refused up front, with the figures (here by asking for more threads than could fit).
#[test]
fn a_render_that_cannot_fit_is_refused_up_front() {
    let d = triangle_dir();
    let dir = d.path();
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, scene_text("tri.obj")).unwrap();
    let Some(available) = lancer::render::memory::available_bytes() else {
        println!("not run: the system does not report its available memory");
        return;
    };
    let scene = lancer::Scene::load(&scene_path).unwrap();
    let (engine, options) = (lancer::Engine::packet(), Default::default());
    let one = lancer::render::memory::estimate(&scene, &engine, &options, 1);
    // A margin of 64 threads (over a GiB) against the memory the system frees meanwhile.
    let threads = (available / one.per_thread + 64).to_string();
    let out = s(&dir.join("out.png"));
    check(
        dir,
        &[case(
            0,
            &["render", &s(&scene_path), "-o", &out, "--threads", &threads],
            1,
            &["may need", "MiB are available", "thread count"],
        )],
    );
    // The same scene on two threads fits.
    assert!(lancer::render::memory::estimate(&scene, &engine, &options, 2).total() < available);
}

/// Row 5: inter-reflection at the branching limit (4096 rays per hit) no longer holds a
/// tile's whole next level: the rays a thread holds stay within one packet's children per
/// level.
#[test]
fn wide_branching_is_held_in_bounded_chunks() {
    let path = common::repo("scenes/cornell-box-physical.toml");
    let mut scene = lancer::Scene::load(&path).unwrap();
    let s = &mut scene.settings;
    (s.width, s.height, s.spp, s.max_depth) = (16, 16, 1, 1);
    (s.gi_samples, s.gi_depth, s.light_samples) = (4096, 1, 1);
    let out = lancer::render(&scene, lancer::Engine::packet(), &|_| {}).unwrap();
    let lanes = lancer::render::wavefront::PacketWidth::default().lanes();
    let per_level = lancer::render::wavefront::LEVEL_RAYS.max(lanes * (2 + 4096));
    assert!(out.rays.diffuse > 4 * per_level as u64, "{:?}", out.rays);
    assert!(
        out.peak_level_rays <= 2 * per_level,
        "held {} rays (bound {})",
        out.peak_level_rays,
        2 * per_level
    );
}

/// Row 21: more area lights than their sample numbering allows are refused, for scenes
/// built in code too.
#[test]
fn too_many_area_lights_are_refused() {
    let path = common::repo("scenes/cornell-box-physical.toml");
    let mut scene = lancer::Scene::load(&path).unwrap();
    let light = scene.area_lights[0];
    scene.area_lights = vec![light; lancer::scene::MAX_AREA_LIGHTS + 1];
    let Err(err) = lancer::render(&scene, lancer::Engine::packet(), &|_| {}) else {
        panic!("65537 area lights were rendered");
    };
    let err = err.to_string();
    assert!(err.contains("area_light") && err.contains("65536"), "{err}");
}

/// Row 18: an EXR is written from the film itself: the process's memory grows by about one
/// film, not two (a copy of the float buffer), measured as resident bytes.
#[test]
fn exr_is_written_without_a_copy_of_the_film() {
    let d = triangle_dir();
    let dir = d.path();
    let out = s(&dir.join("big.exr"));
    let stats = s(&dir.join("stats.json"));
    let side = 3000u64;
    let o = run(&[
        "render",
        &s(&dir.join("tri.obj")),
        "-o",
        &out,
        "--width",
        "3000",
        "--height",
        "3000",
        "--max-depth",
        "0",
        "--stats",
        &stats,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let (Some(load), Some(peak)) = (
        json["peak_rss_load_bytes"].as_u64(),
        json["peak_rss_bytes"].as_u64(),
    ) else {
        println!("not run: no resident-memory figures on this system");
        return;
    };
    let film = side * side * 12;
    assert!(
        peak - load < film * 3 / 2,
        "the render and write grew the process by {} bytes for a film of {film}",
        peak - load
    );
}

/// Row 17: many point lights cost memory in proportion to what a light needs: the process
/// after loading 60 000 lights holds less than 400 bytes a light more than with one (the
/// text itself is about 90 bytes a light; the TOML parser's tree was some 3 KB).
#[test]
fn many_lights_cost_bytes_not_kilobytes() {
    let d = triangle_dir();
    let dir = d.path();
    let peak_after_load = |lights: usize| {
        let mut text = scene_text("tri.obj");
        for i in 0..lights {
            text.push_str(&format!(
                "[[light]]\nposition = [{}.5, -2.25, 3.0]\ncolor = [0.001, 0.001, 0.001]\n",
                i % 7
            ));
        }
        let scene = dir.join(format!("l{lights}.toml"));
        std::fs::write(&scene, text).unwrap();
        let stats = dir.join(format!("l{lights}.json"));
        let o = run(&[
            "render",
            &s(&scene),
            "-o",
            &s(&dir.join("o.png")),
            "--stats",
            &s(&stats),
            "--max-depth",
            "0",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        json["peak_rss_load_bytes"].as_u64()
    };
    let (Some(one), Some(many)) = (peak_after_load(1), peak_after_load(60_000)) else {
        println!("not run: no resident-memory figures on this system");
        return;
    };
    let per_light = many.saturating_sub(one) / 60_000;
    assert!(per_light < 400, "{per_light} bytes a light");
}
