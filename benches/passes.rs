//! The seed room's render pass by pass, so that a change is attributed to the pass it speeds
//! up: nearest-hit traversal, gathering surfaces, each light's pass (Phong in bulk and its
//! shadow traversal), the shadow traversal alone, and spawning the next level — on the batch
//! of a 256 x 256 window at the image's centre at level 0 (camera rays) and level 1 (their
//! reflections and refractions), at the build's native packet width.
//!
//! Run: `cargo bench --bench passes`; figures go to PERF.md with date and machine.

use criterion::{Criterion, criterion_group, criterion_main};
use lancer::accel::Lanes;
use lancer::render::wavefront::passes::PassBench;
use lancer::render::wavefront::{PacketOptions, PacketWidth, Prepared};
use lancer::scene::Scene;

fn seed_room() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-room.toml");
    Scene::load(&path).expect("seed room loads")
}

fn bench_level<L: Lanes>(c: &mut Criterion, prep: &Prepared, level: u32) {
    let s = &prep.scene.settings;
    let window = (s.width / 2 - 128, s.height / 2 - 128, 256, 256);
    let mut pb = PassBench::<L>::new(prep, window, level).expect("rays reach the level");
    let mut g = c.benchmark_group(format!("pass_level{level}_{}rays", pb.rays()));
    g.sample_size(30);
    g.bench_function("closest", |b| b.iter(|| pb.closest()));
    g.bench_function("gather", |b| b.iter(|| pb.gather()));
    for light in 0..prep.scene.lights.len() {
        g.bench_function(format!("light{light}"), |b| b.iter(|| pb.light(light)));
        pb.light(light);
        g.bench_function(format!("shadow{light}"), |b| b.iter(|| pb.shadow(light)));
    }
    g.bench_function("spawn", |b| b.iter(|| pb.spawn()));
    g.finish();
}

fn bench_passes(c: &mut Criterion) {
    let scene = seed_room();
    let options = PacketOptions {
        lanes: PacketWidth::for_triangles(scene.triangles.len()),
        ..PacketOptions::default()
    };
    let prep = Prepared::new(&scene, options);
    for level in [0, 1] {
        match options.lanes {
            PacketWidth::ThirtyTwo => bench_level::<lancer::accel::lanes::F32x32>(c, &prep, level),
            PacketWidth::Sixteen => bench_level::<wide::f32x16>(c, &prep, level),
            PacketWidth::Eight => bench_level::<wide::f32x8>(c, &prep, level),
            PacketWidth::Four => bench_level::<wide::f32x4>(c, &prep, level),
        }
    }
}

criterion_group!(benches, bench_passes);
criterion_main!(benches);
