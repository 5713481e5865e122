//! The sampled effects both engines share: glossy reflection, diffuse inter-reflection,
//! ambient occlusion, area lights, and the light terms of both shading modes.
//!
//! Everything here is scalar f64 and keyed: a sample's direction depends only on the seed, the
//! pixel, the ray's path key and what the sample is for ([`super::sampling`]), so the two
//! engines, which visit rays in different orders, draw the same rays. The packet engine calls
//! these from its scalar spawn and light passes; only the geometry of tracing differs.

use glam::DVec3;

use super::sampling::{child_key, cosine_power, path_uniform, slot, stratified};
use crate::scene::{QuadLight, RUSSIAN_ROULETTE_LEVEL};

/// The pixel a ray belongs to and the seed: with a path key, what a random number is keyed on.
#[derive(Clone, Copy, Debug)]
pub struct PixelKey {
    pub seed: u64,
    pub x: u32,
    pub y: u32,
}

impl PixelKey {
    pub fn uniform(&self, key: u64, dim: u32) -> f64 {
        path_uniform(self.seed, self.x, self.y, key, dim)
    }

    fn pair(&self, key: u64, dim: u32) -> (f64, f64) {
        (self.uniform(key, dim), self.uniform(key, dim + 1))
    }
}

/// A surface point as the light terms see it: where it is, which way it faces (towards the
/// incoming ray), the direction it is seen along, and its Phong material.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    pub p: DVec3,
    /// The shading normal (interpolated, or the geometric one on flat triangles).
    pub n: DVec3,
    pub d: DVec3,
    pub kd: DVec3,
    pub ks: DVec3,
    pub ns: f64,
    /// Whether the material has a highlight at all.
    pub highlight: bool,
}

/// The light the point receives from a source at unit direction `l`, `n_dot_l` > 0:
/// `radiance_in` is the light's colour (Whitted mode) or its irradiance-producing term
/// `I / r²` (physical mode). Whitted: `Kd·N·L + Ks·(R·V)^Ns`. Physical:
/// `Kd/π·N·L + Ks·P(l)` with the Phong lobe as a density of directions,
/// P(l) = (Ns + 1)/(2π)·max(0, R·V)^Ns, so that the specular BSDF Ks·P(l)/(N·L) times N·L
/// leaves no cosine: the same lobe the inter-reflection rays sample ([`diffuse_child`]), with
/// albedo Ks times the part of the lobe above the surface (README, "Physical mode").
pub fn phong_term(
    physical: bool,
    point: &ShadingPoint,
    l: DVec3,
    n_dot_l: f64,
    radiance_in: DVec3,
) -> DVec3 {
    let mut spec = 0.0;
    if point.highlight {
        let r = point.n * (2.0 * n_dot_l) - l;
        let r_dot_v = -r.dot(point.d);
        if r_dot_v > 0.0 {
            // R·V can round above 1, and (1 + ε)^Ns is infinite for a large Ns.
            spec = r_dot_v.min(1.0).powf(point.ns);
        }
    }
    if physical {
        let pi = std::f64::consts::PI;
        radiance_in * (point.kd * (n_dot_l / pi) + point.ks * (lobe_norm(point.ns) * spec))
    } else {
        radiance_in * (point.kd * n_dot_l + point.ks * spec)
    }
}

/// (Ns + 1)/(2π), the normalisation of the Phong lobe max(0, cos α)^Ns as a density of
/// directions (finite for every Ns the loader accepts, at most [`crate::scene::material::MAX_NS`]).
pub fn lobe_norm(ns: f64) -> f64 {
    (ns + 1.0) / std::f64::consts::TAU
}

