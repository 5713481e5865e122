//! Scalar shading formulas in f64, as the seed room's specification states them: mirror
//! direction, refraction by Snell's law and the exact unpolarised dielectric Fresnel
//! reflectance. The reference renderer calls these; fast paths are tested against them.

use glam::{DVec3, Vec3};

use crate::accel::lanes::{LaneMask, Lanes, arr3};

/// Mirror direction of `d` about unit normal `n`.
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

/// The normal a mirror reflection at a smooth-shaded point uses: the shading normal `ns`, or
/// the geometric normal `ng` (both facing the ray) when the mirror direction about `ns` would
/// leave below the geometric surface. (A reflection into the surface cannot be traced; the
/// geometric mirror is the nearest direction that can. Flat points have `ns = ng`.)
pub fn mirror_normal(d: DVec3, ns: DVec3, ng: DVec3) -> DVec3 {
    if reflect(d, ns).dot(ng) > 0.0 { ns } else { ng }
}

/// The normal and split of a Fresnel event (reflection and refraction from index `n1` into
/// `n2`) at a smooth-shaded point: about the shading normal `ns`, or about the geometric `ng`
/// when about `ns` the reflection would leave below the geometric surface or the transmission
/// stay above it (so that both rays cross, or stay on, the side they must, with weights that
/// still sum to one).
pub fn fresnel_normal(d: DVec3, ns: DVec3, ng: DVec3, n1: f64, n2: f64) -> (DVec3, Refraction) {
    let r = refract(d, ns, n1, n2);
    let reflected_ok = reflect(d, ns).dot(ng) > 0.0;
    let transmitted_ok = r.transmitted.is_none_or(|t| t.dot(ng) < 0.0);
    if ns == ng || (reflected_ok && transmitted_ok) {
        (ns, r)
    } else {
        (ng, refract(d, ng, n1, n2))
    }
}

/// [`mirror_normal`] in f32.
#[inline]
pub fn mirror_normal_f32(d: Vec3, ns: Vec3, ng: Vec3) -> Vec3 {
    if (d - ns * (2.0 * d.dot(ns))).dot(ng) > 0.0 {
        ns
    } else {
        ng
    }
}

/// [`fresnel_normal`] in f32: (normal, reflectance, transmitted direction).
#[inline]
pub fn fresnel_normal_f32(
    d: Vec3,
    ns: Vec3,
    ng: Vec3,
    n1: f32,
    n2: f32,
) -> (Vec3, f32, Option<Vec3>) {
    let (f, t) = refract_f32(d, ns, n1, n2);
    let reflected_ok = (d - ns * (2.0 * d.dot(ns))).dot(ng) > 0.0;
    let transmitted_ok = t.is_none_or(|t| t.dot(ng) < 0.0);
    if ns == ng || (reflected_ok && transmitted_ok) {
        (ns, f, t)
    } else {
        let (f, t) = refract_f32(d, ng, n1, n2);
        (ng, f, t)
    }
}

/// Refraction at a dielectric boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refraction {
    /// Fraction of light reflected, in [0, 1]; 1 under total internal reflection.
    pub reflectance: f64,
    /// Unit transmitted direction; `None` under total internal reflection.
    pub transmitted: Option<DVec3>,
}

/// Refracts unit direction `d` arriving at a surface with unit normal `n` facing it
/// (`d·n <= 0`), going from index `n1` into index `n2`.
pub fn refract(d: DVec3, n: DVec3, n1: f64, n2: f64) -> Refraction {
    if n1 == n2 {
        // An index-matched boundary is no boundary: exactly nothing is reflected (the general
        // formulas would leave a rounding residue of about 1e-32 and spawn a useless ray).
        return Refraction {
            reflectance: 0.0,
            transmitted: Some(d),
        };
    }
    let cos_i = (-d.dot(n)).clamp(0.0, 1.0);
    let eta = n1 / n2;
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return Refraction {
            reflectance: 1.0,
            transmitted: None,
        };
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let reflectance = fresnel_dielectric(cos_i, cos_t, n1, n2);
    let t = d * eta + n * (eta * cos_i - cos_t);
    Refraction {
        reflectance,
        transmitted: Some(t.normalize()),
    }
}

