//! PLY meshes through the public API: the same mesh written as ASCII, binary little endian
//! and binary big endian PLY loads to the triangles of its OBJ, and renders the same image as
//! a bare mesh and from a scene file.

mod common;

use std::path::Path;

use lancer::scene::obj::{MaterialTable, MeshTransform, load_mesh};
use lancer::scene::ply::write_ply;

fn corners(path: &Path) -> Vec<[glam::DVec3; 3]> {
    let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
    load_mesh(path, &MeshTransform::default(), &mut table, &mut warnings)
        .unwrap()
        .corners()
}

#[test]
fn ply_in_every_format_loads_and_renders_like_the_obj() {
    let dir = tempfile::tempdir().unwrap();
    let (positions, faces) = common::ply_input("scenes/cornell-box/cornell-box.obj");
    let want = corners(&common::repo("scenes/cornell-box/cornell-box.obj"));
    let mut images = Vec::new();
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let ply = dir.path().join(format!("{format}.ply"));
        std::fs::write(&ply, write_ply(&positions, &faces, format)).unwrap();
        assert!(
            corners(&ply) == want,
            "{format}: the triangles differ from the OBJ's"
        );
        let scene = lancer::Scene::load(&ply).unwrap();
        let out = lancer::render(&scene, lancer::Engine::packet(), &|_| {}).unwrap();
        images.push(out.image);
        // From a scene file, with a material of its own.
        let toml = dir.path().join(format!("{format}.toml"));
        std::fs::write(
            &toml,
            format!(
                "[camera]\neye = [278.0, 273.0, -800.0]\nlook_at = [278.0, 273.0, 0.0]\nvfov = 39.3\n\
[render]\nwidth = 32\nheight = 32\n[[light]]\nposition = [278.0, 500.0, 200.0]\ncolor = [1.0, 1.0, 1.0]\n\
[[mesh]]\nfile = \"{format}.ply\"\nmaterial = \"white\"\n[material.white]\nKd = [0.8, 0.8, 0.8]\n"
            ),
        )
        .unwrap();
        let scene = lancer::Scene::load(&toml).unwrap();
        assert_eq!(scene.triangles.len(), want.len());
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[1], images[2]);
}

#[path = "../benches/support/ply_rs.rs"]
mod ply_rs;

/// lancer's reader against ply-rs-bw (the crate the issue named) on every format, with and
/// without normals, with colours, quads, pentagons and an extra element in the file.
#[test]
fn own_reader_agrees_with_ply_rs_bw() {
    let (positions, mut faces) = common::ply_input("scenes/seed-room.obj");
    faces.push(vec![0, 1, 2, 3]);
    faces.push(vec![4, 3, 2, 1, 0]);
    let normals: Vec<[f32; 3]> = positions
        .iter()
        .map(|p| glam::Vec3::from(*p).normalize_or(glam::Vec3::Y).to_array())
        .collect();
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        for with in [None, Some(&normals[..])] {
            let bytes =
                lancer::scene::ply::write_ply_with_normals(&positions, with, &faces, format);
            let ours = lancer::scene::ply::parse_ply(Path::new("x.ply"), &bytes).unwrap();
            let (p, n, t) = ply_rs::read_mesh_with_ply_rs(&bytes);
            assert_eq!(ours.positions, p, "{format}");
            assert_eq!(ours.normals, n, "{format}");
            assert_eq!(ours.normals.is_empty(), with.is_none(), "{format}");
            assert_eq!(ours.triangles, t, "{format}");
        }
    }
}

/// A PLY's vertex normals shade it smooth, as the same mesh's `vn` do in an OBJ: a UV sphere
/// with its exact normals, written both ways, loads to the same normals and renders the same
/// image in both engines.
#[test]
fn ply_normals_shade_like_obj_normals() {
    let dir = tempfile::tempdir().unwrap();
    let (rings, segments) = (24, 48);
    let mut positions = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            positions.push([
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ]);
        }
    }
    let at = |r: u32, s: u32| r * segments + s % segments;
    let mut faces = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            faces.push(vec![at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    // Unit sphere: the normal is the position.
    let normals = positions.clone();
    let mut obj = String::new();
    for p in &positions {
        obj += &format!(
            "v {} {} {}\nvn {} {} {}\n",
            p[0], p[1], p[2], p[0], p[1], p[2]
        );
    }
    for f in &faces {
        let corners: Vec<String> = f.iter().map(|i| format!("{0}//{0}", i + 1)).collect();
        obj += &format!("f {}\n", corners.join(" "));
    }
    let (obj_path, ply_path) = (dir.path().join("s.obj"), dir.path().join("s.ply"));
    std::fs::write(&obj_path, obj).unwrap();
    let ply = lancer::scene::ply::write_ply_with_normals(
        &positions,
        Some(&normals),
        &faces,
        "binary_little_endian",
    );
    std::fs::write(&ply_path, ply).unwrap();
    let (from_obj, from_ply) = (
        lancer::Scene::load(&obj_path).unwrap(),
        lancer::Scene::load(&ply_path).unwrap(),
    );
    assert!(!from_ply.normals.is_empty());
    // The OBJ's normals pass through text, the PLY's are the floats themselves.
    let worst = from_obj
        .normals
        .iter()
        .zip(&from_ply.normals)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).length()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "{worst}");
    assert_eq!(from_obj.triangles, from_ply.triangles);
    for engine in [lancer::Engine::packet(), lancer::Engine::Reference] {
        let (mut a, mut b) = (from_obj.clone(), from_ply.clone());
        for s in [&mut a, &mut b] {
            (s.settings.width, s.settings.height) = (48, 36);
            s.set_view(None, None, None).unwrap();
        }
        let (ia, ib) = (
            lancer::render(&a, engine, &|_| {}).unwrap().image,
            lancer::render(&b, engine, &|_| {}).unwrap().image,
        );
        let c = lancer::film::compare::compare(&ia, &ib).unwrap();
        assert_eq!(c.pixels_over_0, 0, "{}: {c:?}", engine.name());
    }
    // Without the normals the same mesh is flat: the test can tell them apart.
    let flat_path = dir.path().join("flat.ply");
    std::fs::write(&flat_path, write_ply(&positions, &faces, "ascii")).unwrap();
    assert!(lancer::Scene::load(&flat_path).unwrap().normals.is_empty());
}
