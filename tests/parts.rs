//! Parts and merge: a render split into parts (tiles dealt out over N parts, or ranges of
//! samples) and joined again is the single render — bit for bit where each pixel comes from
//! one part with all its samples, within a stated bound where sample ranges are averaged —
//! and a merge refuses parts that do not make one render.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use lancer::film::part::read_part;
use lancer::render::merge::{merge, part_header, write_part};
use lancer::render::parts::{PART_TILE, Part, SampleRange, tile_count};
use lancer::render::wavefront::PacketOptions;
use lancer::{Engine, Image, RenderOptions, Scene};

fn scene(name: &str, width: u32, height: u32, spp: u32) -> Scene {
    let mut s = Scene::load(&common::repo(name)).unwrap();
    (s.settings.width, s.settings.height, s.settings.spp) = (width, height, spp);
    s
}

/// Renders `options`' part of `scene` and writes it as a part file in `dir`.
fn part_file(dir: &Path, scene: &Scene, engine: Engine, options: RenderOptions) -> PathBuf {
    let out = lancer::render_with(scene, engine, options, &|_| {}).unwrap();
    let part = options.part.unwrap_or(Part { index: 0, count: 1 });
    let samples = options
        .samples
        .map_or(String::new(), |r| format!("-{}-{}", r.start, r.end));
    let path = dir.join(format!(
        "{}-{}of{}{samples}.exr",
        engine.name(),
        part.index,
        part.count
    ));
    write_part(&out.image, &part_header(scene, &engine, &options), &path).unwrap();
    path
}

fn merged(paths: &[PathBuf], allow_missing: bool) -> lancer::Result<lancer::render::merge::Merged> {
    let parts: Vec<_> = paths
        .iter()
        .map(|p| (p.clone(), read_part(p).unwrap()))
        .collect();
    merge(&parts, allow_missing)
}

fn engines() -> [Engine; 2] {
    [Engine::packet(), Engine::Reference]
}

fn bits(image: &Image) -> Vec<[u32; 3]> {
    image
        .pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

/// Every N from 1 to the number of tiles, both engines, spp 1 and spp 3 (glossy, keyed
/// random numbers), and a crop window: the merge is the full render, float for float.
#[test]
fn merged_parts_are_the_full_render_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = vec![
        (scene("scenes/seed-room.toml", 64, 40, 1), "seed room"),
        (
            scene("scenes/seed-room-glossy.toml", 40, 32, 3),
            "glossy, spp 3",
        ),
    ];
    let mut cropped = scene("scenes/cornell-box.toml", 90, 70, 2);
    cropped.settings.crop = Some(lancer::scene::Crop {
        x: 7,
        y: 11,
        width: 50,
        height: 37,
    });
    cases.push((cropped, "cornell crop, spp 2"));
    for (scene, what) in &cases {
        let tiles = tile_count(scene.settings.window()) as u32;
        for engine in engines() {
            let full = lancer::render(scene, engine, &|_| {}).unwrap().image;
            for count in 1..=tiles {
                let paths: Vec<PathBuf> = (0..count)
                    .map(|index| {
                        let options = RenderOptions {
                            part: Some(Part { index, count }),
                            ..Default::default()
                        };
                        part_file(dir.path(), scene, engine, options)
                    })
                    .collect();
                let m = merged(&paths, false).unwrap();
                assert!(m.missing.is_empty() && m.filled_pixels == 0);
                assert_eq!(
                    bits(&m.image),
                    bits(&full),
                    "{what}, {}, {count} parts",
                    engine.name()
                );
            }
        }
    }
}

