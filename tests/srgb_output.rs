//! A render that keeps only the 8-bit sRGB encoding (`RenderOptions::srgb8`, what the command
//! line does for a PNG) gives exactly the bytes of the linear render's `Image::to_srgb8`,
//! with both engines: the packet engine encodes each tile's rows as it copies them out
//! instead of keeping a float film, so tiles cut by the image's edge, a part's missing tiles
//! and several samples per pixel must all come out as the film would have encoded them.

mod common;

use common::repo;
use lancer::Engine;
use lancer::render::RenderOptions;
use lancer::render::parts::Part;
use lancer::scene::Scene;

fn compare(scene: &Scene, engine: Engine, part: Option<Part>) {
    let linear = RenderOptions {
        part,
        ..RenderOptions::default()
    };
    let encoded = RenderOptions {
        srgb8: true,
        ..linear
    };
    let a = lancer::render_with(scene, engine, linear, &|_| {}).unwrap();
    let b = lancer::render_with(scene, engine, encoded, &|_| {}).unwrap();
    let (w, h) = (scene.settings.width, scene.settings.height);
    assert_eq!(a.image.pixels.len(), (w * h) as usize);
    assert!(a.srgb8.is_none());
    // Without a film: the size only.
    assert_eq!((b.image.width, b.image.height), (w, h));
    assert!(b.image.pixels.is_empty());
    let bytes = b.srgb8.expect("asked for");
    assert!(bytes == a.image.to_srgb8(), "{engine:?} {w}x{h} {part:?}");
    assert_eq!(a.rays, b.rays);
    assert_eq!(a.background_pixels, b.background_pixels);
}

#[test]
fn srgb_only_renders_encode_as_the_film_would() {
    let mut scene = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    // Not a multiple of the 16-pixel tile either way.
    (scene.settings.width, scene.settings.height) = (53, 37);
    for engine in [Engine::packet(), Engine::Reference] {
        compare(&scene, engine, None);
        compare(&scene, engine, Some(Part { index: 1, count: 3 }));
    }
    let mut glossy = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
    (glossy.settings.width, glossy.settings.height) = (40, 24);
    glossy.settings.spp = 3;
    compare(&glossy, Engine::packet(), None);
}

#[test]
fn an_srgb_only_render_is_refused_for_a_float_file() {
    let scene = {
        let mut s = Scene::load(&repo("scenes/seed-room.toml")).unwrap();
        (s.settings.width, s.settings.height) = (8, 8);
        s
    };
    let options = RenderOptions {
        srgb8: true,
        ..RenderOptions::default()
    };
    let out = lancer::render_with(&scene, Engine::packet(), options, &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("x.exr");
    let err = lancer::film::write_image_encoded(&out.image, out.srgb8.as_deref(), &exr)
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.exr") && err.contains("PNG"), "{err}");
    assert!(!exr.exists());
    let png = dir.path().join("x.png");
    lancer::film::write_image_encoded(&out.image, out.srgb8.as_deref(), &png).unwrap();
    assert!(png.exists());
}
