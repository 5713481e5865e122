//! The first view of a bare mesh: a three-quarter view from above that fills most of the
//! image and cuts nothing off, whatever the mesh's proportions; and the view overrides.

mod common;

use common::repo;
use glam::{DVec3, Vec3};
use lancer::accel::NO_HIT;
use lancer::render::wavefront::{PacketOptions, Prepared, primary_hits};
use lancer::scene::Scene;

/// Rows and columns of the image the mesh covers (first and last of each), from the primary
/// hits of every pixel centre; `None` when nothing is hit.
fn covered(scene: &Scene) -> Option<((u32, u32), (u32, u32))> {
    let hits = primary_hits(&Prepared::new(scene, PacketOptions::default()));
    let w = scene.settings.width;
    let (mut cols, mut rows) = ((u32::MAX, 0), (u32::MAX, 0));
    for (i, (tri, _)) in hits.iter().enumerate() {
        if *tri != NO_HIT {
            let (x, y) = (i as u32 % w, i as u32 / w);
            cols = (cols.0.min(x), cols.1.max(x));
            rows = (rows.0.min(y), rows.1.max(y));
        }
    }
    (cols.0 != u32::MAX).then_some((cols, rows))
}

/// A box of the given size written as an OBJ, loaded as a bare mesh at 160 x 120.
fn bare_box(dir: &std::path::Path, size: Vec3) -> Scene {
    let mut text = String::new();
    for i in 0..8 {
        let c = |bit: u32, s: f32| if i & bit == 0 { 0.0 } else { s };
        text += &format!("v {} {} {}\n", c(1, size.x), c(2, size.y), c(4, size.z));
    }
    for q in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        text += &format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    let path = dir.join("box.obj");
    std::fs::write(&path, text).unwrap();
    let mut scene = Scene::load(&path).unwrap();
    scene.settings.width = 160;
    scene.settings.height = 120;
    // Framed again for the image size (the CLI does the same once the flags are applied).
    scene.set_view(None, None, None).unwrap();
    scene
}

#[test]
fn a_bare_mesh_is_seen_from_three_quarters_above_and_fills_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    // A cube, a beetle-like box long along z, a flat wide one and a tall one.
    for size in [
        Vec3::ONE,
        Vec3::new(1.0, 1.0, 10.0),
        Vec3::new(8.0, 0.5, 3.0),
        Vec3::new(0.5, 6.0, 0.5),
    ] {
        let scene = bare_box(dir.path(), size);
        let cam = scene.camera;
        let view = cam.eye - cam.look_at;
        // From the front (+z), right (+x) and above (+y): no axis hides the model's depth.
        assert!(
            view.x > 0.0 && view.y > 0.0 && view.z > 0.0,
            "{size}: view from {view}"
        );
        let ((x0, x1), (y0, y1)) = covered(&scene).expect("the box is seen");
        let (w, h) = (scene.settings.width, scene.settings.height);
        // Nothing cut off: the frame's border is background.
        assert!(
            x0 > 0 && y0 > 0 && x1 < w - 1 && y1 < h - 1,
            "{size}: cut off ({x0}..{x1}, {y0}..{y1})"
        );
        // Most of the frame: the model spans at least 85 % of the height or of the width (the
        // frame is fitted with a 5 % margin each side).
        let spans =
            (y1 - y0 + 1) as f32 / h as f32 >= 0.85 || (x1 - x0 + 1) as f32 / w as f32 >= 0.85;
        // And centred: the margins on either side differ by at most 10 % of the image.
        let centred =
            |a: u32, b: u32, n: u32| (a as i64 - (n - 1 - b) as i64).abs() <= n as i64 / 10;
        assert!(
            centred(x0, x1, w) && centred(y0, y1, h),
            "{size}: off centre ({x0}..{x1}, {y0}..{y1})"
        );
        assert!(spans, "{size}: covers only ({x0}..{x1}, {y0}..{y1})");
        // The headlight sits at the eye.
        assert_eq!(scene.lights.len(), 1);
        assert_eq!(scene.lights[0].position, cam.eye.as_vec3());
    }
}

#[test]
fn the_view_can_be_set_without_a_scene_file() {
    let mut scene = Scene::load(&repo("scenes/shapes/cube.obj")).unwrap();
    scene
        .set_view(
            Some(DVec3::new(0.0, 0.0, 4.0)),
            Some(DVec3::ZERO),
            Some(30.0),
        )
        .unwrap();
    assert_eq!(scene.camera.eye, DVec3::new(0.0, 0.0, 4.0));
    assert_eq!(scene.camera.vfov, 30.0);
    // The headlight followed the eye.
    assert_eq!(scene.lights[0].position, Vec3::new(0.0, 0.0, 4.0));
    // Only the look-at point: the eye stays.
    scene.set_view(None, Some(DVec3::X), None).unwrap();
    assert_eq!(scene.camera.eye, DVec3::new(0.0, 0.0, 4.0));
    // A degenerate view is an error naming the setting, and changes nothing.
    let before = scene.camera;
    let err = scene
        .set_view(Some(DVec3::X), None, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("view") && err.contains("same point"), "{err}");
    let err = scene
        .set_view(None, None, Some(180.0))
        .unwrap_err()
        .to_string();
    assert!(err.contains("vfov"), "{err}");
    assert_eq!(scene.camera, before);
}
