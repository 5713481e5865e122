//! Numerical stress tests for both engines: grazing light (shadow acne, terminator), touching
//! faces, and degenerate input. Each asserts a number and prints it.

mod common;

use common::*;
use glam::{DVec3, Vec3};
use lancer::Engine;
use lancer::scene::{Camera, MaterialKind, PointLight};

fn engines() -> [Engine; 2] {
    [Engine::packet(), Engine::Reference]
}

/// The packet and reference images of a stress scene agree as `packet_vs_reference.rs`
/// requires (these scenes have no edge ties in view, so no pixel is exempted): at least
/// 99.5 % identical in 8 bits, none more than 2 levels apart.
fn assert_engines_agree(name: &str, images: &[lancer::Image]) {
    let c = lancer::film::compare::compare(&images[0], &images[1]).unwrap();
    println!(
        "{name}: engines differ on {:.3} % of pixels, {:.3} % by more than 2 levels",
        c.percent_over_0, c.percent_over_2
    );
    assert!(
        c.percent_over_0 <= 0.5 && c.pixels_over_2 == 0,
        "{name}: {c:?}"
    );
}

/// A floor quad lit by a light at `deg` from its normal, seen from above: with nothing to
/// cast a shadow, every pixel must equal the closed form Kd·I·cos(θ at that point).
#[test]
fn grazing_light_casts_no_false_shadow() {
    for deg in [80.0f64, 85.0, 89.0, 89.9] {
        let t = deg.to_radians();
        // The light is far along the direction at `deg` from +y, so the angle barely varies.
        let light = DVec3::new(t.sin(), t.cos(), 0.0) * 1000.0;
        let kd = Vec3::splat(0.8);
        let floor = quad(Vec3::new(-2.0, 0.0, -2.0), Vec3::Z * 4.0, Vec3::X * 4.0).to_vec();
        let cam = camera([0.0, 3.0, 0.01], [0.0, 0.0, 0.0], 40.0);
        let mut sc = scene(
            vec![(floor, 0)],
            vec![material(
                "floor",
                MaterialKind::Diffuse,
                kd,
                Vec3::ZERO,
                1.0,
            )],
            vec![PointLight {
                position: light.as_vec3(),
                color: Vec3::ONE,
            }],
            cam,
            settings(96, 96, 0),
        );
        sc.settings.background = Vec3::ZERO;
        let mut images = Vec::new();
        for engine in engines() {
            let out = lancer::render(&sc, engine, &|_| {}).unwrap();
            let mut shadowed = 0;
            let mut worst = 0.0f64;
            for y in 0..96 {
                for x in 0..96 {
                    let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 96, 96);
                    let p = cam.eye + d * (-cam.eye.y / d.y);
                    let l = (light - p).normalize();
                    let want = 0.8 * l.y;
                    let got = out.image.get(x, y).x as f64;
                    worst = worst.max((got - want).abs() / want);
                    shadowed += (got < 0.5 * want) as u32;
                }
            }
            println!(
                "{engine:?}, light at {deg} degrees: {shadowed} falsely shadowed pixels, worst relative error {worst:.2e}"
            );
            assert_eq!(shadowed, 0);
            assert!(worst < 1e-4, "{worst}");
            images.push(out.image);
        }
        assert_engines_agree(&format!("grazing light at {deg} degrees"), &images);
    }
}

