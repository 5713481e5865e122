//! Fuzzing on stable Rust, a bounded number of cases per run: the TOML scene loader, the OBJ
//! and MTL loaders (mutated seed files: every scene and mesh in `scenes/` and the hand-written
//! seeds in `tests/fuzz-corpus/`), and whole tiny renders of random scenes in both engines.
//!
//! Each target must never panic. Loaders return a scene or an error; the OBJ parser must agree
//! with tobj whenever both accept a text; a render must give a film of finite, non-negative
//! pixels in both engines, and every pixel whose path (the triangles and occlusions its rays
//! met) is the same in both engines must agree within 2 levels of 8-bit sRGB, the tolerance of
//! `tests/packet_vs_reference.rs` (f32 against f64 arithmetic along the same path).
//!
//! Longer runs: `LANCER_FUZZ_CASES=100000 LANCER_FUZZ_SEED=7 cargo test --release --test fuzz
//! -- --nocapture` (README, "Fuzzing"). A failing case prints its seed and input; add the input
//! to `tests/fuzz-corpus/` once fixed.

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use lancer::film::encode_srgb8;
use lancer::render::RenderOptions;
use lancer::scene::obj::{MaterialTable, MeshTransform, load_obj, load_obj_tobj};
use lancer::scene::{Camera, MaterialKind, PointLight, QuadLight, Scene};
use lancer::{Engine, render, render_with};

/// xorshift64*: small, deterministic, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn vec(&mut self, a: f64, b: f64) -> Vec3 {
        Vec3::new(
            self.range(a, b) as f32,
            self.range(a, b) as f32,
            self.range(a, b) as f32,
        )
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

fn cases() -> u64 {
    std::env::var("LANCER_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150)
}

fn base_seed() -> u64 {
    std::env::var("LANCER_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

/// Seed texts with the given extensions: the repository's scenes and meshes, and the corpus.
fn seeds(exts: &[&str]) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for dir in [
        "scenes",
        "scenes/shapes",
        "scenes/cornell-box",
        "tests/fuzz-corpus",
    ] {
        let Ok(entries) = std::fs::read_dir(common::repo(dir)) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        paths.sort();
        for p in paths {
            if p.extension()
                .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
            {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p, bytes));
            }
        }
    }
    assert!(!out.is_empty());
    out
}

/// A few random edits: deletions, duplications, byte replacements and insertions of tokens
/// that mean something to the parsers (or nothing at all).
fn mutate(rng: &mut Rng, input: &[u8], tokens: &[&str]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(v.len() + 1);
        match rng.below(6) {
            0 if !v.is_empty() => {
                let end = (at + 1 + rng.below(16)).min(v.len());
                v.drain(at.min(end)..end);
            }
            1 => {
                let t = rng.pick(tokens).as_bytes().to_vec();
                v.splice(at..at, t);
            }
            2 if at < v.len() => v[at] = rng.next() as u8,
            3 if at < v.len() => {
                // A whole line again, somewhere else.
                let start = v[..at]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1);
                let end = v[at..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(v.len(), |i| at + i + 1);
                let line = v[start..end].to_vec();
                let to = rng.below(v.len() + 1);
                v.splice(to..to, line);
            }
            4 => {
                let num = rng.pick(&[
                    "0",
                    "-1",
                    "1e39",
                    "-1e39",
                    "nan",
                    "inf",
                    "1e-45",
                    "3.4e38",
                    "65537",
                    "4294967297",
                    "-0",
                    "1e12",
                    "0.5",
                ]);
                v.splice(at..at, num.bytes());
            }
            _ => v.splice(at..at, [b'\n']).for_each(drop),
        }
    }
    v
}

const OBJ_TOKENS: &[&str] = &[
    "v ",
    "vt ",
    "vn ",
    "f ",
    "l ",
    "p ",
    "g x\n",
    "o y\n",
    "usemtl ",
    "usemtl red\n",
    "mtllib ",
    "mtllib m.mtl\n",
    "#",
    "/",
    "//",
    " ",
    "\t",
    "\r",
    "-",
    "\n",
    "1",
    "-1",
    "0",
    "\u{a0}",
    "\u{1b}",
    "f 1 2\n",
    "f 1 2 3 4 5 6\n",
    "v 1 2 3 4\n",
    "v 1 2 3 0\n",
];

