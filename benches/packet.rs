//! The packet engine's speed: the triangle kernel (a packet against one triangle, against one
//! ray at a time), BVH traversal of primary and shadow rays on the seed room (48 triangles)
//! and on a generated sphere of about a million triangles, and the whole seed room render.
//!
//! Run: `cargo bench --bench packet`; figures go to PERF.md with date and machine.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DVec3, Vec3};
use lancer::accel::from_point::trace_occluded_from;
use lancer::accel::packet::{Packet, intersect, trace_closest};
use lancer::accel::{Accel, AccelOptions, HitSoa, LaneMask, NO_HIT, RaySoa};
use lancer::render::wavefront::{PacketOptions, PacketWidth};
use lancer::scene::procedural::uv_sphere;
use lancer::scene::{Camera, Scene};
use wide::{f32x8, f32x16};

fn seed_room() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-room.toml");
    Scene::load(&path).expect("seed room loads")
}

/// Plain scalar f32 Möller–Trumbore, one ray at a time: the baseline for the packet kernel.
fn scalar_mt(o: Vec3, d: Vec3, v0: Vec3, e1: Vec3, e2: Vec3) -> Option<f32> {
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 0.0).then_some(t)
}

/// Camera rays of a `w` x `h` image, in packet order (row-major: a benchmark of traversal,
/// not of the renderer's block order).
fn camera_rays(cam: &Camera, w: u32, h: u32, lanes: usize) -> RaySoa {
    let mut rays = RaySoa::default();
    let n = (w * h) as usize;
    rays.reset(n, lanes);
    let mut s = rays.slices();
    for y in 0..h {
        for x in 0..w {
            let d = cam
                .direction(x as f64 + 0.5, y as f64 + 0.5, w, h)
                .as_vec3();
            s.set((y * w + x) as usize, cam.eye.as_vec3(), d, f32::INFINITY);
        }
    }
    rays.finish(n, lanes);
    rays
}

/// Shadow segments from `light` to the primary hit points (misses get inactive lanes).
fn shadow_rays(rays: &RaySoa, hits: &HitSoa, light: Vec3, lanes: usize) -> (RaySoa, Vec<f32>) {
    let mut out = RaySoa::default();
    let n = rays.len();
    out.reset(n, lanes);
    let mut s = out.slices();
    for i in 0..n {
        let (t_max, d) = if hits.tri[i] == NO_HIT {
            (0.0, Vec3::Z)
        } else {
            let p = rays.origin(i) + rays.dir(i) * (hits.t[i] * 0.9999);
            let to = p - light;
            (to.length(), to.normalize())
        };
        s.set(i, light, d, t_max);
    }
    out.finish(n, lanes);
    let t_min = vec![1e-4; out.padded_len()];
    (out, t_min)
}

fn bench_kernel(c: &mut Criterion) {
    let scene = seed_room();
    let accel = Accel::build(
        &scene.triangles,
        &scene.triangle_material,
        AccelOptions::default(),
    );
    let rays = camera_rays(&scene.camera, 64, 64, 16);
    let tri = (0..accel.tris.len())
        .find(|&i| accel.tris.source[i] == 8)
        .expect("back wall");
    let g = &accel.tris.geom[tri];
    let (v0, e1, e2) = (g.v0(), g.e1(), g.e2());
    let mut g = c.benchmark_group("kernel");
    g.bench_function("mt_8_rays_x_1_triangle_packet", |b| {
        let p = Packet::<f32x8>::load(&rays, 0);
        b.iter(|| {
            let (hit, t) = intersect(
                black_box(&p),
                &accel.tris,
                tri,
                p.active,
                f32x8::splat(f32::INFINITY),
            );
            black_box((hit.bitmask(), t))
        })
    });
    g.bench_function("mt_16_rays_x_1_triangle_packet", |b| {
        let p = Packet::<f32x16>::load(&rays, 0);
        b.iter(|| {
            let (hit, t) = intersect(
                black_box(&p),
                &accel.tris,
                tri,
                p.active,
                f32x16::splat(f32::INFINITY),
            );
            black_box((hit.bitmask(), t))
        })
    });
    g.bench_function("mt_8_rays_x_1_triangle_one_at_a_time", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for i in 0..8 {
                let (o, d) = (rays.origin(i), rays.dir(i));
                hits += scalar_mt(black_box(o), black_box(d), v0, e1, e2).is_some() as u32;
            }
            black_box(hits)
        })
    });
    g.finish();
}

