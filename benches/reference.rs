//! The reference renderer's speed: the seed room at full size (the seed's 10 s target) and a
//! generated million-triangle sphere at 320 x 320 (the oracle's one-minute bound).
//!
//! Run: `cargo bench --bench reference`. Figures go to PERF.md with the date and machine.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DVec3, Vec3};
use lancer::scene::procedural::uv_sphere;
use lancer::scene::{Camera, Material, MaterialKind, PointLight, RenderSettings, Scene};

fn seed_room() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-room.toml");
    Scene::load(&path).expect("seed room loads")
}

fn sphere_scene() -> Scene {
    let triangles = uv_sphere(Vec3::ZERO, 1.0, 500, 1000);
    let mut m = Material::default_grey();
    m.kind = MaterialKind::Phong;
    m.ks = Vec3::splat(0.3);
    m.ns = 30.0;
    Scene {
        triangle_material: vec![0; triangles.len()],
        triangles,
        normals: Vec::new(),
        uvs: Vec::new(),
        textures: Vec::new(),
        materials: vec![m],
        lights: vec![PointLight {
            position: Vec3::new(2.0, 3.0, 4.0),
            color: Vec3::ONE,
        }],
        area_lights: vec![],
        camera: Camera::new(DVec3::new(0.0, 0.5, 3.2), DVec3::ZERO, DVec3::Y, 45.0).unwrap(),
        settings: RenderSettings {
            width: 320,
            height: 320,
            max_depth: 0,
            ..RenderSettings::default()
        },
        warnings: vec![],
        world_offset: DVec3::ZERO,
        framed: false,
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("reference");
    g.sample_size(10);
    let mut seed = seed_room();
    for depth in [1, 15] {
        seed.settings.max_depth = depth;
        g.bench_function(format!("seed_room_1080_depth{depth}"), |b| {
            b.iter(|| lancer::render(&seed, lancer::Engine::Reference, &|_| {}).unwrap())
        });
    }
    let sphere = sphere_scene();
    g.bench_function("sphere_998k_320_build_and_render", |b| {
        b.iter(|| lancer::render(&sphere, lancer::Engine::Reference, &|_| {}).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
