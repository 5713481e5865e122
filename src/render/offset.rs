//! The self-intersection rule shared by every engine, so that they spawn the same rays.
//!
//! A secondary ray starts at the hit point moved along the geometric normal (towards the side
//! the new ray leaves by) by [`OFFSET_ULPS`] single-precision ULPs of the largest coordinate
//! magnitude involved in computing the hit point: the ray's origin and the hit point itself.
//! The error of a computed hit point `o + t·d` is a few ULPs of exactly that magnitude, so the
//! offset scales with the scene (no global epsilon) and is far below any feature size a scene
//! in f32 can represent at that magnitude. A shadow ray tests the segment from that origin to
//! the light trimmed at both ends by the offset of the larger of the two magnitudes: at the
//! light's end so that a light lying on a surface is not shadowed by that surface, at the
//! surface's end so that an engine may trace the segment from the light (the packet engine
//! does) without its larger rounding there (about the light distance's ULPs) reaching back to
//! the surface: with a light 1000 units away at 80 degrees from the normal, tracing from the
//! light without that trim shadowed 25 of 9216 lit floor pixels (`tests/stress.rs`).

use glam::DVec3;

use crate::accel::Lanes;

/// How many f32 ULPs of the working magnitude a spawned origin is moved off its surface.
pub const OFFSET_ULPS: f64 = 64.0;

/// The f32 unit in the last place at magnitude `x` (x >= 0): 2^(exponent(x) - 23), with
/// magnitudes below `f32::MIN_POSITIVE` treated as `f32::MIN_POSITIVE`.
pub fn ulp_f32(x: f64) -> f64 {
    let x = (x.abs() as f32).max(f32::MIN_POSITIVE);
    let exponent = ((x.to_bits() >> 23) & 0xff) as i32 - 127;
    2f64.powi(exponent - 23)
}

/// The distance a point computed from magnitudes up to `magnitude` is moved off a surface.
pub fn offset_distance(magnitude: f64) -> f64 {
    OFFSET_ULPS * ulp_f32(magnitude)
}

/// The origin of a ray spawned at hit point `p` (reached by a ray from `from`), moved along the
/// unit normal `n` (pointing to the side the new ray leaves by).
pub fn spawn_origin(p: DVec3, from: DVec3, n: DVec3) -> DVec3 {
    let magnitude = p.abs().max_element().max(from.abs().max_element());
    p + n * offset_distance(magnitude)
}

/// The part of a shadow ray from `origin` towards `light` (at distance `dist`) that is tested
/// for occluders: (trim, dist − trim), trimmed at both ends by the offset of the larger
/// magnitude.
pub fn shadow_segment(origin: DVec3, light: DVec3, dist: f64) -> (f64, f64) {
    let magnitude = origin.abs().max_element().max(light.abs().max_element());
    let trim = offset_distance(magnitude);
    (trim, dist - trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulp_matches_f32_spacing() {
        for x in [1.0f32, 1.5, 5.0, 1e-3, 1e4, 3.0e7] {
            let next = f32::from_bits(x.to_bits() + 1);
            assert_eq!(ulp_f32(x as f64), (next - x) as f64, "at {x}");
        }
    }

    #[test]
    fn offset_scales_with_magnitude() {
        let a = offset_distance(5.0);
        let b = offset_distance(5.0e3);
        assert!((b / a - 1024.0).abs() < 1e-9, "{a} {b}");
        // At the seed room's scale the offset is tens of micrometres: far below its 1 cm gap.
        assert!(a < 1e-4 && a > 1e-6, "{a}");
    }
}

/// [`offset_distance_f32`] for `L` lanes at once.
#[inline(always)]
pub fn offset_distance_lanes<L: Lanes>(magnitude: L) -> L {
    magnitude
        .abs()
        .max(L::splat(f32::MIN_POSITIVE))
        .exponent_power()
        * L::splat(OFFSET_ULPS as f32 * f32::EPSILON)
}

/// [`offset_distance`] in f32 arithmetic, for the packet engine: 64 ULPs of `magnitude` is
/// its power-of-two exponent times 64 · 2⁻²³ (exact).
#[inline(always)]
pub fn offset_distance_f32(magnitude: f32) -> f32 {
    let m = magnitude.abs().max(f32::MIN_POSITIVE);
    let power_of_two = f32::from_bits(m.to_bits() & 0x7f80_0000);
    power_of_two * (OFFSET_ULPS as f32 * f32::EPSILON)
}

#[cfg(test)]
mod f32_tests {
    use super::*;

    #[test]
    fn f32_offset_equals_f64_offset() {
        for x in [0.0f32, 1e-40, 1e-3, 0.75, 1.0, 4.999, 5.0, 1e4, 3e38] {
            assert_eq!(
                offset_distance_f32(x) as f64,
                offset_distance(x as f64),
                "at {x}"
            );
        }
    }
}
