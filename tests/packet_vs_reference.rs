//! The packet engine against the reference, the oracle.
//!
//! Tolerance, and why: the packet engine works in f32, the reference in f64. Where both engines
//! hit the same triangles, colours agree to about 1e-6 relative, which flips an 8-bit value only
//! when it lies within that distance of a rounding boundary: at least 99.5 % of pixels must be
//! exactly equal in 8 bits and the rest within 2 levels. Where a ray passes within f32 rounding
//! of a triangle edge the engines may hit different triangles, and then the colours may differ
//! arbitrarily; those pixels are counted apart (by comparing primary hits) and may be at most
//! 0.05 % of the image.

mod common;

use common::repo;
use lancer::accel::NO_HIT;
use lancer::film::encode_srgb8;
use lancer::render::RenderOptions;
use lancer::render::reference::Reference;
use lancer::render::wavefront::{PacketOptions, PacketWidth, Prepared, TraceOrder, primary_hits};
use lancer::scene::Scene;
use lancer::{Engine, Image};

struct Agreement {
    pixels: usize,
    exact: usize,
    within2: usize,
    different_triangle: usize,
    worst: u8,
}

/// Compares 8-bit encodings pixel by pixel; pixels listed in `excluded` are counted apart.
fn agreement(a: &Image, b: &Image, excluded: &[bool]) -> Agreement {
    let mut r = Agreement {
        pixels: a.pixels.len(),
        exact: 0,
        within2: 0,
        different_triangle: 0,
        worst: 0,
    };
    for (i, (pa, pb)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        if excluded[i] {
            r.different_triangle += 1;
            continue;
        }
        let diff = (0..3)
            .map(|k| encode_srgb8(pa[k]).abs_diff(encode_srgb8(pb[k])))
            .max()
            .unwrap();
        r.worst = r.worst.max(diff);
        if diff == 0 {
            r.exact += 1;
        } else if diff <= 2 {
            r.within2 += 1;
        }
    }
    r
}

/// Primary hits of both engines at every pixel centre: the packet engine's must equal the
/// reference's (triangle, and t to f32 precision) except for ties between triangles sharing an
/// edge. Returns (pixels, pixels with a different triangle).
fn compare_primary_hits(scene: &Scene) -> (usize, usize) {
    let prep = Prepared::new(scene, PacketOptions::default());
    let packet = primary_hits(&prep);
    let oracle = Reference::new(scene);
    let s = &scene.settings;
    let mut different = 0;
    for y in 0..s.height {
        for x in 0..s.width {
            let d = scene
                .camera
                .direction(x as f64 + 0.5, y as f64 + 0.5, s.width, s.height);
            let (tri, t) = packet[(y * s.width + x) as usize];
            match oracle.closest(scene.camera.eye, d) {
                None => assert_eq!(
                    tri, NO_HIT,
                    "pixel ({x}, {y}): the packet engine hit, the reference missed"
                ),
                Some((t_ref, tri_ref)) => {
                    assert_ne!(tri, NO_HIT, "pixel ({x}, {y}): the packet engine missed");
                    let rel = (t as f64 - t_ref).abs() / t_ref;
                    assert!(rel < 1e-5, "pixel ({x}, {y}): t {t} vs {t_ref}");
                    if tri as usize != tri_ref {
                        different += 1;
                        let (a, b) = (scene.triangles[tri as usize], scene.triangles[tri_ref]);
                        let shared = a.iter().filter(|v| b.contains(v)).count();
                        assert!(
                            shared >= 2,
                            "pixel ({x}, {y}): triangles {tri} and {tri_ref} share no edge"
                        );
                    }
                }
            }
        }
    }
    (packet.len(), different)
}

fn check_scene(name: &str, scene: &Scene) {
    check_scene_with(name, scene, PacketOptions::default());
}

fn check_scene_with(name: &str, scene: &Scene, options: PacketOptions) {
    let paths = RenderOptions {
        record_paths: true,
        ..Default::default()
    };
    let reference = lancer::render_with(scene, Engine::Reference, paths, &|_| {}).unwrap();
    let packet = lancer::render_with(scene, Engine::Packet(options), paths, &|_| {}).unwrap();
    let (pr, pp) = (
        reference.path_signatures.unwrap(),
        packet.path_signatures.unwrap(),
    );
    let excluded: Vec<bool> = pr.iter().zip(&pp).map(|(a, b)| a != b).collect();
    let r = agreement(&reference.image, &packet.image, &excluded);
    let pct = |n: usize| 100.0 * n as f64 / r.pixels as f64;
    println!(
        "{name}: {} px; exact {:.3} %, within 2 levels {:.3} %, other {:.3} %, different triangles {:.3} % ({} px), worst {} levels; background {} vs {}; rays {:?} vs {:?}",
        r.pixels,
        pct(r.exact),
        pct(r.within2),
        pct(r.pixels - r.exact - r.within2 - r.different_triangle),
        pct(r.different_triangle),
        r.different_triangle,
        r.worst,
        reference.background_pixels,
        packet.background_pixels,
        reference.rays,
        packet.rays
    );
    assert!(pct(r.exact) >= 99.5, "{name}: too few exact pixels");
    assert_eq!(
        r.exact + r.within2 + r.different_triangle,
        r.pixels,
        "{name}: a pixel differs by more than 2 levels"
    );
    assert!(
        pct(r.different_triangle) <= 0.05,
        "{name}: too many pixels hit different triangles"
    );
    // A silhouette pixel can hit in one engine and miss in the other: such pixels are among
    // those with different paths.
    let bg_diff = reference
        .background_pixels
        .abs_diff(packet.background_pixels) as usize;
    assert!(
        bg_diff <= r.different_triangle,
        "{name}: background pixels differ"
    );
}

