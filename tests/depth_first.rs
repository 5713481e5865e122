//! The packet engine's two orders against each other: depth first (`TraceOrder::DepthFirst`)
//! and level by level (the default). Both trace the same rays through the same kernels and
//! shade each lane by the same operations, so the checks are strict: the same ray counts,
//! background pixels and path signatures (which name every ray's nearest triangle and every
//! shadow ray's answer, pixel by pixel), and the same colours but for the order in which a
//! pixel's terms are summed. That order differs only where a pixel's ray tree branches (glass:
//! depth first sums the reflection's subtree before the refraction's, level order sums level
//! by level), so a colour may move by a few f32 roundings of its size: the bound below is
//! 1e-6 relative (8 ulps), and the 8-bit images may differ by one level in at most 0.01 % of
//! the pixels. (Ties between two triangles at one distance could also resolve otherwise in
//! packets holding other lanes; the path signatures would show such a pixel.)

mod common;

use common::{material, repo};
use glam::Vec3;
use lancer::render::RenderOptions;
use lancer::render::wavefront::{PacketOptions, TraceOrder};
use lancer::scene::procedural::uv_sphere;
use lancer::scene::{MaterialKind, Scene};
use lancer::{Engine, film::encode_srgb8};

fn render(scene: &Scene, order: TraceOrder) -> lancer::RenderOutput {
    let options = PacketOptions {
        order,
        ..PacketOptions::default()
    };
    let paths = RenderOptions {
        record_paths: true,
        ..Default::default()
    };
    lancer::render_with(scene, Engine::Packet(options), paths, &|_| {}).unwrap()
}

/// Renders `scene` in both orders and checks the bounds above; returns how many pixels differ
/// at all in f32.
fn orders_agree(name: &str, scene: &Scene) -> usize {
    let (depth, level) = (
        render(scene, TraceOrder::DepthFirst),
        render(scene, TraceOrder::Level),
    );
    assert_eq!(depth.rays, level.rays, "{name}: ray counts");
    assert_eq!(depth.background_pixels, level.background_pixels, "{name}");
    assert!(
        depth.path_signatures == level.path_signatures,
        "{name}: some ray met another triangle or shadow answer"
    );
    let (mut differ, mut levels) = (0, 0);
    for (a, b) in depth.image.pixels.iter().zip(&level.image.pixels) {
        if a != b {
            differ += 1;
        }
        for c in 0..3 {
            let bound = 1e-6 * a[c].abs().max(1.0);
            assert!((a[c] - b[c]).abs() <= bound, "{name}: {a} vs {b}");
        }
        if (0..3).any(|c| encode_srgb8(a[c]) != encode_srgb8(b[c])) {
            levels += 1;
        }
    }
    let pixels = depth.image.pixels.len();
    println!("{name}: {differ} of {pixels} pixels differ in f32, {levels} in 8 bits");
    assert!(
        levels * 10_000 <= pixels,
        "{name}: {levels} pixels differ in 8 bits"
    );
    differ
}

#[test]
fn seed_room_and_flat_scenes_trace_alike_in_both_orders() {
    let mut seed = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (seed.settings.width, seed.settings.height) = (360, 360);
    // The glass cube's pixels branch, so some sums do come in another order: the check is
    // not vacuous.
    assert!(orders_agree("seed room 360x360 depth 15", &seed) > 0);
    for name in [
        "materials.toml",
        "cornell-box.toml",
        "cornell-box-physical.toml",
    ] {
        let scene = Scene::load(&repo("scenes").join(name)).unwrap();
        orders_agree(name, &scene);
    }
    // Depth 40: the glass cube's trees branch into packets of few live lanes, which the
    // depth-first order hands to level-order batches (`depth_first::defer`).
    let mut deep = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (
        deep.settings.width,
        deep.settings.height,
        deep.settings.max_depth,
    ) = (96, 96, 40);
    orders_agree("seed room 96x96 depth 40", &deep);
    let mut supersampled = Scene::load(&repo("scenes/materials.toml")).unwrap();
    supersampled.settings.spp = 4;
    orders_agree("materials, 4 samples per pixel", &supersampled);
}

/// A large scene (edge normals, a split tree and split shadow trees): the seed room with a
/// glass ball and a mirror ball of 50 k triangles each.
#[test]
fn large_scene_traces_alike_in_both_orders() {
    let mut room = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (room.settings.width, room.settings.height) = (160, 160);
    let balls = [
        (Vec3::new(1.2, 0.8, 0.5), MaterialKind::Glass),
        (Vec3::new(-1.5, 0.8, 1.0), MaterialKind::Mirror),
    ];
    for (centre, kind) in balls {
        let ball = uv_sphere(centre, 0.6, 160, 160);
        let id = room.materials.len() as u32;
        let mut m = material("ball", kind, Vec3::splat(0.1), Vec3::splat(0.8), 100.0);
        m.ni = 1.5;
        m.tf = Vec3::splat(0.9);
        room.materials.push(m);
        room.triangle_material
            .extend(std::iter::repeat_n(id, ball.len()));
        room.triangles.extend(ball);
    }
    assert!(room.triangles.len() > lancer::accel::LARGE_SCENE);
    orders_agree("seed room and two balls of 50 k triangles", &room);
}

/// Scenes the depth-first order does not serve (here shading normals) are traced level by
/// level whatever the option says: the two renders are identical.
#[test]
fn unserved_scenes_fall_back_to_level_order() {
    let scene = Scene::load(&repo("scenes/smooth.toml")).unwrap();
    let (depth, level) = (
        render(&scene, TraceOrder::DepthFirst),
        render(&scene, TraceOrder::Level),
    );
    assert_eq!(depth.rays, level.rays);
    assert!(depth.image.pixels == level.image.pixels);
}

/// Depth first with its own tile side (64) and with level order's (16): the same image to the
/// bit, the same rays and paths (the deferred rays of more camera packets are traced together;
/// each pixel's sums come in the same order).
#[test]
fn depth_first_does_not_depend_on_the_tile_side() {
    let mut scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (scene.settings.width, scene.settings.height) = (200, 150);
    let with_tile = |tile: Option<u32>| {
        let options = PacketOptions {
            order: TraceOrder::DepthFirst,
            tile,
            ..PacketOptions::default()
        };
        let paths = RenderOptions {
            record_paths: true,
            ..Default::default()
        };
        lancer::render_with(&scene, Engine::Packet(options), paths, &|_| {}).unwrap()
    };
    let (own, small) = (with_tile(None), with_tile(Some(16)));
    assert_eq!(own.rays, small.rays);
    assert!(own.path_signatures == small.path_signatures);
    assert!(own.image.pixels == small.image.pixels);
    assert!(own.rays.refraction > 0, "the glass cube must be in view");
}
