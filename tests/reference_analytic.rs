//! Analytic checks of the reference renderer: scenes simple enough that the exact pixel value
//! has a closed form, computed here independently of the renderer.
//!
//! Tolerance: the renderer works in f64 and stores f32 pixels, so a value matches its closed
//! form to f32 rounding (about 6e-8 relative); 1e-5 absolute leaves room for the different
//! order of operations and nothing else: any shading error would be far larger.

mod common;

use common::*;
use glam::{DVec3, Vec3};
use lancer::scene::{Camera, MaterialKind, PointLight};

const TOL: f64 = 1e-5;

fn assert_close(got: Vec3, want: DVec3, what: &str) {
    let err = (got.as_dvec3() - want).abs().max_element();
    assert!(err < TOL, "{what}: got {got}, want {want} (error {err:e})");
}

#[test]
fn lit_quad_matches_the_phong_closed_form() {
    let kd = Vec3::new(0.5, 0.4, 0.3);
    let ks = Vec3::splat(0.3);
    let ns = 20.0;
    let light = PointLight {
        position: Vec3::new(0.5, 1.0, 2.0),
        color: Vec3::new(0.6, 0.5, 0.4),
    };
    let ambient = Vec3::splat(0.1);
    let mut s = settings(64, 64, 0);
    s.ambient = ambient;
    let cam = camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 60.0);
    let plane = quad(Vec3::new(-4.0, -4.0, 0.0), Vec3::X * 8.0, Vec3::Y * 8.0).to_vec();
    let sc = scene(
        vec![(plane, 0)],
        vec![material("phong", MaterialKind::Phong, kd, ks, ns)],
        vec![light],
        cam,
        s,
    );
    let out = render_reference(&sc);
    assert_eq!(out.background_pixels, 0);
    let mut max_highlight = 0.0f64;
    for (x, y) in [
        (32, 32),
        (5, 5),
        (60, 3),
        (10, 50),
        (40, 20),
        (38, 18),
        (63, 63),
    ] {
        let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 64, 64);
        let t = -cam.eye.z / d.z;
        let p = cam.eye + d * t;
        let n = DVec3::Z;
        let l = (light.position.as_dvec3() - p).normalize();
        let n_dot_l = n.dot(l);
        let r = 2.0 * n_dot_l * n - l;
        let highlight = r.dot(-d).max(0.0).powf(ns as f64);
        max_highlight = max_highlight.max(highlight);
        let i = light.color.as_dvec3();
        let want = kd.as_dvec3() * ambient.as_dvec3()
            + kd.as_dvec3() * i * n_dot_l.max(0.0)
            + ks.as_dvec3() * i * highlight;
        assert_close(out.image.get(x, y), want, &format!("pixel ({x}, {y})"));
    }
    // The chosen pixels include a real highlight, so the specular term is checked too.
    assert!(
        max_highlight > 0.1,
        "no pixel sampled the highlight: {max_highlight}"
    );
}

#[test]
fn mirror_shows_the_wall_times_ks() {
    let ks = Vec3::new(0.8, 0.6, 0.4);
    let wall = Vec3::new(0.2, 0.5, 0.9);
    let mirror = quad(Vec3::new(-10.0, -10.0, 0.0), Vec3::X * 20.0, Vec3::Y * 20.0).to_vec();
    let back = quad(
        Vec3::new(-50.0, -50.0, 5.0),
        Vec3::Y * 100.0,
        Vec3::X * 100.0,
    )
    .to_vec();
    let make = |depth| {
        scene(
            vec![(mirror.clone(), 0), (back.clone(), 1)],
            vec![
                material("mirror", MaterialKind::Mirror, Vec3::ZERO, ks, 100.0),
                material("wall", MaterialKind::Constant, wall, Vec3::ZERO, 1.0),
            ],
            vec![],
            camera([0.0, 0.0, 2.0], [0.0, 0.0, 0.0], 30.0),
            settings(16, 16, depth),
        )
    };
    let out = render_reference(&make(1));
    for p in &out.image.pixels {
        assert_close(*p, (ks * wall).as_dvec3(), "mirror pixel");
    }
    assert_eq!(out.rays.reflection, 256);
    // At depth 0 no reflected ray is spawned: the black mirror shows.
    let flat = render_reference(&make(0));
    assert!(flat.image.pixels.iter().all(|p| *p == Vec3::ZERO));
    assert_eq!(flat.rays.reflection, 0);
}

