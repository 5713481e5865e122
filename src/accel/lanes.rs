//! `Lanes`: the few SIMD operations the packet kernels need, over `wide`'s 4-, 8- and 16-lane
//! f32 vectors and [`F32x32`] (two 16-lane ones), so the packet width is a type parameter
//! (the widths are measured against each other in PERF.md) rather than code written twice.
//!
//! Comparisons give a [`MaskOps::Mask`] (`MaskOps` is a supertrait of `Lanes`), which
//! [`LaneMask::select`] takes: lane vectors with all bits set (true) or clear (false), as
//! `wide` makes them, except at 16 lanes with AVX-512, where a mask is the 16 bits of a mask
//! register (`Mask16`; 32 lanes hold two masks of 16). A vector mask had to be converted to a
//! mask register for every blend and test and back for every AND: the closest-hit kernel's 44
//! conversions and the shadow kernel's 380 went to 0 and 8, and the seed room and the
//! 1 M-triangle case render 3 % faster (PERF.md, session 18). Triangle ids travel in lanes as
//! raw bits (`splat_bits`), so `select` moves them with the distances they belong to.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use wide::{f32x4, f32x8, f32x16, u32x4, u32x8, u32x16};

/// `[f(0), f(1), f(2)]`, always inlined (`<[T; 3]>::map` is not, in the kernels).
#[inline(always)]
pub fn arr3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// The most lanes a packet has ([`F32x32`]): the size of the kernels' per-lane scratch rows.
pub const MAX_LANES: usize = 32;

