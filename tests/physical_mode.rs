//! Physical mode: one energy-conserving BSDF per material kind (README, "Physical mode"),
//! checked by a furnace per kind in both engines, by the highlight rules under a point light,
//! by finite images for any exponent, and by the loader's scaling of reflectances above 1.
//!
//! The furnace: the camera inside a closed sphere whose surface emits Ke = 1 and reflects with
//! albedo a, no lights, rendered to depth D with one inter-reflection ray per hit (path
//! tracing): each level adds a^k, so the pixels average Σ_{k=0..D} a^k, which is D + 1 for
//! a = 1 (the largest reflectances the loader accepts). Where the albedo depends on the
//! direction (a Phong lobe loses what falls below the surface), the series of its largest
//! albedo bounds the result from above. Tolerances are statistical: four standard errors of
//! the image mean (from the spread of its independent pixels) plus 1e-3 for f32 sums.

mod common;

use common::{camera, material, quad, scene, settings};
use glam::Vec3;
use lancer::scene::{Material, MaterialKind, PointLight, Scene, procedural::uv_sphere};
use lancer::{Engine, Image};

const DEPTH: u32 = 6;

fn render(scene: &Scene, engine: Engine) -> Image {
    lancer::render(scene, engine, &|_| {}).unwrap().image
}