/// A 1x1 image whose only ray is the camera's forward axis.
fn single_ray_camera(eye: DVec3, dir: DVec3, up: DVec3) -> Camera {
    Camera::new(eye, eye + dir, up, 10.0).unwrap()
}

#[test]
fn glass_at_normal_incidence_reflects_four_percent() {
    let tf = Vec3::new(0.9, 0.8, 0.7);
    let (front, behind) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
    let mut glass = material("glass", MaterialKind::Glass, Vec3::ZERO, Vec3::ZERO, 1.0);
    glass.ni = 1.5;
    glass.tf = tf;
    let sheet = quad(Vec3::new(-1.0, -1.0, 0.0), Vec3::X * 2.0, Vec3::Y * 2.0).to_vec();
    let wall_behind_camera =
        quad(Vec3::new(-9.0, -9.0, 5.0), Vec3::Y * 18.0, Vec3::X * 18.0).to_vec();
    let wall_behind_glass =
        quad(Vec3::new(-9.0, -9.0, -3.0), Vec3::X * 18.0, Vec3::Y * 18.0).to_vec();
    let sc = scene(
        vec![(sheet, 0), (wall_behind_camera, 1), (wall_behind_glass, 2)],
        vec![
            glass,
            material("front", MaterialKind::Constant, front, Vec3::ZERO, 1.0),
            material("behind", MaterialKind::Constant, behind, Vec3::ZERO, 1.0),
        ],
        vec![],
        single_ray_camera(DVec3::new(0.0, 0.0, 2.0), DVec3::NEG_Z, DVec3::Y),
        settings(1, 1, 1),
    );
    let out = render_reference(&sc);
    // ((1.5 - 1) / (1.5 + 1))^2 = 0.04 reflected, 0.96 transmitted and filtered by Tf.
    let want = 0.04 * front.as_dvec3() + 0.96 * tf.as_dvec3() * behind.as_dvec3();
    assert_close(out.image.pixels[0], want, "normal incidence");
    assert_eq!((out.rays.reflection, out.rays.refraction), (1, 1));
}

/// The glass sheet of `common::glass_sheet_from_inside` at `theta_deg`, rendered by the
/// reference, with its two plane colours.
fn sheet_from_inside(theta_deg: f64) -> (Vec3, Vec3, lancer::RenderOutput) {
    let (below, above) = (Vec3::new(1.0, 0.5, 0.0), Vec3::new(0.0, 0.25, 1.0));
    let sc = glass_sheet_from_inside(theta_deg.to_radians(), below, above, 1);
    (below, above, render_reference(&sc))
}

#[test]
fn total_internal_reflection_past_the_critical_angle() {
    let critical = (1.0f64 / 1.5).asin().to_degrees(); // 41.81 degrees
    let (below, _, out) = sheet_from_inside(critical + 1.0);
    assert_close(
        out.image.pixels[0],
        below.as_dvec3(),
        "past the critical angle",
    );
    assert_eq!(
        out.rays.refraction, 0,
        "no refracted ray under total internal reflection"
    );

    // Below the critical angle the split follows the exact Fresnel equations.
    let theta = 30.0f64.to_radians();
    let (below, above, out) = sheet_from_inside(30.0);
    let (n1, n2) = (1.5, 1.0);
    let cos_i = theta.cos();
    let cos_t = (1.0 - (n1 / n2 * theta.sin()).powi(2)).sqrt();
    let rs = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)).powi(2);
    let rp = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)).powi(2);
    let f = 0.5 * (rs + rp);
    let want = f * below.as_dvec3() + (1.0 - f) * above.as_dvec3();
    assert_close(out.image.pixels[0], want, "below the critical angle");
}