const MTL_TOKENS: &[&str] = &[
    "newmtl red\n",
    "newmtl ",
    "Kd ",
    "Ka ",
    "Ks ",
    "Ke ",
    "Ns ",
    "Ni ",
    "d ",
    "Tr ",
    "Tf ",
    "illum ",
    "illum 11\n",
    "glossy ",
    "roughness ",
    "map_Kd x.png\n",
    " ",
    "\n",
    "1",
    "-1",
];

const TOML_TOKENS: &[&str] = &[
    "[camera]\n",
    "[render]\n",
    "[[light]]\n",
    "[[mesh]]\n",
    "[[area_light]]\n",
    "[material.x]\n",
    "=",
    "\"",
    "[",
    "]",
    ",",
    "width = 0\n",
    "max_depth = 65\n",
    "spp = 0\n",
    "gi_samples = 4096\n",
    "gi_depth = 64\n",
    "crop = [0, 0, 0, 0]\n",
    "scale = 0\n",
    "file = \"/dev/zero\"\n",
    "up = [0.0, 1e-300, 0.0]\n",
    "vfov = 180.0\n",
    "radiance = [1.0, 1.0, 1.0]\n",
    "power = [1.0, 1.0, 1.0]\n",
    "#",
    "\n",
    "1e39",
];

/// A mutated case, for failure messages: its number, the run's seed, its seed file and text.
fn describe(case: u64, seed_file: &Path, text: &[u8]) -> String {
    format!(
        "case {case} (seed {}) from {}:\n{}",
        base_seed(),
        seed_file.display(),
        String::from_utf8_lossy(text)
    )
}

fn load_quietly(path: &Path) -> Option<Scene> {
    Scene::load(path).ok()
}

/// Settings cut down so any loaded scene renders in milliseconds.
fn tiny(scene: &mut Scene) {
    let s = &mut scene.settings;
    s.width = s.width.min(4);
    s.height = s.height.min(4);
    s.crop = None;
    s.max_depth = s.max_depth.min(3);
    s.spp = s.spp.min(2);
    s.gi_samples = s.gi_samples.min(2);
    s.glossy_samples = s.glossy_samples.min(2);
    s.light_samples = s.light_samples.min(2);
    s.ao_samples = s.ao_samples.min(2);
}

fn film_is_sane(engine: &str, image: &lancer::Image, what: &str) {
    for (i, p) in image.pixels.iter().enumerate() {
        assert!(
            p.is_finite() && p.min_element() >= 0.0,
            "{what}: {engine} pixel {i} is {p}"
        );
    }
}

#[test]
fn fuzz_scene_files() {
    let dir = tempfile::tempdir().unwrap();
    for (p, bytes) in seeds(&["obj", "mtl"]) {
        std::fs::write(dir.path().join(p.file_name().unwrap()), bytes).unwrap();
    }
    std::fs::create_dir(dir.path().join("cornell-box")).unwrap();
    for name in ["cornell-box.obj", "cornell-box.mtl"] {
        std::fs::copy(
            common::repo("scenes/cornell-box").join(name),
            dir.path().join("cornell-box").join(name),
        )
        .unwrap();
    }
    let seeds = seeds(&["toml"]);
    let mut rng = Rng::new(base_seed());
    let (mut loaded, mut refused) = (0, 0);
    for case in 0..cases() {
        let (name, seed) = rng.pick(&seeds);
        let text = mutate(&mut rng, seed, TOML_TOKENS);
        let path = dir.path().join("case.toml");
        std::fs::write(&path, &text).unwrap();
        let what = describe(case, name, &text);
        let result = catch_unwind(|| load_quietly(&path));
        let Ok(scene) = result else {
            panic!("the scene loader panicked on {what}");
        };
        let Some(mut scene) = scene else {
            refused += 1;
            continue;
        };
        loaded += 1;
        tiny(&mut scene);
        for engine in [Engine::packet(), Engine::Reference] {
            let r = catch_unwind(AssertUnwindSafe(|| render(&scene, engine, &|_| {})));
            match r {
                Err(_) => panic!("{} render panicked on {what}", engine.name()),
                Ok(Ok(out)) => film_is_sane(engine.name(), &out.image, &what),
                Ok(Err(_)) => {}
            }
        }
    }
    println!("scene files: {loaded} loaded and rendered, {refused} refused");
}