/// Exact unpolarised Fresnel reflectance, the mean of the s and p reflectances, for incidence
/// cosine `cos_i` and transmission cosine `cos_t` from index `n1` into `n2`.
pub fn fresnel_dielectric(cos_i: f64, cos_t: f64, n1: f64, n2: f64) -> f64 {
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
    let f = 0.5 * (rs * rs + rp * rp);
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// [`refract`] in f32 for the packet engine: the same formulas, evaluated in single precision.
/// Returns (reflectance, transmitted direction or `None` under total internal reflection).
#[inline]
pub fn refract_f32(d: Vec3, n: Vec3, n1: f32, n2: f32) -> (f32, Option<Vec3>) {
    if n1 == n2 {
        return (0.0, Some(d));
    }
    let cos_i = (-d.dot(n)).clamp(0.0, 1.0);
    let eta = n1 / n2;
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return (1.0, None);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
    let f = 0.5 * (rs * rs + rp * rp);
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let t = d * eta + n * (eta * cos_i - cos_t);
    (f, Some(t.normalize()))
}

/// [`refract_f32`] for a packet's lanes at once, by the same operations in the same order
/// (products and sums, no fused multiply-add; Rust's `clamp`; glam's `dot` and `normalize`),
/// so every lane's bits are the scalar ones. Per lane: `d`, `n` (unit, facing the ray) and the
/// indices `n1`, `n2`; returns the reflectance, the mask of lanes with a refracted ray (not
/// under total internal reflection) and that direction.
#[inline(always)]
pub fn refract_lanes<L: Lanes>(d: [L; 3], n: [L; 3], n1: L, n2: L) -> (L, L::Mask, [L; 3]) {
    let (zero, one) = (L::splat(0.0), L::splat(1.0));
    let clamp01 = |x: L| {
        let low = x.lt(zero).select(zero, x);
        low.gt(one).select(one, low)
    };
    let same = n1.ge(n2) & n1.le(n2);
    let cos_i = clamp01(-(d[0] * n[0] + d[1] * n[1] + d[2] * n[2]));
    let eta = n1 / n2;
    let sin2_t = eta * eta * (one - cos_i * cos_i);
    let total = sin2_t.ge(one);
    let cos_t = (one - sin2_t).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
    let f = L::splat(0.5) * (rs * rs + rp * rp);
    let f = f.abs().lt(L::splat(f32::INFINITY)).select(clamp01(f), one);
    let k = eta * cos_i - cos_t;
    let t = arr3(|a| d[a] * eta + n[a] * k);
    let recip = one / (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    let t = arr3(|a| same.select(d[a], t[a] * recip));
    let reflectance = same.select(zero, total.select(one, f));
    (reflectance, same | !total, t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::lanes::MAX_LANES;

    #[test]
    fn smooth_normals_never_send_a_ray_to_the_wrong_side() {
        // A grazing ray on a facet whose shading normal leans away from it: about the shading
        // normal the mirror direction would go below the facet, so the geometric one is used.
        let ng = DVec3::Z;
        let ns = DVec3::new(0.3, 0.0, 1.0).normalize();
        let d = DVec3::new(1.0, 0.0, -0.1).normalize();
        assert!(
            reflect(d, ns).dot(ng) < 0.0,
            "the case must need the fallback"
        );
        assert_eq!(mirror_normal(d, ns, ng), ng);
        // A ray where the shading normal is harmless keeps it.
        let steep = DVec3::new(0.2, 0.0, -1.0).normalize();
        assert_eq!(mirror_normal(steep, ns, ng), ns);
        // Fresnel: both rays on their sides, weights from the same normal.
        for (d, n1, n2) in [(d, 1.0, 1.5), (steep, 1.0, 1.5), (d, 1.5, 1.0)] {
            let (n, r) = fresnel_normal(d, ns, ng, n1, n2);
            assert!(reflect(d, n).dot(ng) > 0.0);
            if let Some(t) = r.transmitted {
                assert!(t.dot(ng) < 0.0);
            }
            assert_eq!(r, refract(d, n, n1, n2));
            let (n32, f32_r, _) = fresnel_normal_f32(
                d.as_vec3(),
                ns.as_vec3(),
                ng.as_vec3(),
                n1 as f32,
                n2 as f32,
            );
            assert!((n32.as_dvec3() - n).length() < 1e-6);
            assert!((f32_r as f64 - r.reflectance).abs() < 1e-5);
        }
        assert_eq!(fresnel_normal(d, ns, ng, 1.0, 1.5).0, ng);
        assert_eq!(
            mirror_normal_f32(d.as_vec3(), ns.as_vec3(), ng.as_vec3()),
            ng.as_vec3()
        );
    }

    #[test]
    fn normal_incidence_fresnel_of_glass_is_four_percent() {
        let r = refract(DVec3::NEG_Z, DVec3::Z, 1.0, 1.5);
        // ((1 - 1.5) / (1 + 1.5))^2 = 0.04.
        assert!((r.reflectance - 0.04).abs() < 1e-12, "{}", r.reflectance);
        assert!((r.transmitted.unwrap() - DVec3::NEG_Z).length() < 1e-12);
    }

    #[test]
    fn total_internal_reflection_past_the_critical_angle() {
        let critical = (1.0f64 / 1.5).asin();
        let n = DVec3::Z;
        let at = |theta: f64| DVec3::new(theta.sin(), 0.0, -theta.cos());
        let below = refract(at(critical - 1e-6), n, 1.5, 1.0);
        assert!(below.transmitted.is_some() && below.reflectance < 1.0);
        let past = refract(at(critical + 1e-6), n, 1.5, 1.0);
        assert_eq!(past.reflectance, 1.0);
        assert!(past.transmitted.is_none());
    }

    #[test]
    fn f32_refraction_matches_f64() {
        let n = DVec3::Z;
        for deg in [0.0f64, 10.0, 30.0, 41.0, 41.8, 42.0, 60.0, 89.0] {
            let t = deg.to_radians();
            let d = DVec3::new(t.sin(), 0.0, -t.cos());
            for (n1, n2) in [(1.0, 1.5), (1.5, 1.0), (1.0, 1.0), (1.33, 1.0)] {
                let a = refract(d, n, n1, n2);
                let (f, dir) = refract_f32(d.as_vec3(), n.as_vec3(), n1 as f32, n2 as f32);
                assert!(
                    (a.reflectance - f as f64).abs() < 1e-5,
                    "{deg} {n1} {n2}: {} {f}",
                    a.reflectance
                );
                match (a.transmitted, dir) {
                    (Some(x), Some(y)) => assert!((x - y.as_dvec3()).length() < 1e-5),
                    (None, None) => {}
                    // At the critical angle itself the two precisions may round apart.
                    _ => assert!((deg - 41.8).abs() < 0.1, "{deg} {n1} {n2}"),
                }
            }
        }
    }

    #[test]
    fn snell_holds_and_index_one_passes_straight() {
        let d = DVec3::new(0.5, 0.0, -0.75f64.sqrt());
        let r = refract(d, DVec3::Z, 1.0, 1.5);
        let t = r.transmitted.unwrap();
        assert!((1.0 * d.x - 1.5 * t.x).abs() < 1e-12);
        let same = refract(d, DVec3::Z, 1.0, 1.0);
        assert_eq!(same.reflectance, 0.0);
        assert!((same.transmitted.unwrap() - d).length() < 1e-12);
    }

    /// The packet Fresnel is the scalar one to the bit, at 16 and 32 lanes: both sides of
    /// glass (1.5 and 1/1.5), equal indices, grazing and head-on rays, total internal
    /// reflection.
    #[test]
    fn refract_lanes_are_the_scalar_ones() {
        fn check<L: Lanes>() {
            let mut x = 0x9e37_79b9_7f4a_7c15u64;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
            };
            for round in 0..400 {
                let mut rows = [[0.0f32; MAX_LANES]; 8];
                for lane in 0..L::N {
                    let n = Vec3::new(next(), next(), next()).normalize_or(Vec3::Z);
                    let mut d = Vec3::new(next(), next(), next()).normalize_or(-Vec3::Z);
                    if d.dot(n) > 0.0 {
                        d = -d;
                    }
                    if round % 7 == 0 {
                        d = -n;
                    }
                    let (n1, n2) = match (round + lane) % 4 {
                        0 => (1.0, 1.5),
                        1 => (1.5, 1.0),
                        2 => (1.33, 1.33),
                        _ => (1.0, 2.4),
                    };
                    let v = [d.x, d.y, d.z, n.x, n.y, n.z, n1, n2];
                    for (row, v) in rows.iter_mut().zip(v) {
                        row[lane] = v;
                    }
                }
                let row = |r: usize| L::load(&rows[r]);
                let (f, refracted, t) =
                    refract_lanes::<L>(arr3(row), arr3(|k| row(3 + k)), row(6), row(7));
                let mut out = [[0.0f32; MAX_LANES]; 4];
                f.store(&mut out[0]);
                for k in 0..3 {
                    t[k].store(&mut out[1 + k]);
                }
                for lane in 0..L::N {
                    let at =
                        |r: usize| Vec3::new(rows[r][lane], rows[r + 1][lane], rows[r + 2][lane]);
                    let (want_f, want_t) = refract_f32(at(0), at(3), rows[6][lane], rows[7][lane]);
                    assert_eq!(out[0][lane].to_bits(), want_f.to_bits(), "lane {lane}");
                    assert_eq!(refracted.bitmask() >> lane & 1 == 1, want_t.is_some());
                    if let Some(want_t) = want_t {
                        for k in 0..3 {
                            assert_eq!(out[1 + k][lane].to_bits(), want_t[k].to_bits());
                        }
                    }
                }
            }
        }
        check::<wide::f32x8>();
        check::<wide::f32x16>();
        check::<crate::accel::lanes::F32x32>();
    }
}
