//! Deterministic sampling: a counter-based random number generator keyed on
//! (seed, pixel x, pixel y, sample index, dimension), so every random choice depends only on
//! what it is for — the same image for any thread count, tile size or packet width — and
//! stratified sample positions inside a pixel for anti-aliasing; directions for glossy
//! reflection and diffuse inter-reflection (cosine-power lobes).

use glam::DVec3;

/// A uniform number in [0, 1) for this key. Counter-based: no state, no sequence.
pub fn uniform(seed: u64, x: u32, y: u32, sample: u32, dim: u32) -> f64 {
    let key = [
        seed,
        ((x as u64) << 32) | y as u64,
        ((sample as u64) << 32) | dim as u64,
    ];
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for k in key {
        h = mix(h ^ k);
    }
    // 53 random bits: every f64 in [0, 1) this can return is exact.
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// splitmix64's finaliser: a bijection on u64 with good avalanche (also the hash of
/// `parts`' tile shuffle and `merge`'s digest).
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Position of sample `i` of `spp` in pixel (`x`, `y`), as an offset in [0, 1)² from the pixel's
/// corner. One sample is the pixel centre. Otherwise the samples are stratified and jittered:
/// on a k x k grid when spp = k², else "N-rooks" (one sample in each of spp columns and in each
/// of spp rows, rows assigned by a seeded permutation), each jittered inside its cell.
pub fn pixel_sample(seed: u64, x: u32, y: u32, i: u32, spp: u32) -> (f64, f64) {
    if spp <= 1 {
        return (0.5, 0.5);
    }
    let (jx, jy) = (uniform(seed, x, y, i, 0), uniform(seed, x, y, i, 1));
    let k = (spp as f64).sqrt().round() as u32;
    if k * k == spp {
        let (cx, cy) = (i % k, i / k);
        return ((cx as f64 + jx) / k as f64, (cy as f64 + jy) / k as f64);
    }
    let pattern = (uniform(seed, x, y, 0, 2) * 4_294_967_296.0) as u32;
    let row = permute(i, spp, pattern);
    ((i as f64 + jx) / spp as f64, (row as f64 + jy) / spp as f64)
}

/// A uniform number in [0, 1) for dimension `dim` of the ray whose path key is `key`.
///
/// Path keys name a ray by its ancestry ([`root_key`], [`child_key`]), so both engines, which
/// visit rays in different orders, draw the same number for the same purpose.
pub fn path_uniform(seed: u64, x: u32, y: u32, key: u64, dim: u32) -> f64 {
    let mut h = 0x2545_f491_4f6c_dd1du64;
    for k in [seed, ((x as u64) << 32) | y as u64, key, dim as u64] {
        h = mix(h ^ k);
    }
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The key of the camera ray of pixel sample `sample`.
pub fn root_key(sample: u32) -> u64 {
    mix(0x6a09_e667_f3bc_c909 ^ sample as u64)
}

/// The key of child `slot` of the ray keyed `parent` (see [`slot`] for the numbering).
pub fn child_key(parent: u64, slot: u32) -> u64 {
    mix(parent ^ mix(0xbb67_ae85_84ca_a73b ^ slot as u64))
}

/// Child slots and the dimensions drawn at a hit. Children: 0 the reflection, 1 the
/// refraction, `GLOSSY + i` the glossy samples, `DIFFUSE + i` the inter-reflection samples.
/// Dimensions of the ray's own key: `AO + 2i` (two per occlusion ray), `LIGHT + 2(l·n + j)`
/// (two per area-light sample); a child draws its direction from dimensions 0 and 1 of its own
/// key, and its Russian roulette from dimension 2.
pub mod slot {
    pub const REFLECT: u32 = 0;
    pub const REFRACT: u32 = 1;
    pub const GLOSSY: u32 = 1 << 16;
    pub const DIFFUSE: u32 = 2 << 16;
    pub const AO: u32 = 16;
    pub const LIGHT: u32 = 1 << 20;
    pub const ROULETTE: u32 = 2;
    /// Which lobe an inter-reflection sample takes (physical mode, Phong materials).
    pub const LOBE: u32 = 3;
}

/// Sample `j` of `n` in [0, 1)², stratified: a k x k grid when n = k², else n columns with the
/// rows in a shuffled order; `u` jitters inside the cell, `pattern` (in [0, 1)) chooses the
/// row permutation.
pub fn stratified(j: u32, n: u32, u: (f64, f64), pattern: f64) -> (f64, f64) {
    let k = (n as f64).sqrt().round() as u32;
    if k * k == n {
        return (
            ((j % k) as f64 + u.0) / k as f64,
            ((j / k) as f64 + u.1) / k as f64,
        );
    }
    let row = permute(j, n, (pattern * 4_294_967_296.0) as u32);
    ((j as f64 + u.0) / n as f64, (row as f64 + u.1) / n as f64)
}

/// Element `i` of a pseudo-random permutation of 0..`n` chosen by `pattern`: Kensler's
/// hash-based permutation ("Correlated Multi-Jittered Sampling", Pixar 2013), a bijection on
/// the next power of two, cycle-walked until it lands below `n`. (A rotation of the rows,
/// used before, put N-rooks samples on one diagonal line: their mean kept the error of a
/// line integral however many samples there were.)
pub fn permute(i: u32, n: u32, pattern: u32) -> u32 {
    let p = pattern;
    let mut w = n.max(1) - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let mut i = i;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i + p) % n;
        }
    }
}

