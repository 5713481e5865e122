//! Watertightness of both engines' triangle tests: rays aimed exactly at the vertices and at
//! the midpoints of the edges of a closed, finely tessellated sphere (shared vertices), from
//! inside and from outside, must all hit it. These are the rays most likely to slip between
//! two triangles that share an edge.

mod common;

use glam::Vec3;
use lancer::accel::packet::trace_closest;
use lancer::accel::{Accel, AccelOptions, HitSoa, NO_HIT, RaySoa};
use lancer::render::reference::Reference;
use lancer::scene::MaterialKind;
use lancer::scene::procedural::uv_sphere;
use wide::f32x16;

/// Every vertex and edge midpoint of the mesh (duplicates included: each is aimed at once per
/// triangle that has it).
fn targets(tris: &[[Vec3; 3]]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(tris.len() * 6);
    for t in tris {
        for k in 0..3 {
            out.push(t[k]);
            out.push((t[k] + t[(k + 1) % 3]) * 0.5);
        }
    }
    out
}

#[test]
fn rays_at_vertices_and_edges_never_escape_a_closed_sphere() {
    let tris = check_sphere(240, 480, true);
    assert!(tris > 100_000);
}

/// The same count at the sizes of the scaling table (`benches/scaling.sh` runs it):
/// `LANCER_WATERTIGHT_SIZES=10000,100000,1000000,4000000,16000000` (triangles, default up to
/// 4 M), `cargo test --release --test watertight -- --ignored --nocapture`. The reference
/// (one f64 ray at a time) checks the sizes up to 1 M.
#[test]
#[ignore = "minutes at 16 M triangles: run by benches/scaling.sh"]
fn rays_never_escape_spheres_of_every_size() {
    let sizes = std::env::var("LANCER_WATERTIGHT_SIZES")
        .unwrap_or_else(|_| "10000,100000,1000000,4000000".into());
    for n in sizes
        .split(',')
        .filter_map(|s| s.trim().parse::<f64>().ok())
    {
        // uv_sphere(rings, segments) has 2 · segments · (rings − 1) triangles.
        let rings = ((n / 4.0).sqrt().round() as u32).max(3);
        check_sphere(rings, 2 * rings, n <= 1.5e6);
    }
}

/// Aims rays at every vertex and edge midpoint of a closed UV sphere from three origins and
/// asserts none escapes the packet engine (and the reference, with `reference`); returns the
/// triangle count.
fn check_sphere(rings: u32, segments: u32, reference: bool) -> usize {
    let centre = Vec3::new(0.3, -0.2, 0.1);
    let tris = uv_sphere(centre, 1.0, rings, segments);
    let accel = Accel::build(&tris, &vec![0; tris.len()], AccelOptions::default());
    let scene = common::scene(
        vec![(tris.clone(), 0)],
        vec![common::material(
            "m",
            MaterialKind::Diffuse,
            Vec3::ONE,
            Vec3::ZERO,
            1.0,
        )],
        vec![],
        common::camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 40.0),
        common::settings(8, 8, 0),
    );
    let oracle = reference.then(|| Reference::new(&scene));
    let points = targets(&tris);
    // Inside: from the centre and from an off-centre point. Outside: from a point at distance
    // 5, only at targets well inside the visible cap (the silhouette lies at cos = 0.2 from the
    // centre line; a ray aimed at a silhouette vertex may only graze the mesh there, and missing
    // it is no crack), where every aimed ray must enter the solid.
    let origins = [
        (centre, true),
        (centre + Vec3::new(0.4, 0.3, -0.2), true),
        (centre + Vec3::new(1.0, 2.0, 4.0).normalize() * 5.0, false),
    ];
    for (origin, inside) in origins {
        let aimed: Vec<Vec3> = points
            .iter()
            .copied()
            .filter(|p| {
                inside || (*p - centre).normalize().dot((origin - centre).normalize()) > 0.5
            })
            .collect();
        let mut rays = RaySoa::default();
        rays.reset(aimed.len(), 16);
        {
            let mut s = rays.slices();
            for (i, p) in aimed.iter().enumerate() {
                s.set(i, origin, (*p - origin).normalize(), f32::INFINITY);
            }
        }
        rays.finish(aimed.len(), 16);
        let mut hits = HitSoa::default();
        trace_closest::<f32x16>(&accel, &rays, &mut hits);
        let packet_escapes = hits.tri[..aimed.len()]
            .iter()
            .filter(|&&t| t == NO_HIT)
            .count();
        let o64 = origin.as_dvec3();
        let reference_escapes = oracle.as_ref().map(|oracle| {
            aimed
                .iter()
                .filter(|p| {
                    oracle
                        .closest(o64, (p.as_dvec3() - o64).normalize())
                        .is_none()
                })
                .count()
        });
        println!(
            "sphere of {} triangles, origin {origin} ({}): {} rays at vertices and edge midpoints; escaped: packet {packet_escapes}, reference {}",
            tris.len(),
            if inside { "inside" } else { "outside" },
            aimed.len(),
            reference_escapes.map_or("not run".to_string(), |n| n.to_string())
        );
        assert_eq!(packet_escapes, 0);
        assert_eq!(reference_escapes.unwrap_or(0), 0);
    }
    tris.len()
}
