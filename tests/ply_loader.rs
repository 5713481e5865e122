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

/// lancer's reader against ply-rs-bw (the crate the issue named) on every format, with
/// normals, colours, quads, pentagons and an extra element in the file.
#[test]
fn own_reader_agrees_with_ply_rs_bw() {
    let (positions, mut faces) = common::ply_input("scenes/seed-room.obj");
    faces.push(vec![0, 1, 2, 3]);
    faces.push(vec![4, 3, 2, 1, 0]);
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let bytes = write_ply(&positions, &faces, format);
        let ours = lancer::scene::ply::parse_ply(Path::new("x.ply"), &bytes).unwrap();
        let (p, t) = ply_rs::read_with_ply_rs(&bytes);
        assert_eq!(ours.positions, p, "{format}");
        assert_eq!(ours.triangles, t, "{format}");
    }
}