#[test]
fn seed_room_full_size_agrees() {
    let scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    check_scene("seed-room 1080x1080 depth 15", &scene);
}

#[test]
fn every_packet_width_agrees() {
    let mut scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    scene.settings.width = 400;
    scene.settings.height = 300;
    for width in [
        PacketWidth::Four,
        PacketWidth::Eight,
        PacketWidth::Sixteen,
        PacketWidth::ThirtyTwo,
    ] {
        let options = PacketOptions {
            lanes: width,
            ..PacketOptions::default()
        };
        check_scene_with(
            &format!("seed-room 400x300, {} lanes", width.lanes()),
            &scene,
            options,
        );
    }
}

#[test]
fn seed_room_primary_hits_agree() {
    let scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    let (pixels, different) = compare_primary_hits(&scene);
    println!(
        "seed room primary hits: {different} of {pixels} pixels on a different triangle (ties on shared edges)"
    );
    assert!(different * 10_000 < pixels, "{different}");
}

#[test]
fn every_scene_agrees() {
    let mut names: Vec<_> = std::fs::read_dir(repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        // The seed room has its own tests above.
        .filter(|p| !p.ends_with("seed-room.toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 2);
    for path in names {
        let mut scene = Scene::load(&path).unwrap();
        if path.ends_with("seed-room-physical.toml") {
            // 16 paths of 15 bounces per pixel at 540²: the reference alone would take minutes,
            // and a pixel whose 16 paths all agree on every triangle becomes rarer with each
            // path. 4 paths at 270² keep the check (and its 0.05 % bound) of the same kind.
            (
                scene.settings.width,
                scene.settings.height,
                scene.settings.spp,
            ) = (270, 270, 4);
        }
        if path.ends_with("seed-room-glossy.toml") {
            // 4 jittered reflection rays per glossy hit at 540² cost the f64 reference 52 s of
            // CI's time (session 10's Xeon). At 360² the same paths are traced per pixel, and
            // the bounds are fractions of the pixels, so the check keeps its kind.
            (scene.settings.width, scene.settings.height) = (360, 360);
        }
        check_scene(&path.file_name().unwrap().to_string_lossy(), &scene);
    }
}

/// Closed boxes on a floor, whose far sides the packet engine leaves out of each light's
/// occluder tree when the light is clear of them (`accel::solids`): lights beside the boxes,
/// a hair above one's top (closer to its plane than the offset bound: that box keeps every
/// face), and inside one (it keeps every face, and everything else is dark to that light).
#[test]
fn closed_boxes_shadow_as_in_the_reference() {
    use common::{camera, cuboid, material, quad, scene, settings};
    use glam::Vec3;
    use lancer::scene::{MaterialKind, PointLight};
    let floor = quad(
        Vec3::new(-4.0, 0.0, 4.0),
        Vec3::new(8.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -8.0),
    );
    let grey = Vec3::splat(0.7);
    let light = |p: [f32; 3]| PointLight {
        position: Vec3::from(p),
        color: Vec3::splat(0.5),
    };
    let mut rotated = cuboid(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.5, 0.5));
    // Rotated about y, so that its quads' fourth corners sit off their partners' planes by f32
    // rounding, as the seed room's cubes do.
    let (s, c) = 0.5f32.sin_cos();
    for v in rotated.iter_mut().flatten() {
        *v = Vec3::new(c * v.x + s * v.z + 1.2, v.y, -s * v.x + c * v.z - 0.3);
    }
    let objects = vec![
        (floor.to_vec(), 0),
        (
            cuboid(Vec3::new(-2.0, 0.0, -1.0), Vec3::new(-0.8, 1.0, 0.2)),
            1,
        ),
        (rotated, 1),
    ];
    let materials = vec![
        material("floor", MaterialKind::Phong, grey, Vec3::splat(0.2), 20.0),
        material(
            "box",
            MaterialKind::Phong,
            Vec3::new(0.8, 0.4, 0.1),
            Vec3::splat(0.3),
            40.0,
        ),
    ];
    let lights = vec![
        light([2.5, 3.0, 2.0]),
        light([-1.4, 1.0 + 1e-6, -0.4]),
        light([-1.0, 0.5, -0.5]),
        light([-3.0, 2.0, -2.5]),
    ];
    let scene = scene(
        objects,
        materials,
        lights,
        camera([0.5, 3.5, 5.0], [0.0, 0.5, 0.0], 50.0),
        settings(320, 240, 3),
    );
    check_scene("closed boxes on a floor, four lights", &scene);
}

/// The image must not depend on the number of threads (bit for bit), and the closed room must
/// show no background pixel whatever the tile size.
#[test]
fn seed_room_is_thread_count_invariant_and_closed_for_any_tile() {
    let mut scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    scene.settings.width = 360;
    scene.settings.height = 360;
    let render = |threads: usize, tile: u32| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let options = PacketOptions {
            tile: Some(tile),
            ..PacketOptions::default()
        };
        pool.install(|| lancer::render(&scene, Engine::Packet(options), &|_| {}).unwrap())
    };
    let one = render(1, 16);
    assert_eq!(one.background_pixels, 0);
    for threads in [2, 3] {
        let other = render(threads, 16);
        assert!(
            one.image == other.image,
            "{threads} threads changed the image"
        );
        assert_eq!(one.rays, other.rays);
    }
    for tile in [1, 3, 8, 13, 64, 360, 1000] {
        let out = render(2, tile);
        assert_eq!(out.background_pixels, 0, "tile {tile}");
        assert_eq!(out.rays.primary, 360 * 360, "tile {tile}");
    }
}

/// Several samples per pixel: both engines place them on the same lattice and average them.
#[test]
fn supersampled_render_agrees() {
    let mut scene = Scene::load(&repo("scenes/materials.toml")).unwrap();
    scene.settings.width = 160;
    scene.settings.height = 90;
    scene.settings.spp = 5;
    check_scene("materials 160x90, 5 samples per pixel", &scene);
}

/// Jittered samples depend only on (seed, pixel, sample): the same image on 1 and 2 threads,
/// another image with another seed, and at one sample per pixel the seed does not matter.
#[test]
fn sampling_is_deterministic_and_seeded() {
    let mut scene = Scene::load(&repo("scenes/materials.toml")).unwrap();
    scene.settings.width = 96;
    scene.settings.height = 54;
    scene.settings.spp = 4;
    let render = |scene: &Scene, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            lancer::render(scene, Engine::packet(), &|_| {})
                .unwrap()
                .image
        })
    };
    let a = render(&scene, 1);
    assert!(a == render(&scene, 2), "thread count changed the image");
    let mut other = scene.clone();
    other.settings.seed = 12345;
    assert!(a != render(&other, 2), "the seed changed nothing");
    let (mut one, mut one_seeded) = (scene.clone(), scene.clone());
    one.settings.spp = 1;
    one_seeded.settings.spp = 1;
    one_seeded.settings.seed = 99;
    assert!(
        render(&one, 2) == render(&one_seeded, 2),
        "one sample is the pixel centre"
    );
}