/// Two unit vectors completing the unit vector `n` to an orthonormal basis (Duff et al. 2017).
pub fn basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A direction around the unit vector `axis` with density ∝ cos^e θ (θ from the axis):
/// cos θ = u₁^(1/(e+1)), φ = 2π u₂. e = 1 is the cosine-weighted hemisphere.
pub fn cosine_power(axis: DVec3, e: f64, u1: f64, u2: f64) -> DVec3 {
    let cos_t = (1.0 - u1).powf(1.0 / (e + 1.0));
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * u2;
    let (t, b) = basis(axis);
    (t * (sin_t * phi.cos()) + b * (sin_t * phi.sin()) + axis * cos_t).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The camera blocks' shortcut for one sample per pixel (`x as f32 + 0.5` instead of
    /// `pixel_sample`'s offset added in f64 and rounded) is exact on every coordinate an image
    /// can have.
    #[test]
    fn pixel_centres_are_exact_in_f32_on_every_side() {
        for x in 0..=crate::scene::settings::MAX_IMAGE_SIDE {
            let (dx, dy) = pixel_sample(7, x, x, 0, 1);
            assert_eq!((x as f64 + dx) as f32, x as f32 + 0.5);
            assert_eq!((x as f64 + dy) as f32, x as f32 + 0.5);
        }
    }

    #[test]
    fn uniform_is_deterministic_in_range_and_keyed() {
        let a = uniform(1, 2, 3, 4, 5);
        assert_eq!(a, uniform(1, 2, 3, 4, 5));
        assert!((0.0..1.0).contains(&a));
        assert_ne!(a, uniform(2, 2, 3, 4, 5));
        assert_ne!(a, uniform(1, 3, 2, 4, 5));
        assert_ne!(a, uniform(1, 2, 3, 4, 6));
        // Mean and spread of many draws are those of a uniform variable.
        let n = 100_000;
        let v: Vec<f64> = (0..n).map(|i| uniform(7, i, 0, 0, 0)).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            (mean - 0.5).abs() < 0.005 && (var - 1.0 / 12.0).abs() < 0.002,
            "{mean} {var}"
        );
    }

    #[test]
    fn samples_are_stratified() {
        assert_eq!(pixel_sample(0, 5, 5, 0, 1), (0.5, 0.5));
        for spp in [4u32, 9, 16, 5, 7] {
            let pts: Vec<(f64, f64)> = (0..spp).map(|i| pixel_sample(3, 10, 20, i, spp)).collect();
            assert!(
                pts.iter()
                    .all(|&(x, y)| (0.0..1.0).contains(&x) && (0.0..1.0).contains(&y))
            );
            let k = (spp as f64).sqrt().round() as u32;
            let n = if k * k == spp { k } else { spp };
            // Every column and every row of the stratification holds exactly spp / n samples.
            for c in 0..n {
                let col = pts.iter().filter(|p| (p.0 * n as f64) as u32 == c).count();
                let row = pts.iter().filter(|p| (p.1 * n as f64) as u32 == c).count();
                assert_eq!(
                    (col, row),
                    ((spp / n) as usize, (spp / n) as usize),
                    "spp {spp}"
                );
            }
        }
    }

    #[test]
    fn cosine_power_has_the_right_mean_cosine() {
        // E[cos θ] = (e + 1)/(e + 2) for density ∝ cos^e θ over the hemisphere.
        let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
        for e in [1.0, 10.0, 500.0] {
            let n = 20_000;
            let mut sum = 0.0;
            for i in 0..n {
                let d = cosine_power(
                    axis,
                    e,
                    path_uniform(1, 0, 0, i, 0),
                    path_uniform(1, 0, 0, i, 1),
                );
                assert!((d.length() - 1.0).abs() < 1e-9 && d.dot(axis) >= 0.0);
                sum += d.dot(axis);
            }
            let expected = (e + 1.0) / (e + 2.0);
            assert!(
                (sum / n as f64 - expected).abs() < 0.01,
                "e {e}: {} vs {expected}",
                sum / n as f64
            );
        }
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let (t, b) = basis(n);
            for (u, v) in [(t, b), (t, n), (b, n)] {
                assert!(u.dot(v).abs() < 1e-12);
            }
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn stratified_samples_fill_every_cell() {
        for n in [4, 7, 16] {
            let pts: Vec<_> = (0..n).map(|j| stratified(j, n, (0.5, 0.5), 0.3)).collect();
            for &(a, b) in &pts {
                assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
            }
            // One sample per column (and per row) of the strata.
            let k = if n == 4 {
                2
            } else if n == 16 {
                4
            } else {
                n
            };
            let mut cols: Vec<u32> = pts.iter().map(|p| (p.0 * k as f64) as u32).collect();
            cols.sort();
            cols.dedup();
            assert_eq!(cols.len() as u32, k, "n {n}");
        }
    }

    #[test]
    fn permute_is_a_permutation_and_not_a_rotation() {
        for n in [1, 2, 7, 100, 2048] {
            for pattern in [0u32, 12345, 0xdead_beef] {
                let mut seen: Vec<u32> = (0..n).map(|i| permute(i, n, pattern)).collect();
                let rotation = (1..n).all(|i| (seen[i as usize] + n - seen[0]) % n == i);
                seen.sort();
                assert_eq!(seen, (0..n).collect::<Vec<_>>(), "n {n}");
                assert!(n < 7 || !rotation, "n {n}: rows only rotated");
            }
        }
    }
}