/// A vector of `N` f32 lanes.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Not<Output = Self>
    + Send
    + Sync
    + MaskOps
{
    const N: usize;
    /// `N` floats in memory: one packet's lanes of an array.
    type Block: Copy + Send + Sync;
    /// `s` as whole blocks (a tail shorter than `N` is left out). A loop over packets indexes
    /// blocks: one bounds check per array, which the compiler drops when the loop runs to a
    /// length it has compared, instead of two per load (`&s[start..]`, then `[..N]`).
    fn blocks(s: &[f32]) -> &[Self::Block];
    /// [`Lanes::blocks`], to write.
    fn blocks_mut(s: &mut [f32]) -> &mut [Self::Block];
    fn load_block(b: &Self::Block) -> Self;
    fn store_block(self, b: &mut Self::Block);
    fn splat(x: f32) -> Self;
    /// A lane holding these raw bits (a triangle id, say).
    fn splat_bits(bits: u32) -> Self;
    /// Lanes from `s[..N]`.
    fn load(s: &[f32]) -> Self;
    /// Writes the lanes to `out[..N]`.
    fn store(self, out: &mut [f32]);
    /// Writes the lanes' raw bits to `out[..N]`.
    fn store_bits(self, out: &mut [u32]);
    /// Minimum and maximum without NaN handling (inputs are never NaN where used).
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    /// `self * a + b`, fused where the CPU has FMA.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// `self * a - b`, fused where the CPU has FMA.
    fn mul_sub(self, a: Self, b: Self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `self` with its sign flipped where `sign` is negative (an exact bit operation).
    fn flip_signs(self, sign: Self) -> Self;
    /// `self^n` lane by lane (self >= 0).
    fn powf(self, n: Self) -> Self;
    /// The power of two of each lane's binary exponent (its sign, mantissa cleared):
    /// 2^⌊log2 |x|⌋ for normal numbers, 0 for zero and subnormals.
    fn exponent_power(self) -> Self;
}

/// A mask of the lanes of `L`.
pub trait LaneMask<L>:
    Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> + Send + Sync
{
    /// `if mask { a } else { b }` lane by lane (`self` is the mask).
    fn select(self, a: L, b: L) -> L;
    /// Bit i set when lane i of the mask is true.
    fn bitmask(self) -> u32;
    fn any(self) -> bool;
    fn none(self) -> bool;
}

macro_rules! impl_lanes {
    ($t:ty, $u:ty, $n:expr) => {
        impl Lanes for $t {
            const N: usize = $n;
            type Block = [f32; $n];
            #[inline(always)]
            fn blocks(s: &[f32]) -> &[[f32; $n]] {
                s.as_chunks::<$n>().0
            }
            #[inline(always)]
            fn blocks_mut(s: &mut [f32]) -> &mut [[f32; $n]] {
                s.as_chunks_mut::<$n>().0
            }
            #[inline(always)]
            fn load_block(b: &[f32; $n]) -> Self {
                <$t>::from(*b)
            }
            #[inline(always)]
            fn store_block(self, b: &mut [f32; $n]) {
                *b = self.to_array();
            }
            #[inline(always)]
            fn splat(x: f32) -> Self {
                <$t>::splat(x)
            }
            #[inline(always)]
            fn splat_bits(bits: u32) -> Self {
                <$t>::splat(f32::from_bits(bits))
            }
            #[inline(always)]
            fn load(s: &[f32]) -> Self {
                let a: [f32; $n] = s[..$n].try_into().expect("N lanes");
                <$t>::from(a)
            }
            #[inline(always)]
            fn store(self, out: &mut [f32]) {
                out[..$n].copy_from_slice(&self.to_array());
            }
            #[inline(always)]
            fn store_bits(self, out: &mut [u32]) {
                for (o, v) in out[..$n].iter_mut().zip(self.to_array()) {
                    *o = v.to_bits();
                }
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                self.fast_min(o)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                self.fast_max(o)
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                <$t>::mul_add(self, a, b)
            }
            #[inline(always)]
            fn mul_sub(self, a: Self, b: Self) -> Self {
                <$t>::mul_sub(self, a, b)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn flip_signs(self, sign: Self) -> Self {
                <$t>::flip_signs(self, sign)
            }
            #[inline(always)]
            fn powf(self, n: Self) -> Self {
                self.pow_f32x(n)
            }
            #[inline(always)]
            fn exponent_power(self) -> Self {
                let bits: $u = wide::bytemuck::cast(self);
                wide::bytemuck::cast(bits & <$u>::splat(0x7f80_0000))
            }
        }
    };
}

/// The comparisons and masks of a [`Lanes`] width (a supertrait of it, implemented per
/// width: vector masks, or with AVX-512 at 16 lanes `Mask16`).
pub trait MaskOps: Sized {
    /// One bool per lane: what the comparisons give and [`LaneMask::select`] takes.
    type Mask: LaneMask<Self>;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    /// The mask of the first `n` lanes.
    fn first_lanes(n: usize) -> Self::Mask;
    /// A mask with the lanes of bit `i` of `bits` set.
    fn from_bitmask(bits: u32) -> Self::Mask;
}

/// Masks as lane vectors with all bits set (true) or clear (false), as `wide` makes them.
macro_rules! vector_masks {
    ($t:ty, $u:ty, $n:expr) => {
        impl LaneMask<$t> for $t {
            #[inline(always)]
            fn select(self, a: Self, b: Self) -> Self {
                self.bitselect(a, b)
            }
            #[inline(always)]
            fn bitmask(self) -> u32 {
                self.to_bitmask()
            }
            #[inline(always)]
            fn any(self) -> bool {
                <$t>::any(self)
            }
            #[inline(always)]
            fn none(self) -> bool {
                <$t>::none(self)
            }
        }
        impl MaskOps for $t {
            type Mask = $t;
            #[inline(always)]
            fn lt(self, o: Self) -> Self {
                self.simd_lt(o)
            }
            #[inline(always)]
            fn le(self, o: Self) -> Self {
                self.simd_le(o)
            }
            #[inline(always)]
            fn gt(self, o: Self) -> Self {
                self.simd_gt(o)
            }
            #[inline(always)]
            fn ge(self, o: Self) -> Self {
                self.simd_ge(o)
            }
            #[inline(always)]
            fn first_lanes(n: usize) -> Self {
                // Lane i's index, compared with `n` in one step (a loop building the mask
                // lane by lane was 1.2 % of the seed room's instructions). `n as f32` is
                // exact up to 2^24 and rounds monotonically above, so every count of at
                // least N still selects all lanes.
                const INDEX: [f32; $n] = {
                    let mut a = [0.0f32; $n];
                    let mut i = 0;
                    while i < $n {
                        a[i] = i as f32;
                        i += 1;
                    }
                    a
                };
                <$t>::from(INDEX).simd_lt(<$t>::splat(n as f32))
            }
            #[inline(always)]
            fn from_bitmask(bits: u32) -> Self {
                // Lane i keeps bit i of every lane's copy of `bits` (one step, not a loop).
                const BIT: [u32; $n] = {
                    let mut a = [0u32; $n];
                    let mut i = 0;
                    while i < $n {
                        a[i] = 1 << i;
                        i += 1;
                    }
                    a
                };
                let bit = <$u>::from(BIT);
                let set = (<$u>::splat(bits) & bit).simd_eq(bit);
                wide::bytemuck::cast(set)
            }
        }
    };
}

vector_masks!(f32x4, u32x4, 4);
vector_masks!(f32x8, u32x8, 8);
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx512f")))]
vector_masks!(f32x16, u32x16, 16);

/// With AVX-512, a 16-lane mask is the 16 bits of a mask register: comparisons write it and
/// blends read it directly, where a vector mask would be converted each way.
#[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mask16(u16);

#[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
mod mask16 {
    use super::*;
    use core::arch::x86_64::{_CMP_GE_OQ, _CMP_GT_OQ, _CMP_LE_OQ, _CMP_LT_OQ};
    use safe_arch::{blend_varying_m512, cmp_op_mask_f32, m512};

    impl BitAnd for Mask16 {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            Mask16(self.0 & o.0)
        }
    }
    impl BitOr for Mask16 {
        type Output = Self;
        #[inline(always)]
        fn bitor(self, o: Self) -> Self {
            Mask16(self.0 | o.0)
        }
    }
    impl Not for Mask16 {
        type Output = Self;
        #[inline(always)]
        fn not(self) -> Self {
            Mask16(!self.0)
        }
    }
    impl LaneMask<f32x16> for Mask16 {
        #[inline(always)]
        fn select(self, a: f32x16, b: f32x16) -> f32x16 {
            f32x16::from(blend_varying_m512(m512(b.into()), m512(a.into()), self.0).0)
        }
        #[inline(always)]
        fn bitmask(self) -> u32 {
            self.0 as u32
        }
        #[inline(always)]
        fn any(self) -> bool {
            self.0 != 0
        }
        #[inline(always)]
        fn none(self) -> bool {
            self.0 == 0
        }
    }
    #[inline(always)]
    fn cmp<const OP: i32>(a: f32x16, b: f32x16) -> Mask16 {
        Mask16(cmp_op_mask_f32::<OP>(m512(a.into()), m512(b.into())))
    }
    impl MaskOps for f32x16 {
        type Mask = Mask16;
        // The ordered, quiet predicates `wide` compares with: false where a lane is NaN.
        #[inline(always)]
        fn lt(self, o: Self) -> Mask16 {
            cmp::<_CMP_LT_OQ>(self, o)
        }
        #[inline(always)]
        fn le(self, o: Self) -> Mask16 {
            cmp::<_CMP_LE_OQ>(self, o)
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Mask16 {
            cmp::<_CMP_GT_OQ>(self, o)
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Mask16 {
            cmp::<_CMP_GE_OQ>(self, o)
        }
        #[inline(always)]
        fn first_lanes(n: usize) -> Mask16 {
            Mask16(if n >= 16 { u16::MAX } else { (1u16 << n) - 1 })
        }
        #[inline(always)]
        fn from_bitmask(bits: u32) -> Mask16 {
            Mask16(bits as u16)
        }
    }
}

/// A packet's shadow answers (one byte per lane, 0 or 1, as the traversals write them) as a
/// mask, lane i at bit i: eight bytes at a time, each byte's bit moved to bit 56 + i of one
/// product (byte i times 2^(56 − 7i); every other term lands above bit 63 or below bit 56,
/// and they add up without carrying into the top byte: checked for all 256 patterns).
#[inline(always)]
pub(crate) fn answer_bits(answers: &[u8]) -> u32 {
    debug_assert!(answers.len() <= 32 && answers.iter().all(|&b| b <= 1));
    let mut bits = 0u32;
    for (k, chunk) in answers.chunks(8).enumerate() {
        let mut bytes = [0u8; 8];
        bytes[..chunk.len()].copy_from_slice(chunk);
        let spread = u64::from_le_bytes(bytes);
        bits |= ((spread.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32) << (8 * k);
    }
    bits
}

/// `powf_simd` under one name for both widths.
trait PowLanes: Sized {
    fn pow_f32x(self, n: Self) -> Self;
}
impl PowLanes for f32x8 {
    #[inline(always)]
    fn pow_f32x(self, n: Self) -> Self {
        self.powf_simd(n)
    }
}
impl PowLanes for f32x16 {
    #[inline(always)]
    fn pow_f32x(self, n: Self) -> Self {
        self.powf_simd(n)
    }
}
impl PowLanes for f32x4 {
    #[inline(always)]
    fn pow_f32x(self, n: Self) -> Self {
        self.powf_simd(n)
    }
}

impl_lanes!(f32x4, u32x4, 4);
impl_lanes!(f32x8, u32x8, 8);
impl_lanes!(f32x16, u32x16, 16);

/// 32 lanes as two 16-lane vectors: with AVX-512 two registers, as 16 lanes are two AVX2
/// registers (the width that measured fastest on AVX2, PERF.md session 12). Every operation
/// is the 16-lane one on each half, so the lanes' values are theirs bit for bit.
#[derive(Clone, Copy, Debug)]
pub struct F32x32(f32x16, f32x16);

macro_rules! pairwise_op {
    ($tr:ident, $f:ident) => {
        impl $tr for F32x32 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                F32x32(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
pairwise_op!(Add, add);
pairwise_op!(Sub, sub);
pairwise_op!(Mul, mul);
pairwise_op!(Div, div);
pairwise_op!(BitAnd, bitand);
pairwise_op!(BitOr, bitor);

impl Neg for F32x32 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F32x32(-self.0, -self.1)
    }
}

impl Not for F32x32 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        F32x32(!self.0, !self.1)
    }
}

/// The mask of an [`F32x32`]: the masks of its halves.
#[derive(Clone, Copy, Debug)]
pub struct MaskPair(<f32x16 as MaskOps>::Mask, <f32x16 as MaskOps>::Mask);

impl BitAnd for MaskPair {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        MaskPair(self.0 & o.0, self.1 & o.1)
    }
}
impl BitOr for MaskPair {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        MaskPair(self.0 | o.0, self.1 | o.1)
    }
}
impl Not for MaskPair {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        MaskPair(!self.0, !self.1)
    }
}
impl LaneMask<F32x32> for MaskPair {
    #[inline(always)]
    fn select(self, a: F32x32, b: F32x32) -> F32x32 {
        F32x32(
            LaneMask::select(self.0, a.0, b.0),
            LaneMask::select(self.1, a.1, b.1),
        )
    }
    #[inline(always)]
    fn bitmask(self) -> u32 {
        LaneMask::bitmask(self.0) | LaneMask::bitmask(self.1) << 16
    }
    #[inline(always)]
    fn any(self) -> bool {
        // The halves' bits joined as integers: with AVX-512, two mask registers.
        self.bitmask() != 0
    }
    #[inline(always)]
    fn none(self) -> bool {
        self.bitmask() == 0
    }
}