/// The packet engine traces each light's shadow rays only through the triangles that can block
/// that light (`accel::occluders`); the reference traces them through everything. A room with
/// a block on its floor and a slab leaning against the floor, lit from inside, from behind a
/// wall (the wall must block), from 1e-3 above the floor's and the block top's planes, and
/// low beside the slab: the images must agree as closely as everywhere else. (Not exactly in
/// a plane: there N·L = 0 and rounding decides which engine casts a shadow ray of zero weight,
/// which the path comparison would count although the colours agree.)
#[test]
fn shadows_through_occluder_subsets_agree() {
    use common::{camera, cuboid, material, quad, scene, settings};
    use glam::Vec3;
    use lancer::scene::{MaterialKind, PointLight};
    let room = cuboid(Vec3::new(-3.0, 0.0, -3.0), Vec3::new(3.0, 4.0, 3.0));
    let block = cuboid(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5));
    // Touches the floor along x = 1.5 and leans out over it, lit side facing down.
    let slab = quad(
        Vec3::new(1.5, 0.0, -1.0),
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(1.0, 1.0, 0.0),
    )
    .to_vec();
    let grey = material(
        "grey",
        MaterialKind::Phong,
        Vec3::splat(0.6),
        Vec3::splat(0.3),
        20.0,
    );
    let lights = [
        Vec3::new(0.3, 3.5, 0.8),
        Vec3::new(5.0, 2.0, 0.7),
        Vec3::new(-2.0, 1e-3, 2.0),
        Vec3::new(1.0, 1.001, -2.0),
        Vec3::new(2.8, 0.2, 0.0),
    ];
    for (i, light) in lights.into_iter().enumerate() {
        let s = scene(
            vec![(room.clone(), 0), (block.clone(), 0), (slab.clone(), 0)],
            vec![grey.clone()],
            vec![PointLight {
                position: light,
                color: Vec3::splat(0.8),
            }],
            camera([0.0, 2.5, 2.9], [0.5, 0.5, 0.0], 75.0),
            settings(240, 240, 0),
        );
        check_scene(&format!("occluder subsets, light {i} at {light}"), &s);
    }
}