/// A cube resting on the floor (its bottom face coplanar with the floor) and a cube touching a
/// wall: no speckle, i.e. the floor around them is lit exactly as without them wherever they
/// cannot shadow it, and no pixel shows the background.
#[test]
fn touching_and_coplanar_faces_show_no_speckle() {
    let floor = quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::Z * 8.0, Vec3::X * 8.0).to_vec();
    let wall = quad(Vec3::new(-4.0, 0.0, -2.0), Vec3::X * 8.0, Vec3::Y * 4.0).to_vec();
    let cube = cuboid(Vec3::new(-0.5, 0.0, -2.0), Vec3::new(0.5, 1.0, -1.0));
    let cam = camera([0.0, 2.5, 3.0], [0.0, 0.3, -1.5], 50.0);
    let light = PointLight {
        position: Vec3::new(0.0, 3.0, 2.0),
        color: Vec3::ONE,
    };
    let mats = vec![
        material(
            "floor",
            MaterialKind::Diffuse,
            Vec3::splat(0.7),
            Vec3::ZERO,
            1.0,
        ),
        material(
            "cube",
            MaterialKind::Phong,
            Vec3::new(0.8, 0.3, 0.1),
            Vec3::splat(0.3),
            30.0,
        ),
    ];
    let with = scene(
        vec![(floor.clone(), 0), (wall.clone(), 0), (cube.clone(), 1)],
        mats.clone(),
        vec![light],
        cam,
        settings(160, 120, 2),
    );
    let oracle = lancer::render::reference::Reference::new(&with);
    let mut images = Vec::new();
    for engine in engines() {
        let out = lancer::render(&with, engine, &|_| {}).unwrap();
        assert_eq!(out.background_pixels, 0);
        // Pixels whose floor or wall point sees the light past the cube's box must be lit.
        let mut speckle = 0;
        for y in 0..120 {
            for x in 0..160 {
                let d = cam.direction(x as f64 + 0.5, y as f64 + 0.5, 160, 120);
                let (t, tri) = oracle.closest(cam.eye, d).unwrap();
                if tri >= 4 {
                    continue; // the cube itself
                }
                let p = cam.eye + d * t;
                let l = light.position.as_dvec3();
                // Does the segment p -> light pass through the cube's box, grown by 1 cm?
                let (lo, hi) = (
                    DVec3::new(-0.51, -0.01, -2.01),
                    DVec3::new(0.51, 1.01, -0.99),
                );
                let dir = l - p;
                let (mut t0, mut t1) = (0.0f64, 1.0f64);
                for k in 0..3 {
                    let (a, b) = ((lo[k] - p[k]) / dir[k], (hi[k] - p[k]) / dir[k]);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
                if t0 <= t1 {
                    continue; // may be in the cube's shadow
                }
                let n = if tri < 2 { DVec3::Y } else { DVec3::Z };
                let want = 0.7 * n.dot(dir.normalize()).max(0.0);
                let got = out.image.get(x, y).x as f64;
                speckle += ((got - want).abs() > 1e-4) as u32;
            }
        }
        println!("{engine:?}: {speckle} speckled pixels around touching faces");
        assert_eq!(speckle, 0);
        images.push(out.image);
    }
    assert_engines_agree("touching faces", &images);
}