/// The comparisons of [`F32x32`]: each half's, into a [`MaskPair`].
macro_rules! compare_halves {
    ($($f:ident),*) => {
        $(
            #[inline(always)]
            fn $f(self, o: Self) -> MaskPair {
                MaskPair(MaskOps::$f(self.0, o.0), MaskOps::$f(self.1, o.1))
            }
        )*
    };
}

/// `F32x32(a.f(b), ...)` for the 16-lane [`Lanes`] method `f` of one or two more arguments.
macro_rules! halves {
    ($f:ident, $s:ident) => {
        F32x32(Lanes::$f($s.0), Lanes::$f($s.1))
    };
    ($f:ident, $s:ident, $a:ident) => {
        F32x32(Lanes::$f($s.0, $a.0), Lanes::$f($s.1, $a.1))
    };
    ($f:ident, $s:ident, $a:ident, $b:ident) => {
        F32x32(Lanes::$f($s.0, $a.0, $b.0), Lanes::$f($s.1, $a.1, $b.1))
    };
}

impl MaskOps for F32x32 {
    type Mask = MaskPair;
    compare_halves!(lt, le, gt, ge);
    #[inline(always)]
    fn first_lanes(n: usize) -> MaskPair {
        MaskPair(
            <f32x16 as MaskOps>::first_lanes(n),
            <f32x16 as MaskOps>::first_lanes(n.saturating_sub(16)),
        )
    }
    #[inline(always)]
    fn from_bitmask(bits: u32) -> MaskPair {
        MaskPair(
            <f32x16 as MaskOps>::from_bitmask(bits & 0xffff),
            <f32x16 as MaskOps>::from_bitmask(bits >> 16),
        )
    }
}

