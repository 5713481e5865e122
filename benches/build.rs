//! BVH build time: lancer's binned SAH builder against obvhs's PLOC presets on a generated
//! sphere of about a million triangles, and on copies of one triangle (the hostile case).
//!
//! Run: `cargo bench --bench build`; figures go to PERF.md with date and machine.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use lancer::accel::{Accel, AccelOptions, BuildQuality};
use lancer::scene::procedural::uv_sphere;

fn builds(c: &mut Criterion) {
    let sphere = uv_sphere(Vec3::ZERO, 1.0, 500, 1000);
    let materials = vec![0; sphere.len()];
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    for (name, quality) in [
        ("sah", BuildQuality::Sah),
        ("obvhs_medium", BuildQuality::Medium),
        ("obvhs_fastest", BuildQuality::Fastest),
    ] {
        let options = AccelOptions {
            quality,
            ..AccelOptions::default()
        };
        g.bench_function(format!("sphere_998k_{name}"), |b| {
            b.iter(|| black_box(Accel::build(&sphere, &materials, options)))
        });
    }
    let copies = vec![[Vec3::ZERO, Vec3::X, Vec3::Y]; 200_000];
    let zeros = vec![0; copies.len()];
    g.bench_function("copies_200k_sah", |b| {
        b.iter(|| black_box(Accel::build(&copies, &zeros, AccelOptions::default())))
    });
    g.finish();
}

criterion_group!(benches, builds);
criterion_main!(benches);
