//! Mesh loading: lancer's parallel OBJ reader against tobj (the semantic reference), and its
//! PLY reader against ply-rs-bw (typed API), on a generated UV sphere of 500 x 1000 segments
//! (998 000 triangles, 499 002 vertices: a 39 MB OBJ, like `../shared/peers/embree/gen_sphere.py`).
//!
//! Run: `cargo bench --bench load`; figures go to PERF.md with date and machine.

#[path = "support/ply_rs.rs"]
mod ply_rs;

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use lancer::scene::obj::{MaterialTable, MeshTransform, load_obj, load_obj_tobj};
use lancer::scene::ply::{parse_ply, write_ply_with_normals};

/// The sphere's vertices (poles once) and triangles, as the peer's generator lays them out.
fn sphere(rings: u32, segments: u32) -> (Vec<[f32; 3]>, Vec<Vec<u32>>) {
    let mut v = vec![[0.0, 1.0, 0.0]];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            v.push([
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ]);
        }
    }
    v.push([0.0, -1.0, 0.0]);
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let last = v.len() as u32 - 1;
    let mut f = Vec::new();
    for s in 0..segments {
        f.push(vec![0, ring(1, s), ring(1, s + 1)]);
        f.push(vec![last, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r + 1, s),
                ring(r + 1, s + 1),
                ring(r, s + 1),
            );
            f.push(vec![a, b, c]);
            f.push(vec![a, c, d]);
        }
    }
    (v, f)
}

fn obj_text(v: &[[f32; 3]], f: &[Vec<u32>]) -> String {
    let mut t = String::with_capacity(40 << 20);
    for p in v {
        writeln!(t, "v {:.7} {:.7} {:.7}", p[0], p[1], p[2]).unwrap();
    }
    for face in f {
        writeln!(t, "f {} {} {}", face[0] + 1, face[1] + 1, face[2] + 1).unwrap();
    }
    t
}

fn loads(c: &mut Criterion) {
    let (v, f) = sphere(500, 1000);
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("sphere.obj");
    std::fs::write(&obj, obj_text(&v, &f)).unwrap();
    let t = MeshTransform::default();
    let mut g = c.benchmark_group("load");
    g.sample_size(10);
    g.bench_function("obj_998k_lancer", |b| {
        b.iter(|| {
            let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
            black_box(load_obj(&obj, &t, &mut table, &mut warnings).unwrap())
        })
    });
    g.bench_function("obj_998k_tobj", |b| {
        b.iter(|| {
            let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
            black_box(load_obj_tobj(&obj, &t, &mut table, &mut warnings).unwrap())
        })
    });
    // With a normal per vertex, as scanners write them (both readers keep it).
    let normals: Vec<[f32; 3]> = v
        .iter()
        .map(|p| glam::Vec3::from(*p).normalize_or(glam::Vec3::Y).to_array())
        .collect();
    for format in ["binary_little_endian", "ascii"] {
        let bytes = write_ply_with_normals(&v, Some(&normals), &f, format);
        g.bench_function(format!("ply_{format}_998k_lancer"), |b| {
            b.iter(|| black_box(parse_ply(Path::new("s.ply"), &bytes).unwrap()))
        });
        g.bench_function(format!("ply_{format}_998k_ply_rs_bw"), |b| {
            b.iter(|| black_box(ply_rs::read_mesh_with_ply_rs(&bytes)))
        });
    }
    g.finish();
}

criterion_group!(benches, loads);
criterion_main!(benches);
