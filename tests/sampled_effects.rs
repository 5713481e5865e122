//! The sampled effects (glossy reflection, diffuse inter-reflection, physical mode, ambient
//! occlusion, area lights): their estimators converge to the values they must, in both
//! engines, and do not depend on the thread count.
//!
//! Tolerances are statistical: each test states how many independent samples its mean has
//! and allows about four standard errors.

mod common;

use common::{camera, material, quad, scene, settings};
use glam::Vec3;
use lancer::scene::{MaterialKind, PointLight, QuadLight, Scene, procedural::uv_sphere};
use lancer::{Engine, Image};

fn render(scene: &Scene, engine: Engine) -> lancer::RenderOutput {
    lancer::render(scene, engine, &|_| {}).unwrap()
}

/// The physical Cornell box at 64 x 64, 4 samples per pixel.
fn small_cornell() -> Scene {
    let mut s = Scene::load(&common::repo("scenes/cornell-box-physical.toml")).unwrap();
    (s.settings.width, s.settings.height, s.settings.spp) = (64, 64, 4);
    s
}

/// A diffuse grey of albedo 0.5.
fn grey() -> lancer::scene::Material {
    material(
        "grey",
        MaterialKind::Diffuse,
        Vec3::splat(0.5),
        Vec3::ZERO,
        1.0,
    )
}

fn mean(image: &Image) -> Vec3 {
    image.pixels.iter().copied().sum::<Vec3>() / image.pixels.len() as f32
}

/// Camera inside a closed diffuse sphere of albedo `a` whose surface emits `le` everywhere,
/// no lights, physical mode: every ray sees L = le + a·L, so L = le / (1 − a).
#[test]
fn furnace_gives_emission_over_one_minus_albedo() {
    let (a, le) = (0.5f32, 1.0f32);
    let mut m = material(
        "furnace",
        MaterialKind::Diffuse,
        Vec3::splat(a),
        Vec3::ZERO,
        1.0,
    );
    m.ke = Vec3::splat(le);
    let mut s = scene(
        vec![(uv_sphere(Vec3::ZERO, 1.0, 24, 48), 0)],
        vec![m],
        vec![],
        camera([0.0, 0.0, 0.3], [0.0, 0.0, -1.0], 90.0),
        settings(16, 16, 64),
    );
    s.settings.physical = true;
    s.settings.gi_samples = 1;
    s.settings.gi_depth = 64;
    s.settings.spp = 64;
    let expected = le / (1.0 - a);
    // 16 384 paths; a path's estimate has a standard deviation of about 0.7 here, so the
    // mean's standard error is about 0.006: allow 0.03 (1.5 %).
    for engine in [Engine::packet(), Engine::Reference] {
        let out = render(&s, engine);
        let m = mean(&out.image);
        println!(
            "furnace, {engine:?}: mean {m} (expected {expected}), rays {:?}",
            out.rays
        );
        assert!(
            (m - Vec3::splat(expected)).abs().max_element() < 0.03,
            "{engine:?}: {m}"
        );
        assert!(out.rays.diffuse > 0);
    }
}

/// A floor seen from above in a mirror (or a glossy mirror) at 45 degrees.
fn mirror_scene(glossy: bool, ns: f32) -> Scene {
    let floor = quad(Vec3::new(-10.0, 0.0, -10.0), Vec3::Z * 20.0, Vec3::X * 20.0);
    // A checker of two strips, so the reflection has edges to blur.
    let stripes: Vec<_> = (0..10)
        .flat_map(|i| {
            quad(
                Vec3::new(-10.0 + 2.0 * i as f32, 0.01, -10.0),
                Vec3::Z * 20.0,
                Vec3::X * 1.0,
            )
        })
        .collect();
    let mirror = quad(
        Vec3::new(-3.0, 0.0, -3.0),
        Vec3::X * 6.0,
        Vec3::new(0.0, 6.0, 6.0),
    );
    let mut m = material(
        "mirror",
        MaterialKind::Mirror,
        Vec3::ZERO,
        Vec3::splat(0.9),
        ns,
    );
    m.glossy = glossy;
    let mut s = scene(
        vec![(floor.to_vec(), 1), (stripes, 2), (mirror.to_vec(), 0)],
        vec![
            m,
            material(
                "light",
                MaterialKind::Constant,
                Vec3::splat(0.8),
                Vec3::ZERO,
                1.0,
            ),
            material(
                "dark",
                MaterialKind::Constant,
                Vec3::splat(0.1),
                Vec3::ZERO,
                1.0,
            ),
        ],
        vec![],
        camera([0.0, 2.0, 8.0], [0.0, 1.5, 0.0], 40.0),
        settings(64, 48, 2),
    );
    s.settings.glossy_samples = 16;
    s
}