/// Walls of constant colours around a region, plus (optionally) a glass slab of index 1 in it.
fn slab_scene(with_slab: bool, lit: bool) -> lancer::Scene {
    let colours = [
        Vec3::new(0.8, 0.2, 0.2),
        Vec3::new(0.2, 0.8, 0.2),
        Vec3::new(0.2, 0.2, 0.8),
    ];
    let mut materials: Vec<_> = colours
        .iter()
        .enumerate()
        .map(|(i, c)| {
            material(
                &format!("c{i}"),
                MaterialKind::Constant,
                *c,
                Vec3::ZERO,
                1.0,
            )
        })
        .collect();
    let mut glass = material(
        "glass",
        MaterialKind::Glass,
        Vec3::ZERO,
        Vec3::splat(0.1),
        50.0,
    );
    glass.ni = 1.0;
    materials.push(glass);
    let mut objects = vec![
        (
            quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::Z * 8.0, Vec3::X * 8.0).to_vec(),
            0,
        ),
        (
            quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::X * 8.0, Vec3::Y * 8.0).to_vec(),
            1,
        ),
        (
            quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::Y * 8.0, Vec3::Z * 8.0).to_vec(),
            2,
        ),
    ];
    if with_slab {
        objects.push((
            cuboid(Vec3::new(-1.5, 0.3, -0.5), Vec3::new(1.0, 1.8, -0.2)),
            3,
        ));
    }
    let lights = if lit {
        vec![PointLight {
            position: Vec3::new(1.0, 3.0, 4.0),
            color: Vec3::ONE,
        }]
    } else {
        vec![]
    };
    scene(
        objects,
        materials,
        lights,
        camera([0.5, 1.2, 4.0], [0.0, 1.0, -1.0], 50.0),
        settings(96, 64, 6),
    )
}

#[test]
fn glass_of_index_one_is_invisible_apart_from_its_highlight() {
    // Both engines: the packet engine's f32 path must keep the slab invisible too.
    for engine in [lancer::Engine::Reference, lancer::Engine::packet()] {
        let render = |sc: &lancer::Scene| lancer::render(sc, engine, &|_| {}).unwrap();
        let bare = render(&slab_scene(false, false));
        // Without lights there is no highlight: the slab must vanish. Rays through it are moved
        // by the spawn offset only (micrometres), so they hit the same constant walls.
        let dark = render(&slab_scene(true, false));
        assert!(
            dark.rays.refraction > 500,
            "the slab is in view: {:?}",
            dark.rays
        );
        assert_eq!(
            dark.rays.reflection, 0,
            "F = 0 at index 1: no reflected ray"
        );
        for (a, b) in bare.image.pixels.iter().zip(&dark.image.pixels) {
            assert!(
                (*a - *b).abs().max_element() < 1e-6,
                "{engine:?}: {a} vs {b}"
            );
        }
        // With a light, the slab may only add its highlight: nothing gets darker, and only
        // pixels that see the slab (the highlight lies on its faces) change.
        let lit_scene = slab_scene(true, true);
        let lit = render(&lit_scene);
        let oracle = lancer::render::reference::Reference::new(&lit_scene);
        let cam = lit_scene.camera;
        let (w, h) = (lit_scene.settings.width, lit_scene.settings.height);
        let mut changed = 0;
        for y in 0..h {
            for x in 0..w {
                let (a, b) = (bare.image.get(x, y), lit.image.get(x, y));
                assert!(
                    (b - a).min_element() > -1e-6,
                    "{engine:?}: {a} -> {b}: the slab darkened a pixel"
                );
                if (b - a).max_element() > 1e-6 {
                    changed += 1;
                    let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, w, h);
                    let (_, tri) = oracle.closest(cam.eye, d).unwrap();
                    assert!(
                        tri >= 6,
                        "{engine:?}: pixel ({x}, {y}) changed but does not see the slab"
                    );
                }
            }
        }
        println!("{engine:?}: pixels brightened by the slab's highlight: {changed}");
        assert!(changed > 0, "the highlight is in view");
    }
}