/// The direction of glossy sample `i` of a reflection around the mirror direction `r`, from
/// the Phong lobe of exponent `ns` (density ∝ cos^Ns about `r`): `None` when it points below the
/// surface of normal `n` (the lobe is clipped by the surface: that sample brings nothing).
pub fn glossy_direction(
    pk: &PixelKey,
    parent: u64,
    i: u32,
    r: DVec3,
    n: DVec3,
    ns: f64,
) -> (u64, Option<DVec3>) {
    let key = child_key(parent, slot::GLOSSY + i);
    let (u1, u2) = pk.pair(key, 0);
    let dir = cosine_power(r, ns, u1, u2);
    (key, (dir.dot(n) > 0.0).then_some(dir))
}

/// The Phong lobe an inter-reflection sample may take instead of the diffuse one (physical
/// mode, Phong materials): reflectance `ks` about the mirror direction `r`, exponent `ns`.
#[derive(Clone, Copy, Debug)]
pub struct SpecularLobe {
    pub r: DVec3,
    pub ks: DVec3,
    pub ns: f64,
}

/// Inter-reflection sample `i` of `samples` at a hit of `level` with shading normal `n`,
/// geometric normal `ng` and diffuse colour `kd`: the child's key, direction and weight
/// relative to the parent's, or `None` when the roulette ends it or the sample points below
/// the geometric surface (a lobe's may; a cosine one about a shading normal may too). Without `lobe`: a
/// cosine-weighted direction about `n` of weight `kd / samples`. With it, the BSDF
/// Kd/π + Ks·P/cos is sampled as a mixture: the diffuse part with probability
/// p = max(Kd) / (max(Kd) + max(Ks)) (weight Kd / p), else the lobe (density P, weight
/// Ks / (1 − p)); the lobe's samples below the surface bring nothing, which is its albedo's
/// loss. Past [`RUSSIAN_ROULETTE_LEVEL`] the sample survives with probability
/// max(Kd + Ks) (at most 1) and is weighted up by its inverse.
#[allow(clippy::too_many_arguments)]
pub fn diffuse_child(
    pk: &PixelKey,
    parent: u64,
    i: u32,
    samples: u32,
    level: u32,
    (n, ng): (DVec3, DVec3),
    kd: DVec3,
    lobe: Option<SpecularLobe>,
) -> Option<(u64, DVec3, DVec3)> {
    let key = child_key(parent, slot::DIFFUSE + i);
    let lobe = lobe.filter(|l| l.ks != DVec3::ZERO);
    let ks = lobe.map_or(DVec3::ZERO, |l| l.ks);
    // Which lobe, and its reflectance over the probability of choosing it.
    let (reflectance, axis, exponent) = match lobe {
        None => (kd, n, 1.0),
        Some(l) => {
            let p_diffuse = kd.max_element() / (kd.max_element() + ks.max_element());
            if pk.uniform(key, slot::LOBE) < p_diffuse {
                (kd / p_diffuse, n, 1.0)
            } else {
                (ks / (1.0 - p_diffuse), l.r, l.ns)
            }
        }
    };
    let mut weight = reflectance / samples as f64;
    if level >= RUSSIAN_ROULETTE_LEVEL {
        let survive = (kd + ks).max_element().min(1.0);
        if survive <= 0.0 || pk.uniform(key, slot::ROULETTE) >= survive {
            return None;
        }
        weight /= survive;
    }
    let (u1, u2) = pk.pair(key, 0);
    let dir = cosine_power(axis, exponent, u1, u2);
    // A diffuse direction about the geometric normal is above the surface by construction.
    (axis == ng || dir.dot(ng) > 0.0).then_some((key, dir, weight))
}

/// Direction of ambient-occlusion ray `i` at a hit of normal `n` (cosine-weighted).
pub fn occlusion_direction(pk: &PixelKey, key: u64, i: u32, n: DVec3) -> DVec3 {
    let (u1, u2) = pk.pair(key, slot::AO + 2 * i);
    cosine_power(n, 1.0, u1, u2)
}