/// The Phong lobe narrows to the mirror direction as Ns grows (its angular radius is about
/// 1/√Ns; a pixel here spans 0.011 rad): the error against the mirror falls with Ns and is
/// below 1e-3 RMSE at Ns = 1e8.
#[test]
fn glossy_converges_to_the_mirror() {
    for engine in [Engine::packet(), Engine::Reference] {
        let mirror = render(&mirror_scene(false, 1.0), engine).image;
        let mut errors = Vec::new();
        for ns in [20.0, 1e4, 1e8] {
            let out = render(&mirror_scene(true, ns), engine);
            assert!(out.rays.glossy > 0);
            errors.push(
                lancer::film::compare::compare(&mirror, &out.image)
                    .unwrap()
                    .rmse,
            );
        }
        println!("glossy vs mirror, {engine:?}: RMSE at Ns 20, 1e4, 1e8: {errors:?}");
        assert!(
            errors[0] > errors[1] && errors[1] > errors[2],
            "{engine:?}: {errors:?}"
        );
        assert!(
            errors[2] < 1e-3 && errors[0] > 1e-2,
            "{engine:?}: {errors:?}"
        );
    }
}

/// A grey floor under one light, seen from above: a point light of intensity I, or a square
/// area light of side `side` at the same place facing down, with radiance I / area.
fn lit_floor(area: Option<f32>, physical: bool) -> Scene {
    let floor = quad(Vec3::new(-1.0, 0.0, -1.0), Vec3::Z * 2.0, Vec3::X * 2.0);
    let grey = grey();
    let (height, intensity) = (20.0, 400.0);
    let mut s = scene(
        vec![(floor.to_vec(), 0)],
        vec![grey],
        vec![],
        camera([0.0, 3.0, 0.01], [0.0, 0.0, 0.0], 30.0),
        settings(32, 32, 0),
    );
    s.settings.physical = physical;
    s.settings.light_samples = 16;
    match area {
        None => s.lights.push(PointLight {
            position: Vec3::new(0.2, height, 0.1),
            color: Vec3::splat(intensity),
        }),
        Some(side) => s.area_lights.push(QuadLight {
            corner: Vec3::new(0.2 - side / 2.0, height, 0.1 - side / 2.0),
            edge_a: Vec3::X * side,
            edge_b: Vec3::Z * side,
            radiance: Vec3::splat(if physical {
                intensity / (side * side)
            } else {
                intensity
            }),
        }),
    }
    s
}

/// Far away, a small quad light acts as a point light of intensity radiance × area (physical
/// mode) or of its colour (Whitted mode): within 0.5 % at 20 units for a side of 0.5.
#[test]
fn a_far_quad_light_converges_to_a_point_light() {
    for physical in [true, false] {
        for engine in [Engine::packet(), Engine::Reference] {
            let point = mean(&render(&lit_floor(None, physical), engine).image);
            let out = render(&lit_floor(Some(0.5), physical), engine);
            let quad = mean(&out.image);
            let ratio = quad.x / point.x;
            println!(
                "quad / point light, physical {physical}, {engine:?}: {ratio:.5} (point {point}, quad {quad}), shadow rays {}",
                out.rays.shadow
            );
            assert!((ratio - 1.0).abs() < 5e-3, "{ratio}");
        }
    }
}

/// The area light is an emitter seen by camera rays, from its front only.
#[test]
fn area_lights_are_visible_from_the_front() {
    let mut s = lit_floor(Some(2.0), true);
    s.area_lights[0].corner = Vec3::new(-1.0, 1.0, -1.0);
    s.area_lights[0].radiance = Vec3::splat(3.0);
    for engine in [Engine::packet(), Engine::Reference] {
        // The camera looks down at the quad's back (it emits downwards): the floor, lit.
        let from_above = render(&s, engine).image;
        let centre = from_above.pixels[16 * 32 + 16];
        assert!(centre.x > 0.0 && centre.x < 3.0, "{centre}");
        // From below, looking up, the quad's front fills the view: its radiance.
        let mut below = s.clone();
        below.camera = camera([0.0, 0.5, 0.01], [0.0, 2.0, 0.0], 30.0);
        let seen = render(&below, engine).image;
        assert_eq!(seen.pixels[16 * 32 + 16], Vec3::splat(3.0), "{engine:?}");
    }
}