/// A part holds exactly its tiles: the full render's pixels there, zero elsewhere, and the
/// parts' primary rays add up to the full render's.
#[test]
fn a_part_renders_only_its_tiles() {
    let scene = scene("scenes/seed-room.toml", 80, 48, 1);
    let full = lancer::render(&scene, Engine::packet(), &|_| {}).unwrap();
    let count = 4;
    let mut primary = 0;
    for index in 0..count {
        let options = RenderOptions {
            part: Some(Part { index, count }),
            ..Default::default()
        };
        let out = lancer::render_with(&scene, Engine::packet(), options, &|_| {}).unwrap();
        primary += out.rays.primary;
        let set = lancer::render::parts::PixelSet::of_part(
            scene.settings.window(),
            Part { index, count },
        )
        .unwrap();
        for y in 0..48 {
            for x in 0..80 {
                let i = (y * 80 + x) as usize;
                if set.contains(x, y) {
                    assert_eq!(out.image.pixels[i], full.image.pixels[i]);
                } else {
                    assert_eq!(out.image.pixels[i], glam::Vec3::ZERO);
                }
            }
        }
    }
    assert_eq!(primary, full.rays.primary);
    // The packet engine's tile size changes nothing: a part uses tiles of PART_TILE.
    let options = RenderOptions {
        part: Some(Part { index: 1, count }),
        ..Default::default()
    };
    let odd = Engine::Packet(PacketOptions {
        tile: Some(7),
        ..PacketOptions::default()
    });
    let a = lancer::render_with(&scene, odd, options, &|_| {}).unwrap();
    let b = lancer::render_with(&scene, Engine::packet(), options, &|_| {}).unwrap();
    assert_eq!(bits(&a.image), bits(&b.image));
    assert_eq!(PART_TILE, 16);
    let side = lancer::scene::MAX_IMAGE_SIDE as u64;
    assert_eq!(lancer::film::part::MAX_PART_PIXELS, side * side);
}

/// Sample ranges: `--samples A..B` renders those samples of the full render, and the merge
/// averages the ranges by their sample counts. Not bit-identical: the full render adds all
/// samples into one f32 accumulator (packet) or one f64 sum (reference), the merge adds the
/// ranges' means. Packet: every f32 add rounds by at most 2^-24 of the running sum, and a pixel
/// of the glossy room at depth 15 takes fewer than 80 adds, so the two differ by less than
/// 2 · 80 · 2^-24 ≈ 1e-5 of the value (absolute below 1). Reference: both are f64 sums rounded
/// once to f32, the merge rounding each range's mean too: within 3 f32 ulps, 3e-7.
#[test]
fn sample_ranges_merge_within_the_rounding_bound() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene("scenes/seed-room-glossy.toml", 48, 32, 6);
    for (engine, bound) in [(Engine::packet(), 1e-5f32), (Engine::Reference, 3e-7)] {
        let full = lancer::render(&scene, engine, &|_| {}).unwrap().image;
        let mut paths = Vec::new();
        for (start, end) in [(0, 1), (1, 4), (4, 6)] {
            for index in 0..2 {
                let options = RenderOptions {
                    part: Some(Part { index, count: 2 }),
                    samples: Some(SampleRange { start, end }),
                    ..Default::default()
                };
                paths.push(part_file(dir.path(), &scene, engine, options));
            }
        }
        let m = merged(&paths, false).unwrap().image;
        let mut worst = 0.0f32;
        for (a, b) in full.pixels.iter().zip(&m.pixels) {
            let d = (*a - *b).abs().max_element() / a.max_element().max(1.0);
            worst = worst.max(d);
        }
        assert!(worst <= bound, "{}: {worst:e} > {bound:e}", engine.name());
        println!("{}: worst relative difference {worst:e}", engine.name());
        // One range of all the samples is the full render exactly.
        let all = part_file(
            dir.path(),
            &scene,
            engine,
            RenderOptions {
                samples: Some(SampleRange { start: 0, end: 6 }),
                ..Default::default()
            },
        );
        assert_eq!(bits(&merged(&[all], false).unwrap().image), bits(&full));
    }
}

