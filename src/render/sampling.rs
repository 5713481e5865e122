//! Deterministic sampling: a counter-based random number generator keyed on
//! (seed, pixel x, pixel y, sample index, dimension), so every random choice depends only on
//! what it is for — the same image for any thread count, tile size or packet width — and
//! stratified sample positions inside a pixel for anti-aliasing.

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

/// splitmix64's finaliser: a bijection on u64 with good avalanche.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Position of sample `i` of `spp` in pixel (`x`, `y`), as an offset in [0, 1)² from the pixel's
/// corner. One sample is the pixel centre. Otherwise the samples are stratified and jittered:
/// on a k x k grid when spp = k², else "N-rooks" (one sample in each of spp columns and in each
/// of spp rows, rows assigned by a seeded rotation), each jittered inside its cell.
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
    let shift = (uniform(seed, x, y, 0, 2) * spp as f64) as u32 % spp;
    let row = (i + shift) % spp;
    ((i as f64 + jx) / spp as f64, (row as f64 + jy) / spp as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