/// A scene too large for the whole occluder analysis, split into its large triangles and a
/// bumpy ground of small ones (`accel::split`): a panel above the ground has nothing but the
/// small triangles behind it, so only the rest's box keeps it among the light's occluders;
/// with it left out, the panel's shadow on the ground would vanish (thousands of pixels).
/// The closed box floating above the panel's plane loses its far sides, as the seed room's cubes do.
#[test]
fn a_split_scene_shadows_as_in_the_reference() {
    use common::{camera, cuboid, material, quad, scene, settings};
    use glam::Vec3;
    use lancer::scene::{MaterialKind, PointLight};
    // Ground: a 2 m heightfield of 40 x 40 cells (3 200 triangles), 0.1 to 0.3 m high.
    let cells = 40;
    let h = |i: usize, j: usize| 0.2 + 0.1 * ((i as f32 * 0.7).sin() * (j as f32 * 0.5).cos());
    let p = |i: usize, j: usize| {
        let s = 2.0 / cells as f32;
        Vec3::new(-1.0 + i as f32 * s, h(i, j), -1.0 + j as f32 * s)
    };
    let mut ground = Vec::new();
    for i in 0..cells {
        for j in 0..cells {
            ground.push([p(i, j), p(i, j + 1), p(i + 1, j + 1)]);
            ground.push([p(i, j), p(i + 1, j + 1), p(i + 1, j)]);
        }
    }
    let panel = quad(
        Vec3::new(-0.6, 1.2, -0.6),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 0.0),
    );
    let ceiling = quad(
        Vec3::new(-4.0, 3.0, -4.0),
        Vec3::new(8.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 8.0),
    );
    let block = cuboid(Vec3::new(-2.5, 1.5, -0.5), Vec3::new(-1.5, 2.2, 0.5));
    let objects = vec![
        (ground, 0),
        (panel.to_vec(), 1),
        (ceiling.to_vec(), 1),
        (block, 1),
    ];
    let materials = vec![
        material(
            "ground",
            MaterialKind::Phong,
            Vec3::splat(0.7),
            Vec3::ZERO,
            1.0,
        ),
        material(
            "panel",
            MaterialKind::Phong,
            Vec3::new(0.8, 0.4, 0.1),
            Vec3::splat(0.3),
            40.0,
        ),
    ];
    let lights = vec![
        PointLight {
            position: Vec3::new(0.2, 2.5, 0.1),
            color: Vec3::splat(0.8),
        },
        PointLight {
            position: Vec3::new(-3.5, 2.0, 1.5),
            color: Vec3::splat(0.4),
        },
    ];
    let scene = scene(
        objects,
        materials,
        lights,
        camera([1.6, 1.9, 1.6], [-0.3, 0.2, -0.3], 50.0),
        settings(240, 180, 2),
    );
    let split =
        lancer::accel::split::shadow_split(&scene.triangles, |_| true).expect("the scene splits");
    assert_eq!(split.large.len(), 16, "panel, ceiling and block");
    check_scene("a panel over 3 200 small triangles, split", &scene);
}

/// The depth-first order (`--order depth-first`) against the reference, with the same bounds:
/// the seed room at full size, the flat scenes of `scenes/`, and supersampling. (Scenes it
/// does not serve are traced level by level, which the tests above cover.)
#[test]
fn depth_first_order_agrees() {
    let options = PacketOptions {
        order: TraceOrder::DepthFirst,
        ..PacketOptions::default()
    };
    let seed = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    check_scene_with("seed-room 1080x1080 depth 15, depth first", &seed, options);
    for name in [
        "materials.toml",
        "cornell-box.toml",
        "cornell-box-physical.toml",
    ] {
        let scene = Scene::load(&repo("scenes").join(name)).unwrap();
        check_scene_with(&format!("{name}, depth first"), &scene, options);
    }
    let mut scene = Scene::load(&repo("scenes/materials.toml")).unwrap();
    (
        scene.settings.width,
        scene.settings.height,
        scene.settings.spp,
    ) = (160, 90, 5);
    check_scene_with(
        "materials 160x90, 5 samples per pixel, depth first",
        &scene,
        options,
    );
}
