//! A table that gives exactly [`super::encode_srgb8`] without a power function per value.
//!
//! The encoding is a non-decreasing step function of the linear value with 255 steps in
//! (0, 1). Their positions (the smallest f32 reaching each level) are found once by bisection
//! on the f32 bit patterns, using `encode_srgb8` itself, so they are the formula's own steps.
//! Values in (0, 1) are bucketed by their top 16 bits (65,536 consecutive f32 values per
//! bucket), from the first step's bucket on (everything below it encodes as 0); no bucket
//! holds two steps (checked when the table is built: a bucket that did would be marked and
//! computed by the formula), so one comparison with the bucket's next step finishes the
//! lookup.

use std::sync::OnceLock;

use glam::Vec3;

use super::encode_srgb8;

/// The buckets from the one holding the first step (the smallest value encoding as 1) up to
/// 1.0's: below `low` every value (zero, negative, NaN) encodes as 0, and only these 1.7 k
/// buckets hold steps, so the table is 7 KB and stays in L1 while a band is encoded.
struct Table {
    /// The smallest f32 encoding as 1.
    low: f32,
    /// The bucket of `low`.
    first: u32,
    /// Per bucket from `first`: the level at its first value (bits 0-7), [`FORMULA`] for a
    /// bucket holding two steps, and from bit [`NEXT_SHIFT`] the low 16 bits of the next
    /// step inside it (`0x1_0000`, past every value, if none).
    entries: Vec<u32>,
}

const ONE_BUCKET: u32 = 0x3f80_0000u32 >> 16;
const FORMULA: u32 = 1 << 8;
const NEXT_SHIFT: u32 = 12;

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
    let first = steps[1].to_bits() >> 16;
    // One walk up the sorted steps: `level` is the encoding of the bucket's first value (the
    // number of steps at or below it); the steps after it up to the bucket's last value are
    // the ones inside.
    let mut level = 0usize;
    let entries = (first..ONE_BUCKET)
        .map(|b| {
            let first_value = f32::from_bits(b << 16);
            let last_value = f32::from_bits((b << 16) | 0xffff);
            while level < 255 && steps[level + 1] <= first_value {
                level += 1;
            }
            let mut inside = steps[level + 1..].iter().take_while(|&&s| s <= last_value);
            let next = match (inside.next(), inside.next()) {
                (None, _) => 0x1_0000,
                (Some(step), None) => step.to_bits() & 0xffff,
                (Some(_), Some(_)) => return level as u32 | FORMULA,
            };
            level as u32 | next << NEXT_SHIFT
        })
        .collect();
    Table {
        low: steps[1],
        first,
        entries,
    }
}

fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(build)
}

impl Table {
    #[inline(always)]
    fn encode(&self, linear: f32) -> u8 {
        // Zero, negative values, NaN and values below the first step all encode as 0.
        if linear.is_nan() || linear < self.low {
            return 0;
        }
        if linear >= 1.0 {
            return 255;
        }
        let bits = linear.to_bits();
        let e = self.entries[((bits >> 16) - self.first) as usize];
        if e & FORMULA != 0 {
            return encode_srgb8(linear);
        }
        e as u8 + ((bits & 0xffff) >= e >> NEXT_SHIFT) as u8
    }
}

/// [`encode_srgb8`], by table.
#[inline]
pub fn encode_srgb8_fast(linear: f32) -> u8 {
    table().encode(linear)
}

/// [`encode_srgb8`] of every channel of `pixels` into `out` (RGB, 3 bytes a pixel), the
/// table looked up once.
pub fn encode_srgb8_pixels(pixels: &[Vec3], out: &mut [u8]) {
    let t = table();
    for (o, p) in out.chunks_exact_mut(3).zip(pixels) {
        o[0] = t.encode(p.x);
        o[1] = t.encode(p.y);
        o[2] = t.encode(p.z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_equals_the_formula() {
        let t = table();
        assert!(
            t.entries.iter().all(|e| e & FORMULA == 0),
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