#[test]
fn a_merge_refuses_parts_that_are_not_one_render() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = scene("scenes/seed-room.toml", 64, 40, 2);
    let part = |scene: &Scene, index, count, samples: Option<(u32, u32)>| {
        let options = RenderOptions {
            part: Some(Part { index, count }),
            samples: samples.map(|(start, end)| SampleRange { start, end }),
            ..Default::default()
        };
        part_file(d, scene, Engine::packet(), options)
    };
    let (p0, p1, p2) = (
        part(&base, 0, 3, None),
        part(&base, 1, 3, None),
        part(&base, 2, 3, None),
    );
    let err = |paths: &[PathBuf]| merged(paths, false).unwrap_err().to_string();
    assert!(err(&[p0.clone(), p2.clone()]).contains("part 1/3, samples 0..2"));
    assert!(err(&[p0.clone(), p1.clone(), p1.clone(), p2.clone()]).contains("duplicate"));
    // Another seed: another render.
    let mut reseeded = base.clone();
    reseeded.settings.seed = 7;
    let elsewhere = d.join("foreign");
    std::fs::create_dir(&elsewhere).unwrap();
    let options = RenderOptions {
        part: Some(Part { index: 1, count: 3 }),
        ..Default::default()
    };
    let foreign = part_file(&elsewhere, &reseeded, Engine::packet(), options);
    let e = err(&[p0.clone(), foreign, p2.clone()]);
    assert!(e.contains("foreign") && e.contains("lancer.digest"), "{e}");
    // Overlapping and incomplete sample ranges.
    let (a, b) = (
        part(&base, 0, 1, Some((0, 2))),
        part(&base, 0, 1, Some((1, 2))),
    );
    assert!(err(&[a.clone(), b]).contains("overlap"));
    let half = part(&base, 0, 1, Some((0, 1)));
    assert!(err(&[half]).contains("samples 1..2 are in no part"));
    // A truncated file.
    let bytes = std::fs::read(&p1).unwrap();
    let cut = d.join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_part(&cut).unwrap_err().to_string();
    assert!(e.contains("cut.exr"), "{e}");
    // An EXR that is not a part.
    let plain = d.join("plain.exr");
    lancer::film::write_image(&Image::new(4, 4), &plain).unwrap();
    assert!(
        read_part(&plain)
            .unwrap_err()
            .to_string()
            .contains("not a lancer part")
    );
    // A header claiming more than a render makes, and an EXR declaring gigapixels: refused
    // before anything is allocated for them.
    let mut forged = read_part(&p1).unwrap();
    forged.header.image_width = 100_000;
    let forged_path = d.join("forged.exr");
    lancer::film::part::write_part(&forged.image, &forged.header, &forged_path).unwrap();
    let e = merged(&[forged_path], false).unwrap_err().to_string();
    assert!(
        e.contains("forged.exr") && e.contains("lancer.image"),
        "{e}"
    );
    let mut bytes = std::fs::read(&p1).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
    for corner in [8, 12] {
        bytes[at + corner..at + corner + 4].copy_from_slice(&999_999i32.to_le_bytes());
    }
    let huge = d.join("huge.exr");
    std::fs::write(&huge, &bytes).unwrap();
    let e = read_part(&huge).unwrap_err().to_string();
    assert!(
        e.contains("huge.exr") && e.contains("more than any part"),
        "{e}"
    );
    // Holes allowed: the background fills them, and the merge says which part was missing.
    let m = merged(&[p0, p2], true).unwrap();
    assert_eq!(m.missing, vec!["part 1/3, samples 0..2".to_string()]);
    assert!(m.filled_pixels > 0);
}

/// Through the command line: parts written with `--part`, merged to a PNG byte-identical to
/// the single render's; a refused merge writes nothing.
#[test]
fn the_command_line_splits_and_merges() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lancer = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_lancer"))
            .args(args)
            .output()
            .unwrap()
    };
    let scene = common::repo("scenes/seed-room.toml");
    let scene = scene.to_str().unwrap();
    let size = ["--width", "96", "--height", "64"];
    let full = d.join("full.png");
    let o = lancer(&[&["render", scene, "-o", full.to_str().unwrap()][..], &size].concat());
    assert!(o.status.success());
    let mut parts = Vec::new();
    for i in 0..3 {
        let p = d.join(format!("part-{i}.exr"));
        let n = format!("{i}/3");
        let args = [
            &["render", scene, "-o", p.to_str().unwrap(), "--part", &n][..],
            &size,
        ]
        .concat();
        let o = lancer(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        parts.push(p.to_str().unwrap().to_string());
    }
    let out = d.join("merged.png");
    let args: Vec<&str> = ["merge"]
        .into_iter()
        .chain(parts.iter().map(String::as_str))
        .chain(["-o", out.to_str().unwrap()])
        .collect();
    assert!(lancer(&args).status.success());
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&full).unwrap());

    let refused = d.join("refused.png");
    let o = lancer(&[
        "merge",
        &parts[0],
        &parts[2],
        "-o",
        refused.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    assert!(!refused.exists());
    // A part must be an EXR.
    let png = d.join("part.png");
    let o = lancer(
        &[
            &[
                "render",
                scene,
                "-o",
                png.to_str().unwrap(),
                "--part",
                "0/2",
            ][..],
            &size,
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains(".exr"));
    assert!(!png.exists());
}
