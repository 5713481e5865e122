//! The reference on a generated mesh of about a million triangles: the BVH path of the oracle
//! must find exactly the pixels an analytic sphere predicts. (Its speed is recorded in PERF.md
//! by the `reference` benchmark; tests make no timing assertions.)

mod common;

use std::time::Instant;

use common::*;
use glam::Vec3;
use lancer::scene::MaterialKind;
use lancer::scene::procedural::{uv_sphere, uv_sphere_inner_radius};

#[test]
fn million_triangle_sphere_matches_the_analytic_silhouette() {
    let (rings, segments, radius) = (500u32, 1000u32, 1.0f32);
    let tris = uv_sphere(Vec3::ZERO, radius, rings, segments);
    assert!(tris.len() > 990_000, "{}", tris.len());
    let cam = camera([0.0, 0.5, 3.2], [0.0, 0.0, 0.0], 45.0);
    let sc = scene(
        vec![(tris, 0)],
        vec![material(
            "grey",
            MaterialKind::Phong,
            Vec3::splat(0.6),
            Vec3::splat(0.3),
            30.0,
        )],
        vec![lancer::scene::PointLight {
            position: Vec3::new(2.0, 3.0, 4.0),
            color: Vec3::ONE,
        }],
        cam,
        settings(320, 320, 0),
    );
    let start = Instant::now();
    let out = render_reference(&sc);
    println!(
        "{} triangles, 320x320: build {:.0} ms, render {:.0} ms, wall {:.0} ms",
        sc.triangles.len(),
        out.build_ms,
        out.render_ms,
        start.elapsed().as_secs_f64() * 1e3
    );
    let inner = uv_sphere_inner_radius(radius, rings, segments);
    let (mut must_hit, mut must_miss, mut wrong) = (0, 0, 0);
    let background = sc.settings.background;
    for y in 0..320 {
        for x in 0..320 {
            let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 320, 320);
            // Distance from the centre to the ray's line.
            let closest = (cam.eye - d * cam.eye.dot(d)).length();
            let hit = out.image.get(x, y) != background;
            if closest < inner * (1.0 - 1e-6) {
                must_hit += 1;
                wrong += !hit as u32;
            } else if closest > radius as f64 * (1.0 + 1e-6) {
                must_miss += 1;
                wrong += hit as u32;
            }
        }
    }
    println!("{must_hit} pixels must hit, {must_miss} must miss, {wrong} wrong");
    assert!(must_hit > 10_000 && must_miss > 10_000);
    assert_eq!(wrong, 0);
    assert!(out.image.pixels.iter().all(|p| p.is_finite()));
}