/// Ambient occlusion: in the open the ambient term is whole; in a corner it is less.
#[test]
fn occlusion_darkens_corners_only() {
    let floor = quad(Vec3::new(-5.0, 0.0, -5.0), Vec3::Z * 10.0, Vec3::X * 10.0);
    let wall = quad(Vec3::new(-5.0, 0.0, 0.0), Vec3::Y * 5.0, Vec3::X * 10.0);
    let grey = grey();
    let mut s = scene(
        vec![(floor.to_vec(), 0), (wall.to_vec(), 0)],
        vec![grey],
        vec![],
        camera([0.0, 4.0, 4.0], [0.0, 0.0, 1.0], 50.0),
        settings(48, 48, 0),
    );
    s.settings.ambient = Vec3::ONE;
    s.settings.ao_samples = 64;
    s.settings.ao_distance = 1.0;
    for engine in [Engine::packet(), Engine::Reference] {
        let out = render(&s, engine);
        let img = &out.image;
        // Bottom rows: floor far from the wall (more than ao_distance): exactly Ka·ambient.
        let open = img.pixels[47 * 48 + 24];
        assert_eq!(open, Vec3::splat(0.5), "{engine:?}");
        // The darkest pixel is at the corner, well under the open value.
        let darkest = img.pixels.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
        println!(
            "occlusion, {engine:?}: open {open}, darkest {darkest}, rays {:?}",
            out.rays
        );
        assert!(
            darkest < 0.4 && out.rays.occlusion > 0,
            "{engine:?}: {darkest}"
        );
    }
}

/// Sampled images do not depend on the thread count (keyed random numbers), in either engine.
#[test]
fn sampled_renders_are_thread_count_invariant() {
    let s = small_cornell();
    for engine in [Engine::packet(), Engine::Reference] {
        let images: Vec<Image> = [1, 2]
            .iter()
            .map(|&threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| render(&s, engine).image)
            })
            .collect();
        assert!(images[0].pixels == images[1].pixels, "{engine:?}");
    }
}

/// Regrouping sampled batches by direction octant reorders rays, not what they trace: the
/// image is the same up to the order of float additions into a pixel.
#[test]
fn regrouping_does_not_change_the_image() {
    use lancer::render::wavefront::PacketOptions;
    let mut s = Scene::load(&common::repo("scenes/seed-room-glossy.toml")).unwrap();
    (s.settings.width, s.settings.height) = (96, 96);
    s.settings.gi_samples = 2;
    s.settings.gi_depth = 2;
    let run = |regroup| {
        let options = PacketOptions {
            regroup,
            ..PacketOptions::default()
        };
        lancer::render(&s, Engine::Packet(options), &|_| {}).unwrap()
    };
    let (a, b) = (run(true), run(false));
    assert_eq!(a.rays, b.rays);
    let worst = a
        .image
        .pixels
        .iter()
        .zip(&b.image.pixels)
        .map(|(p, q)| ((*p - *q).abs() / q.abs().max(Vec3::splat(1e-3))).max_element())
        .fold(0.0f32, f32::max);
    println!("regrouped vs spawn order: largest relative difference {worst:e}");
    assert!(worst < 1e-5, "{worst}");
}

/// Sampled children multiply: a render whose camera rays could branch into more than
/// `MAX_BRANCHING` rays is refused with the key to lower; glossy samples count only when a
/// glossy material exists.
#[test]
fn branching_beyond_the_limit_is_refused() {
    let mut s = mirror_scene(true, 50.0);
    s.settings.max_depth = 4;
    s.settings.glossy_samples = 16;
    s.settings.glossy_depth = 3; // 16^3 = 4096: allowed
    assert!(lancer::render(&s, Engine::packet(), &|_| {}).is_ok());
    s.settings.glossy_depth = 4; // 16^4
    for engine in [Engine::packet(), Engine::Reference] {
        let err = lancer::render(&s, engine, &|_| {}).unwrap_err().to_string();
        assert!(
            err.contains("glossy_samples") && err.contains("16^4"),
            "{err}"
        );
    }
    // Without a glossy material the same settings branch nowhere.
    let mut plain = mirror_scene(false, 50.0);
    plain.settings = s.settings;
    assert!(lancer::render(&plain, Engine::packet(), &|_| {}).is_ok());
}

/// A crop window renders exactly the pixels of the full image it covers, in both engines
/// (random numbers keyed on the pixel, not on the order of work), whatever the tile size.
#[test]
fn a_crop_window_matches_the_full_render() {
    use lancer::render::wavefront::PacketOptions;
    use lancer::scene::Crop;
    let s = small_cornell();
    let window = Crop {
        x: 10,
        y: 21,
        width: 30,
        height: 17,
    };
    for engine in [Engine::packet(), Engine::Reference] {
        let full = render(&s, engine).image;
        let mut cropped = s.clone();
        cropped.settings.crop = Some(window);
        for tile in [16, 7] {
            let tiled = match engine {
                Engine::Packet(options) => Engine::Packet(PacketOptions {
                    tile: Some(tile),
                    ..options
                }),
                Engine::Reference => Engine::Reference,
            };
            let part = lancer::render(&cropped, tiled, &|_| {}).unwrap().image;
            assert_eq!((part.width, part.height), (30, 17));
            for y in 0..17 {
                for x in 0..30 {
                    let expected = full.pixels[((y + 21) * 64 + x + 10) as usize];
                    assert_eq!(
                        part.pixels[(y * 30 + x) as usize],
                        expected,
                        "{engine:?} ({x}, {y})"
                    );
                }
            }
        }
    }
}