/// Degenerate and extreme input: no NaN or infinity in any pixel, no panic, and the engines
/// agree. Each case runs twice: with a triangle of 1e30 coordinates, which both engines skip
/// (beyond `scene::MAX_COORDINATE` the f32 Möller–Trumbore overflows: before that rule the
/// packet engine missed it and the f64 reference hit it, on 47 to 83 % of the pixels), and
/// with one of 1e11 coordinates, within range, which both must hit alike.
#[test]
fn degenerate_input_gives_finite_pixels() {
    let base_tris = [
        [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        // Zero-area and collinear triangles (a scene built in code bypasses the loader's filter).
        [Vec3::ZERO, Vec3::ZERO, Vec3::ZERO],
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(2.0, 0.0, 1.0),
        ],
        // Huge coordinates: beyond the supported range, and within it.
        [
            Vec3::new(-1e30, -1e30, -5.0),
            Vec3::new(1e30, -1e30, -5.0),
            Vec3::new(0.0, 1e30, -5.0),
        ],
        [
            Vec3::new(-1e11, -1e11, -5.0),
            Vec3::new(1e11, -1e11, -5.0),
            Vec3::new(0.0, 1e11, -5.0),
        ],
        // Seen exactly edge-on by the centre ray: the plane x = 0 through the camera axis.
        [
            Vec3::new(0.0, -0.5, 0.5),
            Vec3::new(0.0, 0.5, 0.5),
            Vec3::new(0.0, 0.0, 1.5),
        ],
    ];
    let cases: Vec<(&str, Camera, Vec<PointLight>, f32, u32)> = vec![
        (
            "axis-aligned view, light on the surface",
            camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 60.0),
            vec![PointLight {
                position: Vec3::new(0.2, 0.0, 0.0),
                color: Vec3::ONE,
            }],
            1.0,
            0,
        ),
        (
            "Ns = 0, depth 8",
            camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], 60.0),
            vec![PointLight {
                // Off the edge-on triangle's plane x = 0: with Ns = 0 the highlight is Ks·I
                // whatever N·L, so a light in that plane would make the engines' f32 and f64
                // signs of N·L = 0 decide a jump of Ks·I (the light-on-a-surface case above
                // is the one that tests a light in a plane).
                position: Vec3::new(0.05, 0.0, 2.0),
                color: Vec3::ONE,
            }],
            0.0,
            8,
        ),
        (
            "Ns = 1e6, depth 8",
            camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], 60.0),
            vec![PointLight {
                // Off the edge-on triangle's plane x = 0: with Ns = 0 the highlight is Ks·I
                // whatever N·L, so a light in that plane would make the engines' f32 and f64
                // signs of N·L = 0 decide a jump of Ks·I (the light-on-a-surface case above
                // is the one that tests a light in a plane).
                position: Vec3::new(0.05, 0.0, 2.0),
                color: Vec3::ONE,
            }],
            1e6,
            8,
        ),
        (
            "camera inside a mirror cube",
            camera([0.0, 0.0, 0.3], [0.0, 0.0, 0.0], 90.0),
            vec![PointLight {
                position: Vec3::new(0.1, 0.1, 0.3),
                color: Vec3::ONE,
            }],
            50.0,
            64,
        ),
    ];
    let (beyond, within) = (3, 4);
    for (i, (name, cam, lights, ns, depth)) in cases.into_iter().enumerate() {
        for with_huge in [true, false] {
            let tris: Vec<_> = base_tris
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != if with_huge { within } else { beyond })
                .map(|(_, t)| *t)
                .collect();
            let mut objects = vec![(tris, 0)];
            // The cube is glass, except around the camera in the last case: inside mirrors the
            // ray tree is a chain 64 levels deep; inside glass every hit would split it in two
            // (2^64 rays at depth 64), which is why the glass cases stop at depth 8.
            objects.push((
                cuboid(Vec3::new(-0.6, -0.6, 0.1), Vec3::new(0.6, 0.6, 0.7)),
                if i == 3 { 0 } else { 1 },
            ));
            let mut glass = material(
                "glass",
                MaterialKind::Glass,
                Vec3::ZERO,
                Vec3::splat(0.2),
                ns,
            );
            glass.ni = 1.5;
            let mut s = settings(48, 48, depth);
            s.ambient = Vec3::splat(0.1);
            let sc = scene(
                objects,
                vec![
                    material(
                        "mirror",
                        MaterialKind::Mirror,
                        Vec3::splat(0.2),
                        Vec3::splat(0.9),
                        ns,
                    ),
                    glass,
                ],
                lights.clone(),
                cam,
                s,
            );
            let mut images = Vec::new();
            for engine in engines() {
                let out = lancer::render(&sc, engine, &|_| {}).unwrap();
                let bad = out.image.pixels.iter().filter(|p| !p.is_finite()).count();
                println!(
                    "{name} (with_huge {with_huge}), {engine:?}: {bad} non-finite pixels, rays {:?}",
                    out.rays
                );
                assert_eq!(bad, 0, "{name}");
                images.push(out.image);
            }
            let huge = if with_huge { "1e30, skipped" } else { "1e11" };
            let label = format!("{name} ({huge} triangle)");
            if depth < 64 {
                assert_engines_agree(&label, &images);
            } else {
                // 64 mirror bounces: f32 and f64 directions drift apart (about 1e-7 per
                // bounce, carried along the whole path) until rays pass on different sides of
                // an edge — of the inner triangles or of the cube itself, whose mirror images
                // fill the view (an empty mirror cube diverges alike: 2.4 % of pixels by more
                // than 2 levels). Those pixels are counted apart, as in
                // `packet_vs_reference.rs`, but there are about 4.5 % of them, above its
                // 0.05 %, which f32 cannot reach here; every other pixel must agree within 2
                // levels.
                let o = lancer::render::RenderOptions {
                    record_paths: true,
                    ..Default::default()
                };
                let r = lancer::render_with(&sc, Engine::Reference, o, &|_| {}).unwrap();
                let p = lancer::render_with(&sc, Engine::packet(), o, &|_| {}).unwrap();
                let (pr, pp) = (r.path_signatures.unwrap(), p.path_signatures.unwrap());
                let levels = |c: Vec3| c.to_array().map(lancer::film::encode_srgb8);
                let mut different_path = 0;
                for i in 0..pr.len() {
                    if pr[i] != pp[i] {
                        different_path += 1;
                        continue;
                    }
                    let (a, b) = (levels(r.image.pixels[i]), levels(p.image.pixels[i]));
                    let worst = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap();
                    assert!(
                        worst <= 2,
                        "{label}: pixel {i}: {worst} levels on the same path"
                    );
                }
                println!(
                    "{label}: {different_path} of {} pixels took different paths; the rest agree within 2 levels",
                    pr.len()
                );
            }
        }
    }
}

