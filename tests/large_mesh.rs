//! The reference on a generated mesh of about a million triangles: the BVH path of the oracle
//! must find exactly the pixels an analytic sphere predicts. (Its speed is recorded in PERF.md
//! by the `reference` benchmark; tests make no timing assertions.)

mod common;

use std::time::Instant;

use common::*;
use glam::Vec3;
use lancer::scene::MaterialKind;
use lancer::scene::procedural::{uv_sphere, uv_sphere_inner_radius};

/// The sphere `tris`, grey Phong, one light, seen by `cam` at `side` x `side`, depth 0.
fn sphere_scene(
    tris: Vec<[Vec3; 3]>,
    cam: lancer::scene::Camera,
    side: u32,
) -> lancer::scene::Scene {
    scene(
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
        settings(side, side, 0),
    )
}

#[test]
fn million_triangle_sphere_matches_the_analytic_silhouette() {
    let (rings, segments, radius) = (500u32, 1000u32, 1.0f32);
    let tris = uv_sphere(Vec3::ZERO, radius, rings, segments);
    assert!(tris.len() > 990_000, "{}", tris.len());
    let cam = camera([0.0, 0.5, 3.2], [0.0, 0.0, 0.0], 45.0);
    let sc = sphere_scene(tris, cam, 320);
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

/// The packet engine on the same million-triangle sphere at 640 x 640: no crack pixel (every
/// pixel the inscribed sphere covers hits, none outside the sphere does), and on a sample of
/// pixels the reference sees the same triangle and the same 8-bit colour (within 2 levels: f32
/// against f64), apart from rays that pass within rounding of an edge between two triangles.
#[test]
fn million_triangle_sphere_packet_engine_has_no_cracks_and_matches_the_reference() {
    use lancer::film::encode_srgb8;
    use lancer::render::reference::Reference;
    use lancer::render::wavefront::{PacketOptions, Prepared, primary_hits};

    let (rings, segments, radius) = (500u32, 1000u32, 1.0f32);
    let cam = camera([0.0, 0.5, 3.2], [0.0, 0.0, 0.0], 45.0);
    let sc = sphere_scene(uv_sphere(Vec3::ZERO, radius, rings, segments), cam, 640);
    let out = lancer::render(&sc, lancer::Engine::packet(), &|_| {}).unwrap();
    println!(
        "packet engine, {} triangles, 640x640: build {:.0} ms, render {:.0} ms",
        sc.triangles.len(),
        out.build_ms,
        out.render_ms
    );
    let inner = uv_sphere_inner_radius(radius, rings, segments);
    let background = sc.settings.background;
    let mut wrong = 0;
    for y in 0..640 {
        for x in 0..640 {
            let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 640, 640);
            let closest = (cam.eye - d * cam.eye.dot(d)).length();
            let hit = out.image.get(x, y) != background;
            if (closest < inner * (1.0 - 1e-6) && !hit)
                || (closest > radius as f64 * (1.0 + 1e-6) && hit)
            {
                wrong += 1;
            }
        }
    }
    assert_eq!(wrong, 0, "crack or halo pixels");

    let prep = Prepared::new(&sc, PacketOptions::default());
    let hits = primary_hits(&prep);
    let oracle = Reference::new(&sc);
    let (mut sampled, mut same_triangle, mut worst) = (0, 0, 0u8);
    for k in 0..2500u32 {
        // A scattered sample of pixels: a multiplicative hash of k.
        let i = (k.wrapping_mul(2_654_435_761) % (640 * 640)) as usize;
        let (x, y) = (i as u32 % 640, i as u32 / 640);
        let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 640, 640);
        let Some((_, tri)) = oracle.closest(cam.eye, d) else {
            continue;
        };
        sampled += 1;
        if hits[i].0 as usize != tri {
            continue;
        }
        same_triangle += 1;
        let want = oracle
            .trace(cam.eye, d, 0, &mut lancer::RayCounts::default())
            .as_vec3();
        let got = out.image.get(x, y);
        for c in 0..3 {
            worst = worst.max(encode_srgb8(want[c]).abs_diff(encode_srgb8(got[c])));
        }
    }
    println!(
        "{sampled} sampled pixels on the sphere, {same_triangle} on the same triangle, worst difference {worst} levels"
    );
    assert!(sampled > 500);
    assert!(
        same_triangle * 1000 >= sampled * 995,
        "{same_triangle} of {sampled}"
    );
    assert!(worst <= 2);
}

/// `render_owned` (what the command line calls: the scene's triangle list is consumed by the
/// build) renders exactly the image of `render_with` on a borrowed scene, for a large mesh
/// (computed normals, leaves of 4, the list converted block by block) and for the seed room.
#[test]
fn owned_render_equals_borrowed_render() {
    let cam = camera([0.0, 0.5, 3.2], [0.0, 0.0, 0.0], 45.0);
    let large = sphere_scene(uv_sphere(Vec3::ZERO, 1.0, 200, 250), cam, 128);
    assert!(large.triangles.len() > lancer::accel::LARGE_SCENE);
    let mut room = lancer::Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (room.settings.width, room.settings.height) = (96, 96);
    for sc in [large, room] {
        let options = lancer::render::RenderOptions::default();
        let borrowed =
            lancer::render_with(&sc, lancer::Engine::packet(), options, &|_| {}).unwrap();
        let owned = lancer::render_owned(sc, lancer::Engine::packet(), options, &|_| {}).unwrap();
        assert_eq!(borrowed.image.pixels, owned.image.pixels);
        assert_eq!(borrowed.rays, owned.rays);
        assert_eq!(borrowed.accel_bytes, owned.accel_bytes);
    }
}

/// A large scene's mirror and glass batches are regrouped by direction octant before tracing
/// (`--no-regroup` keeps spawn order): the same rays, and the same image to the 8-bit level
/// (only the order in which a pixel's contributions are summed differs).
#[test]
fn regrouped_whitted_batches_render_the_same_image() {
    use lancer::render::wavefront::PacketOptions;
    let mut room = lancer::Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (room.settings.width, room.settings.height) = (128, 128);
    // A mirror ball of 100 k triangles in the room: its reflections scatter.
    let ball = uv_sphere(Vec3::new(1.2, 0.8, 0.5), 0.6, 200, 250);
    let id = room.materials.len() as u32;
    room.materials.push(material(
        "ball",
        MaterialKind::Mirror,
        Vec3::splat(0.1),
        Vec3::splat(0.8),
        100.0,
    ));
    room.triangle_material
        .extend(std::iter::repeat_n(id, ball.len()));
    room.triangles.extend(ball);
    assert!(room.triangles.len() > lancer::accel::LARGE_SCENE);
    let render = |regroup| {
        let options = PacketOptions {
            regroup,
            ..PacketOptions::default()
        };
        lancer::render(&room, lancer::Engine::Packet(options), &|_| {}).unwrap()
    };
    let (regrouped, in_order) = (render(true), render(false));
    assert_eq!(regrouped.rays, in_order.rays);
    assert!(regrouped.rays.reflection > 0);
    let level = |v: f32| lancer::film::encode_srgb8(v);
    for (a, b) in regrouped.image.pixels.iter().zip(&in_order.image.pixels) {
        for c in 0..3 {
            assert_eq!(level(a[c]), level(b[c]), "{a} vs {b}");
        }
    }
}