#[test]
fn fuzz_obj_and_mtl_against_tobj() {
    let dir = tempfile::tempdir().unwrap();
    let objs = seeds(&["obj"]);
    let mtls = seeds(&["mtl"]);
    let mut rng = Rng::new(base_seed() ^ 0x0b1);
    let (mut agreed, mut refused) = (0, 0);
    for case in 0..cases() {
        let (name, seed) = rng.pick(&objs);
        let mut text = mutate(&mut rng, seed, OBJ_TOKENS);
        // Half the cases get a mutated material library too.
        if rng.below(2) == 0 {
            let (_, mtl) = rng.pick(&mtls);
            std::fs::write(dir.path().join("m.mtl"), mutate(&mut rng, mtl, MTL_TOKENS)).unwrap();
            let mut with = b"mtllib m.mtl\n".to_vec();
            with.extend(text);
            text = with;
        }
        let path = dir.path().join("case.obj");
        std::fs::write(&path, &text).unwrap();
        let what = describe(case, name, &text);
        let t = MeshTransform::default();
        let fast = catch_unwind(|| {
            let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
            load_obj(&path, &t, &mut table, &mut warnings)
                .map(|m| (m.corners(), m.materials, table.list))
        });
        let Ok(fast) = fast else {
            panic!("the OBJ loader panicked on {what}");
        };
        let Ok((corners, materials, list)) = fast else {
            refused += 1;
            continue;
        };
        for m in &list {
            for c in [m.ka, m.kd, m.ks, m.ke, m.tf] {
                assert!(c.is_finite() && c.min_element() >= 0.0, "{m:?} from {what}");
            }
            assert!(
                m.ns.is_finite() && m.ns >= 0.0 && m.ni > 0.0,
                "{m:?} from {what}"
            );
        }
        // tobj is the reference, not the code under test: its own panics do not count.
        let slow = catch_unwind(|| {
            let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
            load_obj_tobj(&path, &t, &mut table, &mut warnings).map(|m| (m.corners(), m.materials))
        });
        if let Ok(Ok((c2, m2))) = slow {
            assert!(corners == c2, "triangles differ from tobj's on {what}");
            assert_eq!(materials, m2, "materials differ from tobj's on {what}");
            agreed += 1;
        }
    }
    println!("OBJ: {agreed} agreed with tobj, {refused} refused");
}

/// A random small scene: triangles of every size in a box, materials of every kind, point
/// and area lights, a camera somewhere around.
fn random_scene(rng: &mut Rng) -> Option<Scene> {
    let kinds = [
        MaterialKind::Constant,
        MaterialKind::Diffuse,
        MaterialKind::Phong,
        MaterialKind::Mirror,
        MaterialKind::FresnelMirror,
        MaterialKind::Glass,
    ];
    let materials: Vec<_> = (0..1 + rng.below(4))
        .map(|i| {
            let kind = *rng.pick(&kinds);
            let mut m = common::material(
                &format!("m{i}"),
                kind,
                rng.vec(0.0, 1.0),
                rng.vec(0.0, 1.0),
                // Not below 1: for Ns < 1 the highlight (R·V)^Ns jumps at R·V = 0 (to 1 for
                // Ns = 0), and f32 and f64 may put a point on either side of that edge: a
                // difference of the material, not of the engines (found by this test).
                *rng.pick(&[1.0, 20.0, 1e4]) as f32,
            );
            m.ni = rng.range(1.0, 2.5) as f32;
            m.tf = rng.vec(0.0, 1.0);
            m.ke = if rng.below(5) == 0 {
                rng.vec(0.0, 2.0)
            } else {
                Vec3::ZERO
            };
            m.glossy = rng.below(6) == 0;
            m
        })
        .collect();
    let mut objects = Vec::new();
    for _ in 0..1 + rng.below(24) {
        let c = rng.vec(-2.0, 2.0);
        let size = *rng.pick(&[0.01, 0.3, 1.0, 3.0]);
        let t = [c, c + rng.vec(-size, size), c + rng.vec(-size, size)];
        objects.push((vec![t], rng.below(materials.len()) as u32));
    }
    if rng.below(3) == 0 {
        // A closed box around part of the scene: mirrors and glass then bounce for a while.
        let lo = rng.vec(-3.0, -1.0);
        objects.push((
            common::cuboid(lo, lo + rng.vec(2.0, 5.0)),
            rng.below(materials.len()) as u32,
        ));
    }
    let lights = (0..rng.below(4))
        .map(|_| PointLight {
            position: rng.vec(-4.0, 4.0),
            color: rng.vec(0.0, 1.0),
        })
        .collect();
    let eye = rng.vec(-6.0, 6.0).as_dvec3();
    let camera = Camera::new(
        eye,
        rng.vec(-1.0, 1.0).as_dvec3(),
        DVec3::Y,
        rng.range(10.0, 120.0),
    )
    .ok()?;
    let mut settings = common::settings(6, 5, rng.below(7) as u32);
    settings.ambient = rng.vec(0.0, 0.3);
    settings.spp = 1 + rng.below(2) as u32;
    settings.seed = rng.next();
    settings.glossy_samples = 2;
    settings.light_samples = 2;
    if rng.below(4) == 0 {
        settings.gi_samples = 1;
        settings.gi_depth = 2;
    }
    settings.physical = rng.below(4) == 0;
    let mut scene = common::scene(objects, materials, lights, camera, settings);
    if rng.below(4) == 0 {
        scene.area_lights.push(QuadLight {
            corner: rng.vec(-3.0, 3.0),
            edge_a: rng.vec(-1.0, 1.0),
            edge_b: rng.vec(-1.0, 1.0),
            radiance: rng.vec(0.0, 3.0),
        });
    }
    Some(scene)
}