impl Lanes for F32x32 {
    const N: usize = 32;
    type Block = [f32; 32];
    #[inline(always)]
    fn blocks(s: &[f32]) -> &[[f32; 32]] {
        s.as_chunks::<32>().0
    }
    #[inline(always)]
    fn blocks_mut(s: &mut [f32]) -> &mut [[f32; 32]] {
        s.as_chunks_mut::<32>().0
    }
    #[inline(always)]
    fn load_block(b: &[f32; 32]) -> Self {
        let (lo, hi) = b.as_chunks::<16>().0.split_at(1);
        F32x32(f32x16::from(lo[0]), f32x16::from(hi[0]))
    }
    #[inline(always)]
    fn store_block(self, b: &mut [f32; 32]) {
        let halves = b.as_chunks_mut::<16>().0;
        halves[0] = self.0.to_array();
        halves[1] = self.1.to_array();
    }
    #[inline(always)]
    fn splat(x: f32) -> Self {
        F32x32(f32x16::splat(x), f32x16::splat(x))
    }
    #[inline(always)]
    fn splat_bits(bits: u32) -> Self {
        Self::splat(f32::from_bits(bits))
    }
    #[inline(always)]
    fn load(s: &[f32]) -> Self {
        F32x32(Lanes::load(&s[..16]), Lanes::load(&s[16..32]))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let (lo, hi) = out[..32].split_at_mut(16);
        self.0.store(lo);
        self.1.store(hi);
    }
    #[inline(always)]
    fn store_bits(self, out: &mut [u32]) {
        let (lo, hi) = out[..32].split_at_mut(16);
        self.0.store_bits(lo);
        self.1.store_bits(hi);
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        halves!(min, self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        halves!(max, self, o)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        halves!(mul_add, self, a, b)
    }
    #[inline(always)]
    fn mul_sub(self, a: Self, b: Self) -> Self {
        halves!(mul_sub, self, a, b)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        halves!(sqrt, self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        halves!(abs, self)
    }
    #[inline(always)]
    fn flip_signs(self, sign: Self) -> Self {
        halves!(flip_signs, self, sign)
    }
    #[inline(always)]
    fn powf(self, n: Self) -> Self {
        halves!(powf, self, n)
    }
    #[inline(always)]
    fn exponent_power(self) -> Self {
        halves!(exponent_power, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<L: Lanes>() {
        let v: Vec<f32> = (0..L::N).map(|i| i as f32).collect();
        let a = L::load(&v);
        let m = a.lt(L::splat(2.0));
        assert_eq!(m.bitmask(), 0b11);
        let mut out = vec![0.0; L::N];
        m.select(L::splat(1.0), L::splat(-1.0)).store(&mut out);
        assert_eq!(&out[..3], &[1.0, 1.0, -1.0]);
        let mut bits = vec![0u32; L::N];
        m.select(L::splat_bits(7), L::splat_bits(u32::MAX))
            .store_bits(&mut bits);
        assert_eq!(&bits[..3], &[7, 7, u32::MAX]);
        assert_eq!(L::first_lanes(3).bitmask(), 0b111);
        let all = ((1u64 << L::N) - 1) as u32;
        for bits in (0..256u32).chain([0xa5a5, 0xffff, 0x8001_8001, u32::MAX]) {
            assert_eq!(L::from_bitmask(bits).bitmask(), bits & all, "{bits:#x}");
        }
        // Blocks: whole packets of an array, the tail left out.
        let long: Vec<f32> = (0..2 * L::N + 1).map(|i| i as f32).collect();
        let blocks = L::blocks(&long);
        assert_eq!(blocks.len(), 2);
        let mut second = vec![0.0; L::N];
        L::load_block(&blocks[1]).store(&mut second);
        assert_eq!(second[0], L::N as f32);
        let mut copy = vec![0.0f32; 2 * L::N];
        L::splat(3.0).store_block(&mut L::blocks_mut(&mut copy)[1]);
        assert_eq!((copy[L::N - 1], copy[L::N]), (0.0, 3.0));
        let mut pw = vec![0.0; L::N];
        L::splat(-5.5).exponent_power().store(&mut pw);
        assert_eq!(pw[0], 4.0);
        L::splat(0.75).exponent_power().store(&mut pw);
        assert_eq!(pw[0], 0.5);
        assert!(L::first_lanes(0).none());
        for n in [
            1,
            L::N - 1,
            L::N,
            L::N + 1,
            1 << 24,
            (1 << 24) + 1,
            usize::MAX,
        ] {
            let want = if n >= L::N {
                (1u64 << L::N) - 1
            } else {
                (1u64 << n) - 1
            };
            assert_eq!(L::first_lanes(n).bitmask() as u64, want, "first_lanes({n})");
        }
        // powf against std at the exponents materials use.
        for (x, n) in [
            (0.9f32, 500.0f32),
            (0.5, 20.0),
            (0.999, 1e4),
            (0.3, 1.0),
            (0.7, 0.0),
        ] {
            let mut r = vec![0.0; L::N];
            L::splat(x).powf(L::splat(n)).store(&mut r);
            let want = (x as f64).powf(n as f64);
            assert!(
                (r[0] as f64 - want).abs() <= 1e-6 * want.max(1e-3),
                "{x}^{n}: {} vs {want}",
                r[0]
            );
        }
    }

    /// Every pattern of eight answers, and 4 and 16 lanes, against the plain loop.
    #[test]
    fn answer_bits_are_the_lanes_answers() {
        let plain = |a: &[u8]| {
            a.iter()
                .enumerate()
                .fold(0u32, |m, (lane, &b)| m | ((b != 0) as u32) << lane)
        };
        for pattern in 0u32..256 {
            let bytes: Vec<u8> = (0..8).map(|i| (pattern >> i & 1) as u8).collect();
            assert_eq!(answer_bits(&bytes), plain(&bytes), "{pattern:08b}");
            assert_eq!(answer_bits(&bytes[..4]), plain(&bytes[..4]));
            let sixteen: Vec<u8> = bytes.iter().chain(bytes.iter().rev()).copied().collect();
            assert_eq!(answer_bits(&sixteen), plain(&sixteen));
        }
    }

    #[test]
    fn lanes_behave_at_both_widths() {
        check::<f32x4>();
        check::<f32x8>();
        check::<f32x16>();
        check::<F32x32>();
    }
}
