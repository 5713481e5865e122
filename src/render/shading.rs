//! Scalar shading formulas in f64, as `../shared/docs/seed-room.md` states them: mirror
//! direction, refraction by Snell's law and the exact unpolarised dielectric Fresnel
//! reflectance. The reference renderer calls these; fast paths are tested against them.

use glam::{DVec3, Vec3};

/// Mirror direction of `d` about unit normal `n`.
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