/// Mean of the image's red channel and its standard error (pixels are independent samples).
fn mean_and_error(image: &Image) -> (f64, f64) {
    let v: Vec<f64> = image.pixels.iter().map(|p| p.x as f64).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The camera inside a closed sphere of material `m` emitting 1, physical mode, path traced.
fn furnace(mut m: Material) -> Scene {
    m.ke = Vec3::ONE;
    let mut s = scene(
        vec![(uv_sphere(Vec3::ZERO, 1.0, 24, 48), 0)],
        vec![m],
        vec![],
        camera([0.0, 0.0, 0.3], [0.0, 0.0, -1.0], 90.0),
        settings(16, 16, DEPTH),
    );
    s.settings.physical = true;
    s.settings.background = Vec3::ZERO;
    s.settings.gi_samples = 1;
    s.settings.gi_depth = DEPTH;
    s.settings.glossy_samples = 1;
    s.settings.glossy_depth = DEPTH;
    s.settings.spp = 16;
    s
}

/// Renders `m`'s furnace in both engines and checks the mean against [lo, hi].
fn check_furnace(what: &str, m: Material, lo: f64, hi: f64) {
    let s = furnace(m);
    for engine in [Engine::packet(), Engine::Reference] {
        let (mean, se) = mean_and_error(&render(&s, engine));
        let slack = 4.0 * se + 1e-3;
        println!("{what}, {engine:?}: {mean:.4} ± {se:.4} (expected {lo:.4}..{hi:.4})");
        assert!(
            mean <= hi + slack && mean >= lo - slack,
            "{what}, {engine:?}: furnace mean {mean} ± {se}, expected {lo}..{hi}"
        );
    }
}

fn series(a: f64) -> f64 {
    (0..=DEPTH).map(|k| a.powi(k as i32)).sum()
}

fn kind(kind: MaterialKind, kd: f32, ks: f32, ns: f32) -> Material {
    material("furnace", kind, Vec3::splat(kd), Vec3::splat(ks), ns)
}

#[test]
fn diffuse_furnace_adds_one_per_bounce() {
    check_furnace(
        "diffuse Kd 1",
        kind(MaterialKind::Diffuse, 1.0, 0.0, 1.0),
        7.0,
        7.0,
    );
    let a = 0.6;
    check_furnace(
        "diffuse Kd 0.6",
        kind(MaterialKind::Diffuse, a as f32, 0.0, 1.0),
        series(a),
        series(a),
    );
}

/// Illum 0: no BSDF, Kd is the radiance seen (the furnace's Ke is not added to it): exactly
/// Kd, no bounce.
#[test]
fn constant_furnace_is_its_colour() {
    check_furnace(
        "constant Kd 0.7",
        kind(MaterialKind::Constant, 0.7, 0.0, 1.0),
        0.7,
        0.7,
    );
}

/// Illum 3: Kd/π + Ks·δ(mirror), no highlight: albedo Kd + Ks exactly.
#[test]
fn mirror_furnace_is_kd_plus_ks() {
    check_furnace(
        "mirror 0.5 + 0.5",
        kind(MaterialKind::Mirror, 0.5, 0.5, 500.0),
        7.0,
        7.0,
    );
}

/// Illum 2: Kd/π + Ks·Phong lobe, the lobe sampled by the inter-reflection rays too (without
/// it the furnace gave Σ Kd^k, 1.97 here). The lobe's part below the surface is lost, so the
/// albedo is below Kd + Ks = 1 at grazing angles; Ns = 50 keeps that loss small (6.95 of 7
/// measured): the lower bound is the series of albedo 0.985.
#[test]
fn phong_furnace_samples_its_lobe_and_never_gains() {
    check_furnace(
        "phong 0.5 + 0.5, Ns 50",
        kind(MaterialKind::Phong, 0.5, 0.5, 50.0),
        series(0.985),
        7.0,
    );
}

/// A glossy mirror: Kd/π + Ks·lobe sampled by the glossy rays, no highlight.
#[test]
fn glossy_furnace_never_gains() {
    let mut m = kind(MaterialKind::Mirror, 0.5, 0.5, 50.0);
    m.glossy = true;
    check_furnace("glossy 0.5 + 0.5, Ns 50", m, series(0.985), 7.0);
}

/// Illum 5: F·δ(mirror) + (1 − F)·Kd/π: albedo F + (1 − F)·Kd = 1 for Kd = 1 (before, the
/// diffuse part was added in full on top of F, and the furnace exceeded D + 1).
#[test]
fn fresnel_mirror_furnace_is_one_for_white() {
    let mut m = kind(MaterialKind::FresnelMirror, 1.0, 0.0, 1.0);
    m.ni = 1.5;
    check_furnace("fresnel mirror Kd 1", m, 7.0, 7.0);
}

/// Glass: F reflect, (1 − F)·Tf transmit, no diffuse part even with a Kd. A white furnace in
/// the usual sense: the background (radiance 1) all around a glass ball of Tf = 1; every
/// path ends on the background with its weight conserved, so the ball is invisible (of
/// radiance one) except for the weight still inside the ball at the last level: never more
/// than 1. Rays
/// that enter the faceted ball near its silhouette are trapped by total internal reflection
/// (a few dozen pixels here keep half their weight inside past depth 20), which the mean's
/// bound allows for.
#[test]
fn glass_white_furnace_is_invisible() {
    let mut m = kind(MaterialKind::Glass, 0.5, 0.5, 100.0);
    m.ni = 1.5;
    m.tf = Vec3::ONE;
    let mut s = scene(
        vec![(uv_sphere(Vec3::ZERO, 1.0, 32, 64), 0)],
        vec![m],
        vec![],
        camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 40.0),
        settings(24, 24, 20),
    );
    s.settings.physical = true;
    s.settings.background = Vec3::ONE;
    s.settings.gi_samples = 1;
    s.settings.gi_depth = 20;
    for engine in [Engine::packet(), Engine::Reference] {
        let image = render(&s, engine);
        let max = image
            .pixels
            .iter()
            .map(|p| p.max_element())
            .fold(0.0, f32::max);
        let (mean, _) = mean_and_error(&image);
        println!("glass white furnace, {engine:?}: mean {mean:.5}, max {max:.6}");
        assert!(max <= 1.0 + 1e-5, "{engine:?}: a pixel of {max} > 1");
        assert!(mean > 0.98, "{engine:?}: mean {mean} (0.985 measured)");
    }
}

/// A floor of material `m` under a point light, seen at `side` × `side` along the light's
/// mirror direction, depth 2.
fn lit_floor(m: Material, side: u32) -> Scene {
    scene(
        vec![(
            quad(Vec3::new(-5.0, 0.0, -5.0), Vec3::Z * 10.0, Vec3::X * 10.0).to_vec(),
            0,
        )],
        vec![m],
        vec![PointLight {
            position: Vec3::new(0.0, 2.0, -2.0),
            color: Vec3::splat(10.0),
        }],
        camera([0.0, 2.0, 2.0], [0.0, 0.0, 0.0], 30.0),
        settings(side, side, 2),
    )
}

