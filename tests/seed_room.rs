//! The seed room (`../shared/docs/seed-room.md`): the scene files describe exactly the
//! normative scene, and the reference renders it closed (no background pixel) at full size.

mod common;

use common::repo;
use glam::Vec3;
use lancer::scene::{MaterialKind, Scene};

fn seed() -> Scene {
    Scene::load(&repo("scenes/seed-room.toml")).unwrap()
}

#[test]
fn scene_files_match_the_spec() {
    let s = seed();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.triangles.len(), 48);
    let st = s.settings;
    assert_eq!(
        (st.width, st.height, st.max_depth, st.spp),
        (1080, 1080, 15, 1)
    );
    assert_eq!(st.background, Vec3::new(1.0, 0.0, 1.0));
    assert_eq!(st.ambient, Vec3::splat(0.1));
    let c = s.camera;
    assert_eq!(c.eye.to_array(), [0.0, 2.6, 4.6]);
    assert_eq!(c.look_at.to_array(), [0.0, 1.4, -5.0]);
    assert_eq!((c.up.to_array(), c.vfov), ([0.0, 1.0, 0.0], 60.0));
    let lights: Vec<_> = s.lights.iter().map(|l| (l.position, l.color)).collect();
    assert_eq!(
        lights,
        vec![
            (Vec3::new(0.0, 5.5, 0.0), Vec3::splat(0.7)),
            (Vec3::new(-3.5, 4.0, 3.5), Vec3::new(0.35, 0.32, 0.28)),
        ]
    );

    // (name, Kd, Ks, Ns, kind, triangles)
    let table = [
        (
            "floor",
            [0.60, 0.60, 0.55],
            [0.1; 3],
            50.0,
            MaterialKind::Phong,
            2,
        ),
        (
            "ceiling",
            [0.80; 3],
            [0.0; 3],
            1.0,
            MaterialKind::Diffuse,
            2,
        ),
        (
            "red",
            [0.70, 0.15, 0.10],
            [0.0; 3],
            1.0,
            MaterialKind::Diffuse,
            2,
        ),
        (
            "blue",
            [0.10, 0.20, 0.70],
            [0.0; 3],
            1.0,
            MaterialKind::Diffuse,
            2,
        ),
        (
            "mirror",
            [0.05; 3],
            [0.85; 3],
            500.0,
            MaterialKind::Mirror,
            4,
        ),
        (
            "orange",
            [0.80, 0.35, 0.05],
            [0.3; 3],
            40.0,
            MaterialKind::Phong,
            12,
        ),
        (
            "steel",
            [0.10, 0.10, 0.12],
            [0.60, 0.60, 0.65],
            120.0,
            MaterialKind::Mirror,
            12,
        ),
        ("glass", [0.0; 3], [0.1; 3], 200.0, MaterialKind::Glass, 12),
    ];
    for (name, kd, ks, ns, kind, count) in table {
        let id = s.materials.iter().position(|m| m.name == name).unwrap();
        let m = &s.materials[id];
        assert_eq!(
            (m.kd, m.ka, m.ks),
            (Vec3::from(kd), Vec3::from(kd), Vec3::from(ks)),
            "{name}"
        );
        assert_eq!((m.ns, m.kind), (ns, kind), "{name}");
        let n = s
            .triangle_material
            .iter()
            .filter(|&&t| t as usize == id)
            .count();
        assert_eq!(n, count, "triangles of {name}");
        if name == "glass" {
            assert_eq!((m.ni, m.tf), (1.5, Vec3::new(0.9, 0.95, 0.9)));
        }
    }

    // Cube placement: centre, edge and rotation about +y, from the triangles themselves.
    let cubes = [
        ("orange", [-2.2, 0.75, -1.5], 1.5, 30.0f32),
        ("steel", [2.0, 1.0, -2.5], 2.0, -20.0),
        ("glass", [0.2, 0.51, 0.0], 1.0, 45.0),
    ];
    for (name, centre, edge, deg) in cubes {
        let id = s.materials.iter().position(|m| m.name == name).unwrap() as u32;
        let verts: Vec<Vec3> = s
            .triangles
            .iter()
            .zip(&s.triangle_material)
            .filter(|(_, m)| **m == id)
            .flat_map(|(t, _)| *t)
            .collect();
        let centre = Vec3::from(centre);
        let (r, c) = (deg.to_radians(), deg.to_radians().cos());
        for v in &verts {
            // Into the cube's own frame: undo the rotation (counter-clockwise seen from +y).
            let p = *v - centre;
            let local = Vec3::new(c * p.x - r.sin() * p.z, p.y, r.sin() * p.x + c * p.z);
            for k in 0..3 {
                assert!(
                    (local[k].abs() - edge / 2.0).abs() < 1e-5,
                    "{name}: {v} -> {local}"
                );
            }
        }
        // Outward normals: every face's normal points away from the centre.
        for (t, _) in s
            .triangles
            .iter()
            .zip(&s.triangle_material)
            .filter(|(_, m)| **m == id)
        {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(
                n.dot((t[0] + t[1] + t[2]) / 3.0 - centre) > 0.0,
                "{name}: inward face"
            );
        }
    }
    let glass = s.materials.iter().position(|m| m.name == "glass").unwrap() as u32;
    let lowest = |id: u32| {
        s.triangles
            .iter()
            .zip(&s.triangle_material)
            .filter(|(_, m)| **m == id)
            .flat_map(|(t, _)| t.map(|v| v.y))
            .fold(f32::INFINITY, f32::min)
    };
    assert!(
        (lowest(glass) - 0.01).abs() < 1e-6,
        "the glass cube floats 1 cm up"
    );

    // The room's six walls face inward.
    for (t, m) in s.triangles.iter().zip(&s.triangle_material).take(12) {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let inward = Vec3::new(0.0, 3.0, 0.0) - (t[0] + t[1] + t[2]) / 3.0;
        assert!(n.dot(inward) > 0.0, "room face of material {m} faces out");
    }
    let (lo, hi) = s.bounds().unwrap();
    assert_eq!(
        (lo, hi),
        (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 6.0, 5.0))
    );
}

#[test]
fn reference_renders_the_closed_room_with_no_background_pixel() {
    let s = seed();
    let out = lancer::render(&s, lancer::Engine::Reference, &|_| {}).unwrap();
    println!("seed room 1080x1080 depth 15, reference: {:?}", out.rays);
    assert_eq!(out.background_pixels, 0);
    let magenta = Vec3::new(1.0, 0.0, 1.0);
    assert!(!out.image.pixels.contains(&magenta));
    assert_eq!(out.rays.primary, 1080 * 1080);
    // Every pixel's ray reaches a secondary level somewhere: the room holds two mirrors.
    assert!(out.rays.reflection > 1_000_000 && out.rays.refraction > 100_000);
    assert!(out.image.pixels.iter().all(|p| p.is_finite()));
}
