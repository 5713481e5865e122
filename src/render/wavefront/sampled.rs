//! The sampled effects' passes in the packet engine: rays that end on area lights, and the
//! shadow rays that share no origin (area-light samples, ambient occlusion), generated per
//! surface by the keyed functions of `render::effects` and traced as ordinary packets.

use glam::Vec3;

use super::batches::{NO_MATERIAL, Scratch};
use super::prepare::Prepared;
use crate::accel::packet::trace_occluded;
use crate::accel::{Lanes, NO_HIT};
use crate::render::effects::{
    PixelKey, ShadingPoint, area_light_point, area_light_term, emitter_seen, occlusion_direction,
};
use crate::render::offset::shadow_segment;
use crate::render::path;

/// The image pixel of tile pixel `pixel`, as the key of its random numbers.
pub(super) fn pixel_key(prep: &Prepared, tile: (u32, u32, u32), pixel: u32) -> PixelKey {
    PixelKey {
        seed: prep.scene.settings.seed,
        x: tile.0 + pixel % tile.2,
        y: tile.1 + pixel / tile.2,
    }
}

/// Rays that meet an area light before their nearest triangle end there: they add its
/// radiance (unless diffuse inter-reflection spawned them) and are marked [`EMITTER_HIT`].
pub(super) fn see_emitters(prep: &Prepared, sc: &mut Scratch) {
    let batch = &sc.current;
    for i in 0..batch.len() {
        let (o, d) = (
            batch.rays.origin(i).as_dvec3(),
            batch.rays.dir(i).as_dvec3(),
        );
        let t = sc.hits.t[i];
        let t_max = if sc.hits.tri[i] == NO_HIT {
            f64::INFINITY
        } else {
            t as f64
        };
        if let Some((_, radiance)) = emitter_seen(&prep.scene.area_lights, o, d, t_max) {
            sc.hits.tri[i] = EMITTER_HIT;
            if !(prep.sampled && batch.diffuse[i]) {
                let info = batch.info[i];
                sc.accum[info.pixel as usize] += info.weight * radiance.as_vec3();
            }
        }
    }
}

/// Marks an ambient-occlusion ray in `ScatteredShadows::event`.
pub(super) const AO_EVENT: u32 = u32::MAX;

/// Marks a ray that ended on an area light in `HitSoa::tri`.
pub(super) const EMITTER_HIT: u32 = NO_HIT - 1;

/// Most scattered shadow rays traced at once: the surfaces of a level are taken in chunks that
/// stay below this (a level of a million surfaces with 16 light samples would otherwise hold
/// 16 million rays).
const SCATTERED_CHUNK_RAYS: usize = 1 << 16;

/// Ambient occlusion and area-light shadow rays of the current level's surfaces: generated
/// one surface at a time by the same keyed functions as the reference's
/// (`render::effects`), traced as packets through the scene's tree, and the unblocked ones'
/// contributions added; in chunks of surfaces of at most [`SCATTERED_CHUNK_RAYS`] rays.
pub(super) fn scattered_shadows<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    let s = &prep.scene.settings;
    let ao = if prep.occlusion { s.ao_samples } else { 0 };
    let per_surface = ao as usize + prep.scene.area_lights.len() * s.light_samples as usize;
    let chunk = (SCATTERED_CHUNK_RAYS / per_surface.max(1)).max(1);
    let count = sc.surfaces.len();
    for first in (0..count).step_by(chunk) {
        scattered_chunk::<L>(prep, sc, level, first..(first + chunk).min(count));
    }
}

