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
    let centre = Vec3::new(0.3, -0.2, 0.1);
    let tris = uv_sphere(centre, 1.0, 240, 480);
    assert!(tris.len() > 100_000);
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
    let oracle = Reference::new(&scene);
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
        let reference_escapes = aimed
            .iter()
            .filter(|p| {
                oracle
                    .closest(o64, (p.as_dvec3() - o64).normalize())
                    .is_none()
            })
            .count();
        println!(
            "origin {origin} ({}): {} rays at vertices and edge midpoints; escaped: packet {packet_escapes}, reference {reference_escapes}",
            if inside { "inside" } else { "outside" },
            aimed.len()
        );
        assert_eq!(packet_escapes, 0);
        assert_eq!(reference_escapes, 0);
    }
}