/// Point `j` of `samples` on area light `light_index`, stratified over the quad.
pub fn area_light_point(
    pk: &PixelKey,
    key: u64,
    light_index: usize,
    j: u32,
    samples: u32,
    quad: &QuadLight,
) -> DVec3 {
    let dim = slot::LIGHT + 2 * (light_index as u32 * samples + j);
    let shift = pk.uniform(key, slot::LIGHT - 1 - light_index as u32);
    let (a, b) = stratified(j, samples, pk.pair(key, dim), shift);
    quad.corner.as_dvec3() + quad.edge_a.as_dvec3() * a + quad.edge_b.as_dvec3() * b
}

/// What one area-light sample at `q` adds to `point` if the segment is unblocked: the
/// light's radiance through the Phong BRDF, with in physical mode the geometry term
/// cos θ_light / r² and the area over the sample count, in Whitted mode a point light of
/// colour radiance / samples. `None` when the point does not face the sample or the sample's
/// emitting side does not face the point.
pub fn area_light_term(
    physical: bool,
    quad: &QuadLight,
    samples: u32,
    q: DVec3,
    point: &ShadingPoint,
) -> Option<DVec3> {
    let to_q = q - point.p;
    let dist2 = to_q.length_squared();
    let l = to_q / dist2.sqrt();
    let n_dot_l = point.n.dot(l);
    let cos_light = -quad.normal().as_dvec3().dot(l);
    if n_dot_l <= 0.0 || cos_light <= 0.0 || !dist2.is_finite() || dist2 == 0.0 {
        return None;
    }
    let le = quad.radiance.as_dvec3() / samples as f64;
    let radiance_in = if physical {
        le * (quad.area() as f64 * cos_light / dist2)
    } else {
        le
    };
    Some(phong_term(physical, point, l, n_dot_l, radiance_in))
}