/// [`scattered_shadows`] for the surfaces `range`.
fn scattered_chunk<L: Lanes>(
    prep: &Prepared,
    sc: &mut Scratch,
    level: u32,
    range: std::ops::Range<usize>,
) {
    let s = &prep.scene.settings;
    let sf = &sc.surfaces;
    let batch = &sc.current;
    let ex = &mut sc.scattered;
    ex.clear();
    let ao = if prep.occlusion { s.ao_samples } else { 0 };
    let per_surface = ao as usize + prep.scene.area_lights.len() * s.light_samples as usize;
    ex.rays.reset(range.len() * per_surface, L::N);
    {
        let mut rays = ex.rays.slices();
        let mut k = 0;
        for (j, si) in sf.info[range.clone()]
            .iter()
            .enumerate()
            .map(|(j, si)| (j + range.start, si))
        {
            if si.material == NO_MATERIAL {
                continue;
            }
            let m = &prep.materials[si.material as usize];
            let pk = pixel_key(prep, sc.tile, si.pixel);
            let key = batch.keys[j];
            let (p, n, d) = (sf.p(j), sf.n(j), sf.d(j));
            let ng = sf.ng(j, prep.smooth);
            let so = sf.shadow_p(j, prep.smooth) + ng * sf.offset[j];
            let (n64, ng64, so64) = (n.as_dvec3(), ng.as_dvec3(), so.as_dvec3());
            let (kd_texel, ks_texel, ka_texel) = sf.tints(j, prep.textured);
            if ao > 0 && m.ambient != Vec3::ZERO {
                let share = si.weight * m.ambient * ka_texel / ao as f32;
                for i in 0..ao {
                    let dir = occlusion_direction(&pk, key, i, ng64).as_vec3();
                    rays.set(k, so, dir, s.ao_distance);
                    ex.pixel.push(si.pixel);
                    ex.contribution.push(share);
                    ex.event.push((AO_EVENT, i));
                    k += 1;
                }
            }
            let sp = ShadingPoint {
                p: p.as_dvec3(),
                n: n64,
                d: d.as_dvec3(),
                kd: (m.kd * kd_texel * m.diffuse_share(d, n, ng, sf.entering(j))).as_dvec3(),
                ks: (m.ks * ks_texel).as_dvec3(),
                ns: m.ns as f64,
                highlight: m.ks_light != Vec3::ZERO,
            };
            for (qi, quad) in prep.scene.area_lights.iter().enumerate() {
                for jj in 0..s.light_samples {
                    let q = area_light_point(&pk, key, qi, jj, s.light_samples, quad);
                    let Some(term) = area_light_term(s.physical, quad, s.light_samples, q, &sp)
                    else {
                        continue;
                    };
                    let to_light = q - so64;
                    let dist = to_light.length();
                    let dir = to_light / dist;
                    let (t_min, t_max) = shadow_segment(so64, q, dist);
                    // The segment (t_min, t_max) from `so`, as a ray from its start.
                    let start = (so64 + dir * t_min).as_vec3();
                    rays.set(k, start, dir.as_vec3(), (t_max - t_min) as f32);
                    ex.pixel.push(si.pixel);
                    ex.contribution.push(si.weight * term.as_vec3());
                    ex.event.push((qi as u32, jj));
                    k += 1;
                }
            }
        }
        ex.len = k;
    }
    ex.rays.finish(ex.len, L::N);
    if ex.len == 0 {
        return;
    }
    trace_occluded::<L>(&prep.accel, &ex.rays, &mut sc.blocked);
    let ao_rays = ex.event[..ex.len]
        .iter()
        .filter(|e| e.0 == AO_EVENT)
        .count() as u64;
    sc.rays.occlusion += ao_rays;
    sc.rays.shadow += ex.len as u64 - ao_rays;
    let record = prep.selection.record_paths;
    for i in 0..ex.len {
        let px = ex.pixel[i] as usize;
        let blocked = sc.blocked[i] != 0;
        if record {
            let event = match ex.event[i] {
                (AO_EVENT, r) => path::occlusion(level, r, blocked),
                (qi, j) => path::area_shadow(level, qi as usize, j, blocked),
            };
            sc.path[px] = sc.path[px].wrapping_add(event);
        }
        if !blocked {
            sc.accum[px] += ex.contribution[i];
        }
    }
}