/// The worst same-path difference in 8-bit levels between the engines, and its pixel.
fn worst_same_path(scene: &Scene) -> Option<(u8, usize)> {
    let options = RenderOptions {
        record_paths: true,
        ..Default::default()
    };
    let p = render_with(scene, Engine::packet(), options, &|_| {}).ok()?;
    let r = render_with(scene, Engine::Reference, options, &|_| {}).ok()?;
    let (pp, pr) = (p.path_signatures?, r.path_signatures?);
    let mut worst = (0u8, 0usize);
    for (i, (a, b)) in p.image.pixels.iter().zip(&r.image.pixels).enumerate() {
        if pp[i] == pr[i] {
            let d = (0..3)
                .map(|k| encode_srgb8(a[k]).abs_diff(encode_srgb8(b[k])))
                .max()
                .unwrap();
            worst = worst.max((d, i));
        }
    }
    Some(worst)
}

/// `LANCER_FUZZ_EXPLAIN=CASE`: renders that case with one feature taken away at a time and
/// prints the worst same-path difference of each, to see which feature a failure needs.
#[test]
fn explain_a_render_case() {
    let Some(case) = std::env::var("LANCER_FUZZ_EXPLAIN")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    else {
        return;
    };
    let mut rng = Rng::new(base_seed() ^ 0x5ce);
    let mut scene = None;
    for _ in 0..=case {
        scene = random_scene(&mut rng);
    }
    let scene = scene.expect("that case has a scene");
    type Change = Box<dyn Fn(&mut Scene)>;
    let variants: Vec<(String, Change)> = vec![
        ("as generated".into(), Box::new(|_| {})),
        ("Whitted".into(), Box::new(|s| s.settings.physical = false)),
        ("spp 1".into(), Box::new(|s| s.settings.spp = 1)),
        ("depth 0".into(), Box::new(|s| s.settings.max_depth = 0)),
        (
            "no glossy".into(),
            Box::new(|s| s.materials.iter_mut().for_each(|m| m.glossy = false)),
        ),
        ("no area light".into(), Box::new(|s| s.area_lights.clear())),
        ("no point light".into(), Box::new(|s| s.lights.clear())),
        (
            "no inter-reflection".into(),
            Box::new(|s| s.settings.gi_samples = 0),
        ),
        (
            "no ambient".into(),
            Box::new(|s| s.settings.ambient = Vec3::ZERO),
        ),
        (
            "no emission".into(),
            Box::new(|s| s.materials.iter_mut().for_each(|m| m.ke = Vec3::ZERO)),
        ),
    ];
    println!("{scene:?}");
    for (name, change) in variants {
        let mut s = scene.clone();
        change(&mut s);
        println!("{name}: {:?}", worst_same_path(&s));
    }
    for k in 0..scene.lights.len() {
        let mut s = scene.clone();
        s.lights.remove(k);
        println!("without light {k}: {:?}", worst_same_path(&s));
    }
    for m in 0..scene.materials.len() {
        let mut s = scene.clone();
        s.materials[m].kind = MaterialKind::Diffuse;
        println!(
            "material {m} ({:?}) diffuse: {:?}",
            scene.materials[m].kind,
            worst_same_path(&s)
        );
    }
}