/// The closed seed room at 2160 x 2160, depth 15: not one pixel shows the background.
#[test]
fn seed_room_at_2160_has_no_background_pixel() {
    let mut sc = lancer::scene::Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    sc.settings.width = 2160;
    sc.settings.height = 2160;
    for engine in engines() {
        let out = lancer::render(&sc, engine, &|_| {}).unwrap();
        println!(
            "{engine:?}: seed room 2160 x 2160: {} background pixels",
            out.background_pixels
        );
        assert_eq!(out.background_pixels, 0);
    }
}

/// Glass inside glass (a cube of index 1.33 inside a cube of 1.5, touching nothing), a ray at
/// exactly the critical angle, and index-1 glass in the packet engine: finite pixels, and the
/// engines agree as in `packet_vs_reference.rs` (99.5 % of pixels exact in 8 bits, the rest
/// within 2 levels, except pixels whose paths differ).
#[test]
fn nested_glass_renders_alike_in_both_engines() {
    let floor = quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::Z * 8.0, Vec3::X * 8.0).to_vec();
    let wall = quad(Vec3::new(-4.0, 0.0, -3.0), Vec3::X * 8.0, Vec3::Y * 5.0).to_vec();
    let outer = cuboid(Vec3::new(-1.0, 0.01, -1.0), Vec3::new(1.0, 2.01, 1.0));
    let inner = cuboid(Vec3::new(-0.5, 0.51, -0.5), Vec3::new(0.5, 1.51, 0.5));
    let mut g1 = material(
        "outer",
        MaterialKind::Glass,
        Vec3::ZERO,
        Vec3::splat(0.1),
        100.0,
    );
    g1.ni = 1.5;
    g1.tf = Vec3::new(0.95, 0.9, 0.9);
    let mut g2 = material(
        "inner",
        MaterialKind::Glass,
        Vec3::ZERO,
        Vec3::splat(0.1),
        100.0,
    );
    g2.ni = 1.33;
    let mut s = settings(200, 150, 10);
    s.ambient = Vec3::splat(0.1);
    let sc = scene(
        vec![(floor, 0), (wall, 1), (outer, 2), (inner, 3)],
        vec![
            material(
                "floor",
                MaterialKind::Phong,
                Vec3::new(0.6, 0.6, 0.5),
                Vec3::splat(0.2),
                40.0,
            ),
            material(
                "wall",
                MaterialKind::Diffuse,
                Vec3::new(0.2, 0.4, 0.7),
                Vec3::ZERO,
                1.0,
            ),
            g1,
            g2,
        ],
        vec![PointLight {
            position: Vec3::new(2.0, 4.0, 3.0),
            color: Vec3::splat(0.9),
        }],
        camera([0.5, 2.2, 4.5], [0.0, 0.9, 0.0], 45.0),
        s,
    );
    let options = lancer::render::RenderOptions {
        record_paths: true,
        ..Default::default()
    };
    let reference = lancer::render_with(&sc, Engine::Reference, options, &|_| {}).unwrap();
    let packet = lancer::render_with(&sc, Engine::packet(), options, &|_| {}).unwrap();
    assert!(packet.image.pixels.iter().all(|p| p.is_finite()));
    let (pr, pp) = (
        reference.path_signatures.unwrap(),
        packet.path_signatures.unwrap(),
    );
    let (mut exact, mut close, mut different, mut other) = (0, 0, 0, 0);
    for (i, (a, b)) in reference
        .image
        .pixels
        .iter()
        .zip(&packet.image.pixels)
        .enumerate()
    {
        if pr[i] != pp[i] {
            different += 1;
            continue;
        }
        let levels = (0..3)
            .map(|k| lancer::film::encode_srgb8(a[k]).abs_diff(lancer::film::encode_srgb8(b[k])))
            .max()
            .unwrap();
        match levels {
            0 => exact += 1,
            1 | 2 => close += 1,
            _ => other += 1,
        }
    }
    let n = reference.image.pixels.len();
    println!(
        "nested glass: {exact} exact, {close} within 2 levels, {other} other, {different} on different paths of {n}; rays {:?} vs {:?}",
        reference.rays, packet.rays
    );
    assert!(exact * 1000 >= n * 995);
    assert_eq!(other, 0);
    assert!(different * 10_000 <= n * 5 + 10_000 * 2, "{different}");

    // A ray at exactly the critical angle leaving glass of index 1.5: finite, and between the
    // colours it may show (all reflected, or split).
    let critical = (1.0f64 / 1.5).asin();
    let (red, blue) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0));
    let sc = glass_sheet_from_inside(critical, red, blue, 2);
    // The transmitted ray leaves almost parallel to the sheet and may pass the far plane's
    // edge: the background then stands in for the plane above (same colour).
    let mut sc = sc;
    sc.settings.background = Vec3::new(0.0, 0.0, 1.0);
    for engine in engines() {
        let p = lancer::render(&sc, engine, &|_| {}).unwrap().image.pixels[0];
        println!("{engine:?} at the critical angle: {p}");
        assert!(p.is_finite() && p.min_element() >= 0.0 && p.x <= 1.0 + 1e-6 && p.z <= 1.0 + 1e-6);
        assert!(
            (p.x + p.z - 1.0).abs() < 1e-3,
            "reflected and transmitted shares add up: {p}"
        );
    }
}

