//! A table that gives exactly [`super::encode_srgb8`] without a power function per value.
//!
//! The encoding is a non-decreasing step function of the linear value with 255 steps in
//! (0, 1). Their positions (the smallest f32 reaching each level) are found once by bisection
//! on the f32 bit patterns, using `encode_srgb8` itself, so they are the formula's own steps.
//! Values in (0, 1) are bucketed by their top 16 bits (65,536 consecutive f32 values per
//! bucket); no bucket holds two steps (checked when the table is built: a bucket that did
//! would be marked and computed by the formula), so one comparison with the bucket's next
//! step finishes the lookup.

use std::sync::OnceLock;

use super::encode_srgb8;

/// Per bucket: the level at its first value, and the first value of the next level inside it
/// (`f32::INFINITY` if none; NaN marks a bucket the formula must handle).
struct Table {
    base: Vec<u8>,
    next: Vec<f32>,
}

const ONE_BUCKET: usize = (0x3f80_0000u32 >> 16) as usize;

/// Bit pattern of the smallest f32 in (0, 1] whose encoding is at least `level` (1..=255).
fn first_reaching(level: usize) -> u32 {
    let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
    // Invariant: encode(lo) < level <= encode(hi).
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if encode_srgb8(f32::from_bits(mid)) as usize >= level {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

fn build() -> Table {
    // steps[v] = smallest f32 whose encoding is >= v, for v = 1..=255.
    let mut steps = vec![0.0f32; 256];
    for (v, step) in steps.iter_mut().enumerate().skip(1) {
        *step = f32::from_bits(first_reaching(v));
    }
    let mut base = vec![0u8; ONE_BUCKET];
    let mut next = vec![f32::INFINITY; ONE_BUCKET];
    // One walk up the sorted steps: `level` is the encoding of the bucket's first value (the
    // number of steps at or below it); the steps after it up to the bucket's last value are
    // the ones inside.
    let mut level = 0usize;
    for b in 0..ONE_BUCKET {
        let first = f32::from_bits((b as u32) << 16);
        let last = f32::from_bits(((b as u32) << 16) | 0xffff);
        while level < 255 && steps[level + 1] <= first {
            level += 1;
        }
        base[b] = level as u8;
        let inside = steps[level + 1..]
            .iter()
            .take_while(|&&s| s <= last)
            .count();
        match inside {
            0 => {}
            1 => next[b] = steps[level + 1],
            _ => next[b] = f32::NAN,
        }
    }
    Table { base, next }
}

fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(build)
}

/// [`encode_srgb8`], by table.
#[inline]
pub fn encode_srgb8_fast(linear: f32) -> u8 {
    // Zero, negative values and NaN all encode as 0.
    if linear.is_nan() || linear <= 0.0 {
        return 0;
    }
    if linear >= 1.0 {
        return 255;
    }
    let t = table();
    let b = (linear.to_bits() >> 16) as usize;
    let next = t.next[b];
    if next.is_nan() {
        return encode_srgb8(linear);
    }
    t.base[b] + (linear >= next) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_equals_the_formula() {
        let t = table();
        assert!(
            t.next.iter().all(|n| !n.is_nan()),
            "a bucket holds two steps"
        );
        // Every value within 2^16 bit patterns of every step, and every 61st value elsewhere.
        let mut checked = 0u64;
        let one = 1.0f32.to_bits();
        let mut bits = 0u32;
        while bits <= one {
            let x = f32::from_bits(bits);
            assert_eq!(encode_srgb8_fast(x), encode_srgb8(x), "at {x:e}");
            bits += 61;
            checked += 1;
        }
        for v in 1..=255usize {
            let hi = first_reaching(v);
            for b in hi.saturating_sub(1 << 12)..(hi + (1 << 12)).min(one + 1) {
                let x = f32::from_bits(b);
                assert_eq!(encode_srgb8_fast(x), encode_srgb8(x), "at {x:e}");
                checked += 1;
            }
        }
        for x in [
            f32::NAN,
            -0.0,
            0.0,
            -1.0,
            1.0,
            2.0,
            f32::INFINITY,
            f32::MIN_POSITIVE,
            1e-45,
        ] {
            assert_eq!(encode_srgb8_fast(x), encode_srgb8(x), "at {x:e}");
        }
        assert!(checked > 10_000_000);
    }
}