#[test]
fn fuzz_tiny_renders_packet_against_reference() {
    let mut rng = Rng::new(base_seed() ^ 0x5ce);
    let options = RenderOptions {
        record_paths: true,
        ..Default::default()
    };
    let (mut rendered, mut same_path, mut pixels) = (0, 0, 0);
    for case in 0..cases() {
        let Some(scene) = random_scene(&mut rng) else {
            continue;
        };
        let what = format!("case {case} (seed {}): {scene:?}", base_seed());
        let run = |engine| {
            catch_unwind(AssertUnwindSafe(|| {
                render_with(&scene, engine, options, &|_| {})
            }))
            .unwrap_or_else(|_| panic!("{engine:?} panicked on {what}"))
        };
        let (packet, reference) = match (run(Engine::packet()), run(Engine::Reference)) {
            (Ok(p), Ok(r)) => (p, r),
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string(), "{what}");
                continue;
            }
            (a, b) => panic!(
                "one engine refused: {:?} / {:?} on {what}",
                a.err(),
                b.err()
            ),
        };
        rendered += 1;
        film_is_sane("packet", &packet.image, &what);
        film_is_sane("reference", &reference.image, &what);
        let (pp, pr) = (
            packet.path_signatures.unwrap(),
            reference.path_signatures.unwrap(),
        );
        for (i, (a, b)) in packet
            .image
            .pixels
            .iter()
            .zip(&reference.image.pixels)
            .enumerate()
        {
            pixels += 1;
            if pp[i] != pr[i] {
                continue;
            }
            same_path += 1;
            let diff = (0..3)
                .map(|k| encode_srgb8(a[k]).abs_diff(encode_srgb8(b[k])))
                .max()
                .unwrap();
            assert!(
                diff <= 2,
                "pixel {i}: {a} against the reference's {b} ({diff} levels) on {what}"
            );
        }
    }
    println!(
        "renders: {rendered} scenes, {same_path} of {pixels} pixels on the same path in both engines"
    );
    assert!(rendered > 0);
}

#[test]
fn fuzz_ply() {
    let (positions, mut faces) = common::ply_input("scenes/shapes/cube.obj");
    faces.push(vec![0, 1, 2, 3, 4]);
    let seeds: Vec<Vec<u8>> = ["ascii", "binary_little_endian", "binary_big_endian"]
        .iter()
        .map(|f| lancer::scene::ply::write_ply(&positions, &faces, f))
        .collect();
    let tokens = [
        "element vertex 4294967295\n",
        "element face 1\n",
        "property list uchar int vertex_indices\n",
        "property double x\n",
        "format ascii 1.0\n",
        "end_header\n",
        "comment\n",
        " ",
        "\n",
        "-1",
        "255",
    ];
    let mut rng = Rng::new(base_seed() ^ 0x91e);
    let mut parsed = 0;
    for case in 0..cases() {
        let seed = rng.pick(&seeds);
        let bytes = mutate(&mut rng, seed, &tokens);
        let result = catch_unwind(|| lancer::scene::ply::parse_ply(Path::new("case.ply"), &bytes));
        let Ok(result) = result else {
            panic!(
                "the PLY reader panicked on case {case} (seed {}): {:?}",
                base_seed(),
                String::from_utf8_lossy(&bytes)
            );
        };
        if let Ok(mesh) = result {
            parsed += 1;
            for t in &mesh.triangles {
                assert!(t.iter().all(|&i| (i as usize) < mesh.positions.len()));
            }
        }
    }
    println!("PLY: {parsed} parsed");
}