/// Energy: a closed box whose walls reflect half the light as a mirror and have Kd = Ks = 0.5,
/// lit by one light of intensity I inside: a hit adds at most (Kd + Ks)·I = I locally and passes
/// half of what it sees on, so no pixel can exceed I / (1 − 0.5) = 2I, at any depth.
#[test]
fn closed_mirror_box_gives_no_more_than_its_light() {
    let i = Vec3::new(0.8, 0.6, 0.4);
    let walls = cuboid(Vec3::splat(-2.0), Vec3::splat(2.0));
    let sc = scene(
        vec![(walls, 0)],
        vec![material(
            "half",
            MaterialKind::Mirror,
            Vec3::splat(0.5),
            Vec3::splat(0.5),
            20.0,
        )],
        vec![PointLight {
            position: Vec3::new(0.5, 1.0, 0.3),
            color: i,
        }],
        camera([0.3, -0.4, 1.5], [0.0, 0.0, -2.0], 70.0),
        settings(64, 64, 30),
    );
    let mut images = Vec::new();
    for engine in engines() {
        let out = lancer::render(&sc, engine, &|_| {}).unwrap();
        assert_eq!(out.background_pixels, 0);
        let max = out.image.pixels.iter().fold(Vec3::ZERO, |m, p| m.max(*p));
        let ratio = (max / i).max_element();
        println!("{engine:?}: brightest pixel {max} = {ratio:.3} x I (bound 2)");
        assert!(ratio <= 2.0 * (1.0 + 1e-5), "{ratio}");
        assert!(ratio > 0.5, "the test must see real light: {ratio}");
        images.push(out.image);
    }
    // 30 bounces, but each halves the weight: paths that part after ten bounces change a
    // pixel by less than a level.
    assert_engines_agree("closed half-mirror box, depth 30", &images);
}
