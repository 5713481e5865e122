//! Texture maps through the public API: a textured quad shows the expected texels at known
//! pixels in both engines, cut-outs let primary and shadow rays through their holes, the two
//! engines agree near texel edges within the stated bound, and a bad texture is a warning
//! naming the MTL line (an error under `--strict`).

mod common;

use std::path::Path;

use common::repo;
use lancer::scene::Scene;
use lancer::{Engine, Image};

/// Writes an RGB(A) PNG of `w` x `h` texels, rows from the top.
fn write_png(path: &Path, w: u32, h: u32, texels: &[[u8; 4]]) {
    let mut img = image::RgbaImage::new(w, h);
    for (i, t) in texels.iter().enumerate() {
        img.put_pixel(i as u32 % w, i as u32 / w, image::Rgba(*t));
    }
    img.save(path).unwrap();
}

/// A directory with a 4 x 2 texture of eight distinct colours, a 2 x 1 quad in z = 0 facing
/// +z with texture coordinates 0..1 (u along +x, v along +y), so texels are square, and an
/// MTL naming the texture for a constant (illum 0) material, with `options` before the file
/// name; seen head-on, filling an image of `texel` x `texel` pixels per texel.
fn quad_scene(dir: &Path, options: &str, texel: u32) -> Scene {
    let texels: Vec<[u8; 4]> = (0..8u32)
        .map(|i| {
            [
                (i * 32) as u8,
                255 - (i * 30) as u8,
                if i.is_multiple_of(2) { 40 } else { 200 },
                255,
            ]
        })
        .collect();
    write_png(&dir.join("tex.png"), 4, 2, &texels);
    std::fs::write(
        dir.join("q.mtl"),
        format!("newmtl t\nKd 1 1 1\nillum 0\nmap_Kd {options}tex.png\n"),
    )
    .unwrap();
    std::fs::write(
        dir.join("q.obj"),
        "mtllib q.mtl\nv 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         usemtl t\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    // Far away with a narrow field: the quad fills the frame.
    let fov = 2.0 * (0.5f64 / 100.0).atan().to_degrees();
    let (w, h) = (4 * texel, 2 * texel);
    std::fs::write(
        dir.join("q.toml"),
        format!(
            "[camera]\neye = [1, 0.5, 100]\nlook_at = [1, 0.5, 0]\nvfov = {fov}\n\
             [render]\nwidth = {w}\nheight = {h}\nmax_depth = 0\n\
             [[mesh]]\nfile = \"q.obj\"\n"
        ),
    )
    .unwrap();
    Scene::load(&dir.join("q.toml")).unwrap()
}

fn pixel(image: &Image, x: u32, y: u32) -> glam::Vec3 {
    image.pixels[(y * image.width + x) as usize]
}

/// sRGB 8-bit to linear, as the loader decodes texels.
fn linear(c: u8) -> f32 {
    let c = c as f64 / 255.0;
    (if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }) as f32
}

#[test]
fn a_textured_quad_shows_its_texels_at_known_pixels() {
    let dir = tempfile::tempdir().unwrap();
    // 33 pixels a texel: the middle pixel's centre is the texel's centre.
    let scene = quad_scene(dir.path(), "", 33);
    assert_eq!(scene.textures.len(), 1);
    for engine in [Engine::Reference, Engine::packet()] {
        let img = lancer::render(&scene, engine, &|_| {}).unwrap().image;
        // Texel (tx, ty) (ty = 0 the image's top row, as v = 1 is the texture's top) covers
        // 33 x 33 pixels; its centre is pixel (33 tx + 16, 33 ty + 16)'s.
        for ty in 0..2u32 {
            for tx in 0..4u32 {
                let i = (ty * 4 + tx) as usize;
                let want = glam::Vec3::new(
                    linear((i * 32) as u8),
                    linear(255 - (i * 30) as u8),
                    linear(if i.is_multiple_of(2) { 40 } else { 200 }),
                );
                // The pixel centre is a texel centre to within f32 rounding: the bilinear
                // weights are 1 and 0 up to about 1e-6.
                let got = pixel(&img, 33 * tx + 16, 33 * ty + 16);
                assert!(
                    (got - want).abs().max_element() < 1e-4,
                    "{engine:?}: texel ({tx}, {ty}): {got} against {want}"
                );
            }
        }
        // Either side of the edge between texels 0 and 1 of the top row (x = 33), half a
        // pixel away: bilinear weights 17/33 and 16/33 mirrored, so the two pixels' mean is
        // the mean of the two texels' linear colours.
        let mid = (pixel(&img, 32, 16) + pixel(&img, 33, 16)) * 0.5;
        let want = (glam::Vec3::new(linear(0), linear(255), linear(40))
            + glam::Vec3::new(linear(32), linear(225), linear(200)))
            * 0.5;
        assert!(
            (mid - want).abs().max_element() < 1e-4,
            "{engine:?}: {mid} against {want}"
        );
    }
}