fn bench_traversal(c: &mut Criterion) {
    let mut g = c.benchmark_group("traversal");
    g.sample_size(10);
    let seed = seed_room();
    let sphere_tris = uv_sphere(Vec3::ZERO, 1.0, 500, 1000);
    let sphere_mats = vec![0; sphere_tris.len()];
    let sphere_cam = Camera::new(DVec3::new(0.0, 0.5, 3.2), DVec3::ZERO, DVec3::Y, 45.0).unwrap();
    let light = Vec3::new(2.0, 3.0, 4.0);
    let cases = [
        (
            "seed_room_48",
            &seed.triangles,
            &seed.triangle_material,
            seed.camera,
            seed.lights[0].position,
        ),
        ("sphere_998k", &sphere_tris, &sphere_mats, sphere_cam, light),
    ];
    for (name, tris, mats, cam, light) in cases {
        let accel = Accel::build(tris, mats, AccelOptions::default());
        for lanes in [8usize, 16] {
            let rays = camera_rays(&cam, 512, 512, lanes);
            let mut hits = HitSoa::default();
            g.bench_function(format!("{name}_primary_512x512_{lanes}_lanes"), |b| {
                b.iter(|| match lanes {
                    8 => trace_closest::<f32x8>(&accel, &rays, &mut hits),
                    _ => trace_closest::<f32x16>(&accel, &rays, &mut hits),
                })
            });
            trace_closest::<f32x16>(&accel, &rays, &mut hits);
            let (shadow, t_min) = shadow_rays(&rays, &hits, light, lanes);
            let mut blocked = Vec::new();
            g.bench_function(format!("{name}_shadow_512x512_{lanes}_lanes"), |b| {
                b.iter(|| match lanes {
                    8 => trace_occluded_from::<f32x8>(&accel, light, &shadow, &t_min, &mut blocked),
                    _ => {
                        trace_occluded_from::<f32x16>(&accel, light, &shadow, &t_min, &mut blocked)
                    }
                })
            });
        }
    }
    g.finish();
}

/// Where the tree starts to pay: every packet sweeping all triangles (`flat_max` above the
/// count) against the BVH, on the small scenes shipped in `scenes/`.
fn bench_flat_vs_bvh(c: &mut Criterion) {
    let mut g = c.benchmark_group("flat_vs_bvh");
    g.sample_size(20);
    for name in [
        "shapes/quad.obj",
        "shapes/cube.obj",
        "cornell-box.toml",
        "seed-room.toml",
        "materials.toml",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}"));
        let name = name
            .trim_start_matches("shapes/")
            .split('.')
            .next()
            .unwrap();
        let scene = Scene::load(&path).expect("scene loads");
        let light = scene.lights[0].position;
        for (kind, flat_max) in [("flat", usize::MAX), ("bvh", 0)] {
            let options = AccelOptions {
                flat_max,
                ..AccelOptions::default()
            };
            let accel = Accel::build(&scene.triangles, &scene.triangle_material, options);
            let rays = camera_rays(&scene.camera, 256, 256, 16);
            let mut hits = HitSoa::default();
            let n = scene.triangles.len();
            g.bench_function(format!("{name}_{n}_primary_256x256_{kind}"), |b| {
                b.iter(|| trace_closest::<f32x16>(&accel, &rays, &mut hits))
            });
            let (shadow, t_min) = shadow_rays(&rays, &hits, light, 16);
            let mut blocked = Vec::new();
            g.bench_function(format!("{name}_{n}_shadow_256x256_{kind}"), |b| {
                b.iter(|| {
                    trace_occluded_from::<f32x16>(&accel, light, &shadow, &t_min, &mut blocked)
                })
            });
        }
    }
    g.finish();
}

fn bench_render(c: &mut Criterion) {
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    let scene = seed_room();
    for width in [
        PacketWidth::Eight,
        PacketWidth::Sixteen,
        PacketWidth::ThirtyTwo,
    ] {
        let options = PacketOptions {
            lanes: width,
            ..PacketOptions::default()
        };
        g.bench_function(
            format!("seed_room_1080_depth15_{}_lanes", width.lanes()),
            |b| {
                b.iter(|| lancer::render(&scene, lancer::Engine::Packet(options), &|_| {}).unwrap())
            },
        );
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_kernel,
    bench_traversal,
    bench_flat_vs_bvh,
    bench_render
);
criterion_main!(benches);