/// Under a point light, seen along the light's mirror direction: physical mode's mirrors,
/// glossy mirrors, Fresnel mirrors and glass add no highlight (their rays are their specular
/// lobe: a point light is invisible in them), while a Phong surface shows its lobe. Before,
/// every one of them added the Phong highlight on top of its reflection.
#[test]
fn only_phong_has_a_highlight_in_physical_mode() {
    for (what, k, glossy, expect_light) in [
        ("mirror", MaterialKind::Mirror, false, false),
        ("glossy mirror", MaterialKind::Mirror, true, false),
        ("fresnel mirror", MaterialKind::FresnelMirror, false, false),
        ("glass", MaterialKind::Glass, false, false),
        ("phong", MaterialKind::Phong, false, true),
    ] {
        let mut m = material("shiny", k, Vec3::ZERO, Vec3::splat(0.9), 20.0);
        m.glossy = glossy;
        m.ni = 1.5;
        let mut s = lit_floor(m, 16);
        s.settings.physical = true;
        s.settings.background = Vec3::ZERO;
        for engine in [Engine::packet(), Engine::Reference] {
            let max = render(&s, engine)
                .pixels
                .iter()
                .map(|p| p.max_element())
                .fold(0.0, f32::max);
            assert_eq!(
                max > 0.0,
                expect_light,
                "{what}, {engine:?}: brightest pixel {max}"
            );
        }
    }
}

/// Any exponent gives a finite image, in both modes and both engines: the lobe's
/// normalisation (Ns + 1)/(2π) is finite up to the clamp at `MAX_NS`, R·V is kept at most 1
/// (its rounding above 1 raised to 1e20 was infinite) and the SIMD power's huge exponents are
/// clamped where the result is already 0 or 1.
#[test]
fn huge_exponents_give_finite_images() {
    for ns in [0.0, 1.0, 1e10, 1e20, 1e30] {
        for physical in [false, true] {
            let mut floor = material(
                "f",
                MaterialKind::Phong,
                Vec3::splat(0.5),
                Vec3::splat(0.5),
                ns,
            );
            floor.ks = Vec3::splat(0.5);
            let mut s = lit_floor(floor, 32);
            // A glossy mirror of the same exponent beside it (roughness down to the smallest
            // accepted value clamps to MAX_NS = 1e30, the last exponent here).
            let mut glossy = s.materials[0].clone();
            (glossy.kind, glossy.glossy) = (MaterialKind::Mirror, true);
            s.materials.push(glossy);
            let wall = quad(Vec3::new(-5.0, 0.0, -5.0), Vec3::X * 10.0, Vec3::Y * 10.0);
            s.triangles.extend(wall);
            s.triangle_material.extend([1, 1]);
            s.settings.physical = physical;
            s.settings.gi_samples = 1;
            for engine in [Engine::packet(), Engine::Reference] {
                let image = render(&s, engine);
                assert!(
                    image.pixels.iter().all(|p| p.is_finite()),
                    "Ns {ns}, physical {physical}, {engine:?}: a pixel is not finite"
                );
            }
        }
    }
}

/// The loader scales reflectances that would create energy, in physical mode only, and says so.
#[test]
fn loader_scales_reflectances_above_one_in_physical_mode() {
    let dir = std::env::temp_dir().join(format!("lancer-physical-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        common::repo("scenes/seed-room.obj"),
        dir.join("seed-room.obj"),
    )
    .unwrap();
    std::fs::copy(
        common::repo("scenes/seed-room.mtl"),
        dir.join("seed-room.mtl"),
    )
    .unwrap();
    for physical in [true, false] {
        let path = dir.join(format!("scene-{physical}.toml"));
        std::fs::write(
            &path,
            format!(
                "[camera]\neye = [0.0, 2.6, 4.6]\nlook_at = [0.0, 1.4, -5.0]\nvfov = 60.0\n\
                 [render]\nphysical = {physical}\n[[mesh]]\nfile = \"seed-room.obj\"\n\
                 [material.orange]\nKd = [0.9, 0.5, 0.1]\nKs = [0.3, 0.3, 0.3]\n"
            ),
        )
        .unwrap();
        let s = Scene::load(&path).unwrap();
        let orange = s.materials.iter().find(|m| m.name == "orange").unwrap();
        let warned = s
            .warnings
            .iter()
            .any(|w| w.contains("'orange'") && w.contains("scaled"));
        if physical {
            assert!(warned, "{:?}", s.warnings);
            // Kd + Ks was 1.2 in red: both scaled by 1/1.2.
            assert!(((orange.kd + orange.ks).max_element() - 1.0).abs() < 1e-6);
            assert!((orange.kd.x / orange.kd.y - 0.9 / 0.5).abs() < 1e-5);
        } else {
            assert!(!warned, "{:?}", s.warnings);
            assert_eq!(orange.kd, Vec3::new(0.9, 0.5, 0.1));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