#[test]
fn scale_and_offset_options_move_the_texture() {
    let dir = tempfile::tempdir().unwrap();
    let plain = quad_scene(dir.path(), "", 16);
    let shifted = quad_scene(dir.path(), "-o 0.25 0 -s 1 1 ", 16);
    let (a, b) = (
        lancer::render(&plain, Engine::Reference, &|_| {})
            .unwrap()
            .image,
        lancer::render(&shifted, Engine::Reference, &|_| {})
            .unwrap()
            .image,
    );
    // u' = u + 0.25: the texel at pixel x + 16 of the plain image is at x of the shifted one.
    for x in 0..48 {
        let d = (pixel(&a, x + 16, 10) - pixel(&b, x, 10))
            .abs()
            .max_element();
        assert!(d < 1e-5, "x {x}: {d}");
    }
    // Unsupported options are warnings naming the line; the texture is still used.
    let warned = quad_scene(dir.path(), "-bm 0.5 ", 8);
    assert!(warned.materials[0].maps.kd.is_some());
    assert!(
        warned
            .warnings
            .iter()
            .any(|w| w.contains("q.mtl: line 4") && w.contains("-bm")),
        "{:?}",
        warned.warnings
    );
}

#[test]
fn the_engines_agree_near_texel_edges() {
    // A 4 x 2 texture repeated 3 x 3 times over 256 x 128 pixels in both engines: every pixel is a
    // bilinear blend, many within a pixel of a texel edge. The tolerance: the packet engine's
    // barycentrics and texture coordinates are f32 (relative error ~1e-7 of coordinates of
    // magnitude 1), the reference's f64; bilinear filtering is continuous, so a coordinate
    // error δ moves a colour by at most δ · (texture size) · (largest texel difference) =
    // 1e-7 · 4 · 1 per channel, plus the f32 blend's rounding: 1e-5 is ten times that.
    let dir = tempfile::tempdir().unwrap();
    let scene = quad_scene(dir.path(), "-s 3 3 ", 64);
    let a = lancer::render(&scene, Engine::Reference, &|_| {})
        .unwrap()
        .image;
    let b = lancer::render(&scene, Engine::packet(), &|_| {})
        .unwrap()
        .image;
    let worst = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "engines differ by {worst}");
}

