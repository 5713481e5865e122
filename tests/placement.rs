//! Scale and position: the seed room scaled by 1e-3 and 1e3, and translated by
//! (1e4, 1e4, 1e4), renders with no background pixel and like the original (at least 99 % of
//! pixels within 2 levels). Scaling works because the offset rule scales with the hit point;
//! translation works because the loader moves a far-away scene back to the origin in f64
//! before rounding it to f32 (`scene::place`).

mod common;

use lancer::Engine;
use lancer::film::compare::compare;
use lancer::scene::Scene;

fn seed_room_placed(dir: &std::path::Path, scale: f64, t: [f64; 3]) -> Scene {
    let obj = common::repo("scenes/seed-room.obj");
    let p = |v: [f64; 3]| {
        format!(
            "[{}, {}, {}]",
            v[0] * scale + t[0],
            v[1] * scale + t[1],
            v[2] * scale + t[2]
        )
    };
    let text = format!(
        "[camera]\neye = {}\nlook_at = {}\nvfov = 60.0\n[render]\nwidth = 360\nheight = 360\nmax_depth = 15\n\
background = [1.0, 0.0, 1.0]\nambient = [0.1, 0.1, 0.1]\n\
[[light]]\nposition = {}\ncolor = [0.7, 0.7, 0.7]\n[[light]]\nposition = {}\ncolor = [0.35, 0.32, 0.28]\n\
[[mesh]]\nfile = {:?}\nscale = {scale:?}\ntranslate = [{:?}, {:?}, {:?}]\n",
        p([0.0, 2.6, 4.6]),
        p([0.0, 1.4, -5.0]),
        p([0.0, 5.5, 0.0]),
        p([-3.5, 4.0, 3.5]),
        obj.display().to_string(),
        t[0],
        t[1],
        t[2]
    );
    let path = dir.join(format!("placed-{scale}-{}.toml", t[0]));
    std::fs::write(&path, text).unwrap();
    Scene::load(&path).unwrap()
}

#[test]
fn scaled_and_translated_seed_room_renders_like_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let mut by_engine: Vec<Vec<lancer::Image>> = Vec::new();
    for engine in [Engine::packet(), Engine::Reference] {
        let mut images = Vec::new();
        let base = lancer::render(
            &seed_room_placed(dir.path(), 1.0, [0.0; 3]),
            engine,
            &|_| {},
        )
        .unwrap();
        assert_eq!(base.background_pixels, 0);
        for (scale, t) in [(1e-3, [0.0; 3]), (1e3, [0.0; 3]), (1.0, [1e4, 1e4, 1e4])] {
            let scene = seed_room_placed(dir.path(), scale, t);
            let out = lancer::render(&scene, engine, &|_| {}).unwrap();
            let c = compare(&base.image, &out.image).unwrap();
            println!(
                "{engine:?}, scale {scale}, translate {t:?} (world offset {}): {} background pixels; {:.4} % of pixels more than 2 levels off, largest {} levels",
                scene.world_offset, out.background_pixels, c.percent_over_2, c.max_levels
            );
            assert_eq!(out.background_pixels, 0);
            assert!(c.percent_over_2 <= 1.0, "{c:?}");
            images.push(out.image);
        }
        by_engine.push(images);
    }
    // And the engines agree on each placed room as on the original: pixels more than 2
    // levels apart are those whose rays pass within rounding of an edge and hit different
    // triangles (0.0006 % on the original, `packet_vs_reference.rs`); allow 0.05 %.
    for (k, name) in ["scale 1e-3", "scale 1e3", "translate 1e4"]
        .iter()
        .enumerate()
    {
        let c = compare(&by_engine[0][k], &by_engine[1][k]).unwrap();
        println!(
            "{name}: engines differ on {:.4} % of pixels, {:.4} % by more than 2 levels",
            c.percent_over_0, c.percent_over_2
        );
        assert!(
            c.percent_over_0 <= 0.5 && c.percent_over_2 <= 0.05,
            "{name}: {c:?}"
        );
    }
}
