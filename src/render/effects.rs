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
/// `I / r²` (physical mode), the BRDF is Phong: Whitted `Kd·N·L + Ks·(R·V)^Ns`, physical
/// `(Kd/π + Ks·(Ns + 2)/(2π)·(R·V)^Ns)·N·L`.
pub fn phong_term(
    physical: bool,
    sp: &ShadingPoint,
    l: DVec3,
    n_dot_l: f64,
    radiance_in: DVec3,
) -> DVec3 {
    let mut spec = 0.0;
    if sp.highlight {
        let r = sp.n * (2.0 * n_dot_l) - l;
        let r_dot_v = -r.dot(sp.d);
        if r_dot_v > 0.0 {
            spec = r_dot_v.powf(sp.ns);
        }
    }
    if physical {
        let pi = std::f64::consts::PI;
        radiance_in * (sp.kd / pi + sp.ks * ((sp.ns + 2.0) / (2.0 * pi) * spec)) * n_dot_l
    } else {
        radiance_in * (sp.kd * n_dot_l + sp.ks * spec)
    }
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

/// Diffuse inter-reflection sample `i` of `samples` at a hit of `level` with normal `n` and
/// diffuse colour `kd`: the child's key, direction (cosine-weighted about `n`) and weight
/// relative to the parent's (`kd / samples`, divided by the survival probability past
/// [`RUSSIAN_ROULETTE_LEVEL`]), or `None` when the roulette ends it.
pub fn diffuse_child(
    pk: &PixelKey,
    parent: u64,
    i: u32,
    samples: u32,
    level: u32,
    n: DVec3,
    kd: DVec3,
) -> Option<(u64, DVec3, DVec3)> {
    let key = child_key(parent, slot::DIFFUSE + i);
    let mut weight = kd / samples as f64;
    if level >= RUSSIAN_ROULETTE_LEVEL {
        let survive = kd.max_element().min(1.0);
        if survive <= 0.0 || pk.uniform(key, slot::ROULETTE) >= survive {
            return None;
        }
        weight /= survive;
    }
    let (u1, u2) = pk.pair(key, 0);
    Some((key, cosine_power(n, 1.0, u1, u2), weight))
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

/// What one area-light sample at `q` adds to the point `sp` if the segment is unblocked: the
/// light's radiance through the Phong BRDF, with in physical mode the geometry term
/// cos θ_light / r² and the area over the sample count, in Whitted mode a point light of
/// colour radiance / samples. `None` when the point does not face the sample or the sample's
/// emitting side does not face the point.
pub fn area_light_term(
    physical: bool,
    quad: &QuadLight,
    samples: u32,
    q: DVec3,
    sp: &ShadingPoint,
) -> Option<DVec3> {
    let to_q = q - sp.p;
    let dist2 = to_q.length_squared();
    let l = to_q / dist2.sqrt();
    let n_dot_l = sp.n.dot(l);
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
    Some(phong_term(physical, sp, l, n_dot_l, radiance_in))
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
            .filter_map(|k| diffuse_child(&pk, k, 0, 1, RUSSIAN_ROULETTE_LEVEL, DVec3::Z, kd))
            .map(|c| c.2)
            .sum();
        let mean = total.x / n as f64;
        assert!((mean - 0.4).abs() < 0.02, "{mean}");
    }
}