#[test]
fn cut_out_leaves_cast_a_shadow_with_holes() {
    let scene = Scene::load(&repo("scenes/textured.toml")).unwrap();
    assert!(scene.materials.iter().any(|m| m.maps.d.is_some()));
    // Each file decoded once: the checker serves two materials, the fence its map_Kd and
    // map_d.
    assert_eq!(scene.textures.len(), 2);
    let cutouts = lancer::render::wavefront::Prepared::new(&scene, Default::default())
        .accel
        .cutouts
        .is_some();
    assert!(cutouts, "the packet engine knows the fence is a cut-out");
    // The fence (32 x 32 texels, 2 x 2 square holes of 8 x 8) stands at x 0..2.4, y 0..1.6,
    // z = -0.6; the light at (2.5, 5, 4) casts its shadow on the floor behind it. Rays from
    // points of the floor to the light through the fence's plane: count how many cross a
    // hole and how many of those reach the light, in both engines (through `closest`-free
    // public renders: compare the floor's brightness where the fence's shadow falls).
    for engine in [Engine::Reference, Engine::packet()] {
        let img = lancer::render(&scene, engine, &|_| {}).unwrap().image;
        let (w, h) = (img.width, img.height);
        // Primary rays through a hole of the fence see the wall or floor behind it, whose
        // colour differs from the fence's brown: in the image the fence region must show both.
        let mut fence_like = 0;
        let mut other = 0;
        for y in h * 3 / 10..h * 5 / 10 {
            for x in w * 56 / 100..w * 74 / 100 {
                let p = pixel(&img, x, y);
                // The fence texel (140, 100, 60) lit or in ambient: red well above blue.
                if p.x > 1.5 * p.z {
                    fence_like += 1;
                } else {
                    other += 1;
                }
            }
        }
        assert!(
            fence_like > 500 && other > 200,
            "{engine:?}: fence {fence_like}, seen through it {other}"
        );
    }
    // The shadow: the floor behind the fence, between its shadow's slats and holes, has lit
    // and shadowed points. Shadow rays test this directly in the reference.
    let oracle = lancer::render::reference::Reference::new(&scene);
    let light = scene.lights[0].position.as_dvec3();
    let (mut lit, mut dark) = (0, 0);
    for i in 0..40 {
        for j in 0..10 {
            // Floor points whose ray to the light crosses the fence plane z = -0.6 inside it.
            let target = glam::DVec3::new(
                0.1 + 2.2 * i as f64 / 40.0,
                0.1 + 1.4 * j as f64 / 10.0,
                -0.6,
            );
            let dir = (target - light).normalize();
            let t_floor = -light.y / dir.y;
            let floor = light + dir * t_floor;
            let to_light = light - floor;
            let blocked =
                oracle.occluded(floor, to_light.normalize(), 1e-4, to_light.length() - 1e-4);
            if blocked {
                dark += 1;
            } else {
                lit += 1;
            }
        }
    }
    // The holes are 8 x 8 of every 16 x 16 texels: a quarter of the fence.
    assert!(lit > 40 && dark > 200, "lit {lit}, shadowed {dark}");
}

#[test]
fn a_missing_texture_is_a_warning_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl a\nKd 0.5 0.5 0.5\nmap_Kd nowhere.png\nnewmtl b\nmap_Kd bad.png\nmap_bump x.png\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("bad.png"), b"not a png").unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\nusemtl b\nf 1/1 3/1 2/1\n",
    )
    .unwrap();
    let scene = Scene::load(&dir.path().join("m.obj")).unwrap();
    let w = scene.warnings.join("\n");
    assert!(
        w.contains("m.mtl: line 3: material a") && w.contains("nowhere.png"),
        "{w}"
    );
    assert!(
        w.contains("m.mtl: line 5: material b") && w.contains("bad.png"),
        "{w}"
    );
    assert!(w.contains("line 6") && w.contains("not supported"), "{w}");
    assert!(scene.materials.iter().all(|m| m.maps.kd.is_none()));
    // Under --strict the first warning is an error, and nothing is written.
    let out = dir.path().join("out.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lancer"))
        .args(["render", dir.path().join("m.obj").to_str().unwrap(), "-o"])
        .arg(&out)
        .arg("--strict")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere.png"));
    assert!(!out.exists());
}

#[test]
fn the_sibenik_scene_renders_with_its_textures_when_the_models_are_present() {
    let path = repo("benches/scenes/sibenik.toml");
    if !repo("../shared/models/sibenik.obj").exists() {
        println!("../shared/models is absent: skipped");
        return;
    }
    let mut scene = Scene::load(&path).unwrap();
    // Its stone, pillar and marble maps, each decoded once; its vn normals.
    assert_eq!(
        scene.textures.len(),
        3,
        "{:?}",
        scene.textures.iter().map(|t| &t.path).collect::<Vec<_>>()
    );
    assert!(!scene.normals.is_empty() && !scene.uvs.is_empty());
    scene.settings.width = 96;
    scene.settings.height = 64;
    let out = lancer::render(&scene, Engine::packet(), &|_| {}).unwrap();
    // From inside the nave nearly every pixel meets the cathedral.
    assert!(
        out.background_pixels * 10 < 96 * 64,
        "{}",
        out.background_pixels
    );
}
