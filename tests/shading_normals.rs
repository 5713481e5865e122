//! Shading normals through the public API: a tessellated sphere with vertex normals shades like
//! the analytic sphere, crease angles keep a cube's edges sharp, and both engines agree.

mod common;

use common::{camera, material, repo, scene, settings};
use glam::Vec3;
use lancer::scene::procedural::uv_sphere;
use lancer::scene::{MaterialKind, PointLight, Scene};
use lancer::{Engine, Image};

const SIDE: u32 = 96;
const LIGHT: Vec3 = Vec3::new(3.0, 4.0, 5.0);
const KD: f32 = 0.8;

/// A unit sphere at the origin of 64 × 128 segments, Lambertian Kd 0.8, one white light,
/// no ambient; with vertex normals (the unit positions) when `smooth`.
fn sphere_scene(smooth: bool) -> Scene {
    let tris = uv_sphere(Vec3::ZERO, 1.0, 64, 128);
    let normals = if smooth {
        tris.iter().map(|t| t.map(|v| v.normalize())).collect()
    } else {
        Vec::new()
    };
    let mut s = scene(
        vec![(tris, 0)],
        vec![material(
            "white",
            MaterialKind::Diffuse,
            Vec3::splat(KD),
            Vec3::ZERO,
            1.0,
        )],
        vec![PointLight {
            position: LIGHT,
            color: Vec3::ONE,
        }],
        camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0),
        settings(SIDE, SIDE, 0),
    );
    s.normals = normals;
    s
}

/// Largest error of the render against Kd·max(0, N·L) of the analytic unit sphere, over the
/// pixels whose centre ray meets the sphere well inside its silhouette (impact parameter below
/// 0.95: near the outline facets and sphere disagree about hit or miss) and whose analytic
/// N·L is above 0.1 (past the terminator a tessellated surface shadows itself where the sphere
/// would not: that is the terminator artefact, checked apart below). Also how many pixels
/// were compared.
fn analytic_error(scene: &Scene, image: &Image) -> (f32, usize) {
    let (mut worst, mut compared) = (0.0f32, 0);
    for (i, n_dot_l) in analytic_n_dot_l(scene, LIGHT, 0.95) {
        if n_dot_l < 0.1 {
            continue;
        }
        let want = KD * n_dot_l as f32;
        worst = worst.max((image.pixels[i].x - want).abs());
        compared += 1;
    }
    (worst, compared)
}

/// For every pixel whose centre ray meets the analytic unit sphere at the origin with an
/// impact parameter below `inside` (away from the outline): the pixel's index and N·L there
/// for a point light at `light`.
fn analytic_n_dot_l(scene: &Scene, light: Vec3, inside: f64) -> Vec<(usize, f64)> {
    let cam = &scene.camera;
    let mut out = Vec::new();
    for y in 0..SIDE {
        for x in 0..SIDE {
            let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, SIDE, SIDE);
            let o = cam.eye;
            // |o + t d| = 1: t² + 2 (o·d) t + |o|² − 1 = 0.
            let b = o.dot(d);
            if o.length_squared() - b * b > inside * inside {
                continue;
            }
            let p = o + d * (-b - (b * b - o.length_squared() + 1.0).sqrt());
            let l = (light.as_dvec3() - p).normalize();
            out.push(((y * SIDE + x) as usize, p.normalize().dot(l)));
        }
    }
    out
}

/// The bound, and why: on a sphere of 64 × 128 segments a facet spans 2.8 degrees; the
/// normal interpolated across it and renormalised differs from the sphere's at the same
/// direction by well under a thousandth of a radian, and the facet point lies at most
/// r(1 − cos 1.4°) = 3e-4 inside the sphere, which moves L by less than 1e-4: N·L is off by
/// at most about 2e-3 (measured: 6.9e-4 for both engines). Flat facets are off by up to
/// Kd·sin 1.4° ≈ 0.02 at their edges, far above it.
const SPHERE_BOUND: f32 = 2e-3;

#[test]
fn tessellated_sphere_with_vertex_normals_shades_like_the_analytic_sphere() {
    let smooth = sphere_scene(true);
    for engine in [Engine::Reference, Engine::packet()] {
        let out = lancer::render(&smooth, engine, &|_| {}).unwrap();
        let (worst, compared) = analytic_error(&smooth, &out.image);
        assert!(compared > 2000, "{compared} pixels compared");
        assert!(
            worst < SPHERE_BOUND,
            "{engine:?}: smooth shading off the analytic sphere by {worst}"
        );
        println!("{engine:?}: worst {worst:.2e} over {compared} pixels");
    }
    // The same comparison catches flat shading.
    let flat = sphere_scene(false);
    let out = lancer::render(&flat, Engine::Reference, &|_| {}).unwrap();
    let (worst, _) = analytic_error(&flat, &out.image);
    assert!(
        worst > 4.0 * SPHERE_BOUND,
        "flat shading off by only {worst}"
    );
}