/// Where the ray from `o` along `d` meets the emitting side of `quad`, if before `t_max`.
pub fn quad_hit(quad: &QuadLight, o: DVec3, d: DVec3, t_max: f64) -> Option<f64> {
    let (c, a, b) = (
        quad.corner.as_dvec3(),
        quad.edge_a.as_dvec3(),
        quad.edge_b.as_dvec3(),
    );
    let normal = a.cross(b);
    let denom = normal.dot(d);
    if denom >= 0.0 {
        return None; // parallel, or seen from behind (lights emit from one side)
    }
    let t = normal.dot(c - o) / denom;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    // Coordinates of the hit in the (a, b) frame.
    let h = o + d * t - c;
    let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
    let (ha, hb) = (h.dot(a), h.dot(b));
    let det = aa * bb - ab * ab;
    let u = (ha * bb - hb * ab) / det;
    let v = (hb * aa - ha * ab) / det;
    ((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some(t)
}

/// The radiance a ray from `o` along `d` sees of the area lights before `t_max`: the
/// nearest emitting quad's, with its distance.
pub fn emitter_seen(lights: &[QuadLight], o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, DVec3)> {
    let mut best: Option<(f64, DVec3)> = None;
    for q in lights {
        let limit = best.map_or(t_max, |b| b.0);
        if let Some(t) = quad_hit(q, o, d, limit) {
            best = Some((t, q.radiance.as_dvec3()));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn unit_quad() -> QuadLight {
        // z = 0, emitting towards +z (x × y).
        QuadLight {
            corner: Vec3::new(-0.5, -0.5, 0.0),
            edge_a: Vec3::X,
            edge_b: Vec3::Y,
            radiance: Vec3::ONE,
        }
    }

    #[test]
    fn quads_are_hit_from_the_front_only() {
        let q = unit_quad();
        let t = quad_hit(&q, DVec3::new(0.2, 0.1, 2.0), -DVec3::Z, f64::INFINITY);
        assert_eq!(t, Some(2.0));
        assert_eq!(
            quad_hit(&q, DVec3::new(0.2, 0.1, -2.0), DVec3::Z, f64::INFINITY),
            None
        );
        assert_eq!(
            quad_hit(&q, DVec3::new(0.7, 0.1, 2.0), -DVec3::Z, f64::INFINITY),
            None
        );
        assert_eq!(
            quad_hit(&q, DVec3::new(0.2, 0.1, 2.0), -DVec3::Z, 1.5),
            None
        );
    }

    #[test]
    fn area_light_points_lie_on_the_quad() {
        let q = unit_quad();
        let pk = PixelKey {
            seed: 3,
            x: 1,
            y: 2,
        };
        for j in 0..16 {
            let p = area_light_point(&pk, 99, 0, j, 16, &q);
            assert!(p.z == 0.0 && p.x.abs() <= 0.5 && p.y.abs() <= 0.5, "{p}");
        }
    }

    /// ∫ f(l)·cos θ_l dω over the sphere of light directions, by the midpoint rule in polar
    /// coordinates about `axis` (the lobe's axis, so that a narrow lobe is resolved), f·cos
    /// taken from `phong_term` with unit incoming radiance.
    fn albedo_by_quadrature(point: &ShadingPoint, axis: DVec3) -> DVec3 {
        integrate_above(point.n, axis, |l, n_dot_l| {
            phong_term(true, point, l, n_dot_l, DVec3::ONE)
        })
    }

    /// ∫ g(ω, n·ω) dω over the directions above the surface of normal `n`, by the midpoint
    /// rule in polar coordinates about `axis`.
    fn integrate_above(n: DVec3, axis: DVec3, g: impl Fn(DVec3, f64) -> DVec3) -> DVec3 {
        let (t, b) = crate::render::sampling::basis(axis);
        let (na, np) = (6000, 256);
        // α spaced finely near the axis: α = π·s², s uniform.
        let mut sum = DVec3::ZERO;
        for i in 0..na {
            let s = (i as f64 + 0.5) / na as f64;
            let alpha = std::f64::consts::PI * s * s;
            let d_alpha = std::f64::consts::PI * 2.0 * s / na as f64;
            for j in 0..np {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
                let l = t * (alpha.sin() * phi.cos())
                    + b * (alpha.sin() * phi.sin())
                    + axis * alpha.cos();
                let n_dot_l = n.dot(l);
                if n_dot_l <= 0.0 {
                    continue;
                }
                let d_omega = alpha.sin() * d_alpha * std::f64::consts::TAU / np as f64;
                sum += g(l, n_dot_l) * d_omega;
            }
        }
        sum
    }

    /// The physical Phong BSDF's one-bounce energy two ways: what the lights see of it
    /// (`phong_term`, integrated over every light direction by quadrature) and what the
    /// inter-reflection samples carry (`diffuse_child`'s mean weight, the estimator of the
    /// same integral). They must agree, and stay at most Kd + Ks: otherwise direct and
    /// indirect light would be reflected by different BSDFs.
    #[test]
    fn physical_phong_energy_by_quadrature_matches_its_samples() {
        let n = DVec3::Z;
        for (kd, ks, ns) in [
            (0.5, 0.5, 1.0),
            (0.3, 0.7, 20.0),
            (0.0, 1.0, 1000.0),
            (0.9, 0.1, 5.0),
        ] {
            for view_deg in [0.0f64, 45.0, 80.0] {
                let v = view_deg.to_radians();
                // The ray comes in towards the surface; the mirror direction leaves it.
                let d = DVec3::new(v.sin(), 0.0, -v.cos());
                let r = d - n * (2.0 * d.dot(n));
                let point = ShadingPoint {
                    p: DVec3::ZERO,
                    n,
                    d,
                    kd: DVec3::splat(kd),
                    ks: DVec3::splat(ks),
                    ns,
                    highlight: true,
                };
                let diffuse = albedo_by_quadrature(
                    &ShadingPoint {
                        ks: DVec3::ZERO,
                        ..point
                    },
                    n,
                );
                let lobe = albedo_by_quadrature(
                    &ShadingPoint {
                        kd: DVec3::ZERO,
                        ..point
                    },
                    r,
                );
                let quadrature = (diffuse + lobe).x;
                let pk = PixelKey {
                    seed: 7,
                    x: 3,
                    y: 4,
                };
                let lobe_in = Some(SpecularLobe {
                    r,
                    ks: point.ks,
                    ns,
                });
                let count = 200_000;
                let (mut sum, mut sum2) = (0.0, 0.0);
                for k in 0..count {
                    let w = diffuse_child(&pk, k, 0, 1, 0, (n, n), point.kd, lobe_in)
                        .map_or(0.0, |c| c.2.x);
                    sum += w;
                    sum2 += w * w;
                }
                let mean = sum / count as f64;
                let se = ((sum2 / count as f64 - mean * mean) / count as f64).sqrt();
                assert!(
                    (mean - quadrature).abs() < 4.0 * se + 1e-3,
                    "kd {kd} ks {ks} ns {ns} view {view_deg}: sampled {mean} ± {se}, quadrature {quadrature}"
                );
                assert!(quadrature <= kd + ks + 1e-3, "{quadrature} > {}", kd + ks);
                // The diffuse part alone integrates to Kd.
                assert!((diffuse.x - kd).abs() < 1e-3, "{}", diffuse.x);
            }
        }
    }

    /// The glossy lobe's one-bounce energy: its rays carry Ks / N each and those below the
    /// surface are dropped, so the albedo is Ks times the part of P above the surface; the
    /// fraction of `glossy_direction`'s samples kept must be that integral of P.
    #[test]
    fn glossy_lobe_energy_by_quadrature_matches_its_samples() {
        let n = DVec3::Z;
        for ns in [0.0, 1.0, 20.0, 1000.0] {
            for view_deg in [0.0f64, 60.0, 85.0] {
                let v = view_deg.to_radians();
                let d = DVec3::new(v.sin(), 0.0, -v.cos());
                let r = d - n * (2.0 * d.dot(n));
                // The lobe about r, zero behind it (0^0 would be 1).
                let p = |l: DVec3, _: f64| {
                    let c = r.dot(l);
                    DVec3::splat(if c > 0.0 {
                        lobe_norm(ns) * c.powf(ns)
                    } else {
                        0.0
                    })
                };
                let quadrature = integrate_above(n, r, p).x;
                let pk = PixelKey {
                    seed: 5,
                    x: 1,
                    y: 9,
                };
                let count = 100_000;
                let kept = (0..count)
                    .filter(|&k| glossy_direction(&pk, k, 0, r, n, ns).1.is_some())
                    .count() as f64
                    / count as f64;
                let se = (kept * (1.0 - kept) / count as f64).sqrt();
                assert!(
                    (kept - quadrature).abs() < 4.0 * se + 2e-3,
                    "ns {ns} view {view_deg}: kept {kept} ± {se}, quadrature {quadrature}"
                );
                assert!(quadrature <= 1.0 + 1e-3);
            }
        }
    }

    #[test]
    fn roulette_keeps_the_expected_weight() {
        // Past the roulette level, the mean weight over many children is still kd / samples.
        let pk = PixelKey {
            seed: 1,
            x: 0,
            y: 0,
        };
        let kd = DVec3::splat(0.4);
        let n = 20_000;
        let total: DVec3 = (0..n)
            .filter_map(|k| {
                diffuse_child(
                    &pk,
                    k,
                    0,
                    1,
                    RUSSIAN_ROULETTE_LEVEL,
                    (DVec3::Z, DVec3::Z),
                    kd,
                    None,
                )
            })
            .map(|c| c.2)
            .sum();
        let mean = total.x / n as f64;
        assert!((mean - 0.4).abs() < 0.02, "{mean}");
    }
}
