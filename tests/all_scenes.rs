//! Every scene shipped in `scenes/` loads without warnings and renders at a small size.

mod common;

use lancer::scene::Scene;

#[test]
fn every_scene_loads_and_renders_small() {
    let dir = common::repo("scenes");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    for path in names {
        let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            scene.warnings.is_empty(),
            "{}: {:?}",
            path.display(),
            scene.warnings
        );
        scene.settings.width = 48;
        scene.settings.height = 32;
        let out = lancer::render(&scene, lancer::Engine::Reference, &|_| {}).unwrap();
        assert!(
            out.image.pixels.iter().all(|p| p.is_finite()),
            "{}",
            path.display()
        );
        assert!(
            out.background_pixels < 48 * 32,
            "{}: the camera sees nothing",
            path.display()
        );
        println!(
            "{}: {} triangles, {:?}",
            path.display(),
            scene.triangles.len(),
            out.rays
        );
    }
}