#[test]
fn the_terminator_stays_smooth_on_a_coarse_sphere() {
    // A coarse sphere (12 × 24, facets of 15 degrees) lit from the side. Near the terminator
    // the shading normal faces the light where the facet does not: cutting the light there
    // (pbrt's rule: light from behind the geometric surface counts for nothing) blacks out
    // whole facets, and shadow rays leaving the flat facet hit its neighbours. lancer lets
    // the shadow ray decide and starts it from the point moved out of the facet (Hanika's
    // terminator fix): pixels with analytic N·L between 0.1 and 0.3 must not be black.
    // (Measured on this scene: the hard cut blacks 4 of them, the unmoved origin 2.)
    let mut s = sphere_scene(true);
    let tris = uv_sphere(Vec3::ZERO, 1.0, 12, 24);
    s.normals = tris.iter().map(|t| t.map(|v| v.normalize())).collect();
    s.triangle_material = vec![0; tris.len()];
    s.triangles = tris;
    s.lights[0].position = Vec3::new(6.0, 0.5, 0.0);
    for engine in [Engine::Reference, Engine::packet()] {
        let out = lancer::render(&s, engine, &|_| {}).unwrap();
        let (mut band, mut black) = (0, 0);
        for (i, n_dot_l) in analytic_n_dot_l(&s, s.lights[0].position, 0.9) {
            if (0.1..0.3).contains(&n_dot_l) {
                band += 1;
                black += (out.image.pixels[i].x < 0.01) as usize;
            }
        }
        assert!(band > 100, "{band}");
        assert_eq!(
            black, 0,
            "{engine:?}: {black} of {band} terminator pixels shadowed"
        );
    }
}

/// A cube (`scenes/shapes/cube.obj`) on its own, smoothed at `smooth` degrees (none: flat).
fn cube_scene(dir: &std::path::Path, smooth: Option<f64>) -> Scene {
    let cube = repo("scenes/shapes/cube.obj");
    let key = smooth.map_or(String::new(), |a| format!("smooth = {a}\n"));
    let text = format!(
        "[camera]\neye = [1.6, 1.3, 2.2]\nlook_at = [0, 0, 0]\nvfov = 40\n\
         [render]\nwidth = 80\nheight = 80\nmax_depth = 0\n\
         [[light]]\nposition = [2, 3, 4]\ncolor = [1, 1, 1]\n\
         [[mesh]]\nfile = {:?}\nrotate = [0, 20, 0]\n{key}material = \"red\"\n\
         [material.red]\nKd = [0.8, 0.2, 0.1]\nillum = 1\n",
        cube.display().to_string()
    );
    let path = dir.join("cube.toml");
    std::fs::write(&path, text).unwrap();
    Scene::load(&path).unwrap()
}

/// Largest per-channel difference of two images, in linear units.
fn max_difference(a: &Image, b: &Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn a_crease_angle_keeps_a_cube_sharp() {
    let dir = tempfile::tempdir().unwrap();
    let flat = cube_scene(dir.path(), None);
    let sharp = cube_scene(dir.path(), Some(30.0));
    let round = cube_scene(dir.path(), Some(100.0));
    assert!(flat.normals.is_empty());
    assert_eq!(sharp.normals.len(), 12);
    for engine in [Engine::Reference, Engine::packet()] {
        let render = |s: &Scene| lancer::render(s, engine, &|_| {}).unwrap().image;
        let (f, s, r) = (render(&flat), render(&sharp), render(&round));
        // At 30 degrees every corner normal is its face's (rounded to f32 once): the image is
        // the flat one to rounding.
        let sharp_off = max_difference(&f, &s);
        assert!(
            sharp_off < 1e-5,
            "{engine:?}: 30 degrees differs from flat by {sharp_off}"
        );
        // At 100 degrees the faces meet in rounded corners: the shading varies across a face.
        let round_off = max_difference(&f, &r);
        assert!(
            round_off > 0.1,
            "{engine:?}: 100 degrees differs by only {round_off}"
        );
    }
    // Out of range: an error naming the key.
    let text = format!(
        "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nvfov = 40\n[[mesh]]\nfile = {:?}\nsmooth = 200\n",
        repo("scenes/shapes/cube.obj").display().to_string()
    );
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let err = Scene::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("mesh[0].smooth") && err.contains("180"),
        "{err}"
    );
}

#[test]
fn file_normals_shade_smooth_in_both_engines_alike() {
    // The shipped smooth scene's spheres carry the OBJ's vertex normals.
    let scene = Scene::load(&repo("scenes/smooth.toml")).unwrap();
    let with_normals = scene
        .normals
        .iter()
        .filter(|n| !lancer::scene::normals::is_flat(n))
        .count();
    // Three spheres of 528 triangles from the file, two cubes of 12 smoothed.
    assert_eq!(with_normals, 3 * 528 + 2 * 12, "{with_normals}");
    let mut small = scene.clone();
    small.settings.width = 320;
    small.settings.height = 180;
    let a = lancer::render(&small, Engine::Reference, &|_| {}).unwrap();
    let b = lancer::render(&small, Engine::packet(), &|_| {}).unwrap();
    let differ = a
        .image
        .pixels
        .iter()
        .zip(&b.image.pixels)
        .filter(|(p, q)| (**p - **q).abs().max_element() > 2.0 / 255.0)
        .count();
    // As in `tests/packet_vs_reference.rs`: f32 against f64 barycentrics and normals move
    // colours by about 1e-6; only rays that meet different triangles at shared edges (and then
    // reflect or refract differently) may differ more: at most 0.05 % of the pixels.
    assert!(
        differ * 2000 <= a.image.pixels.len(),
        "{differ} pixels differ"
    );
}
