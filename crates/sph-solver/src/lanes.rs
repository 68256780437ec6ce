//! Eight `f32` lanes, two ways: [`F8`], a plain array whose every operation
//! is a lane-by-lane loop (portable; what the baseline x86-64 build and other
//! targets run), and `avx::Avx8`, one AVX register (what the passes run when
//! the CPU has AVX2 and FMA, chosen at run time).
//!
//! Both give the same bits: every operation is IEEE-exact lane by lane
//! (`+ − × ÷ √`; `max`/`min` as `a > b ? a : b`, which is what `maxps` does),
//! a multiply–add is fused exactly where a formula asks for it
//! ([`Real::mul_add`]: `vfmadd` on AVX, `f32::mul_add` in [`F8`], a correctly
//! rounded software routine on a CPU without FMA, slow there but the same
//! bits), no other `a·b + c` is fused (Rust never contracts on its own), and
//! [`Lanes::sum`] adds the lanes in one fixed tree.
//! Relying on the compiler to vectorise [`F8`] alone was measured and
//! rejected: the force pass came out scalar (60 % of a 2.5 M particle-steps/s
//! step). The pair formulas of [`crate::pairs`] are generic over [`Real`], so
//! the scalar reference, [`F8`] and the AVX lanes run the very same formulas.
//! (The tree sum makes the compiler build [`F8`] code from 2-lane vectors;
//! that is the fallback path only, for CPUs without AVX2.)

// Lane loops index several arrays by the lane: a range loop says so best.
#![allow(clippy::needless_range_loop)]

use core::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Lanes per [`F8`].
pub const LANES: usize = 8;

/// Runs `$chunk!(k, mask)` for every chunk of [`LANES`] candidates of a
/// span of `$len`, `k` the chunk's offset: the full chunks with the
/// constant mask 1 (the multiplications by it fold away, and x · 1 = x, so
/// the bits are those of a real mask), then the partial last chunk with its
/// real mask ([`Lanes::mask`]). A macro, so that the chunks are compiled with
/// the features of the pass that expands it.
macro_rules! span_chunks {
    ($L:ty, $len:expr, $chunk:ident) => {{
        let len: usize = $len;
        let full = len - len % $crate::lanes::LANES;
        let mut k = 0;
        while k < full {
            $chunk!(k, <$L as $crate::lanes::Real>::splat(1.0));
            k += $crate::lanes::LANES;
        }
        if k < len {
            $chunk!(k, <$L as $crate::lanes::Lanes>::mask(len - k));
        }
    }};
}
pub(crate) use span_chunks;

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F8(pub [f32; LANES]);

/// The arithmetic the pair formulas need: `f32` (one pair) or [`F8`] (eight).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise `if self > other { self } else { other }` (`maxps`).
    fn max(self, other: Self) -> Self;
    /// Lane-wise `if self < other { self } else { other }` (`minps`).
    fn min(self, other: Self) -> Self;
    /// Lane-wise `self · a + b`, rounded once (a fused multiply–add).
    fn mul_add(self, a: Self, b: Self) -> Self;
}

/// [`Real`] lanes that the passes load from slices and reduce.
pub(crate) trait Lanes: Real {
    /// Lanes `v[j .. j + LANES]`.
    ///
    /// # Panics
    /// If `v` has fewer than `j + LANES` entries (the pass buffers are padded).
    fn load(v: &[f32], j: usize) -> Self;
    /// `1` in the lanes `l < valid`, `0` in the rest.
    fn mask(valid: usize) -> Self;
    /// `1` in the lanes where `self < other`, `0` in the rest (and where
    /// either is NaN).
    fn lt_mask(self, other: Self) -> Self;
    /// The lanes as an array.
    fn to_array(self) -> [f32; LANES];
    /// Bit `l` set where lane `l` is not zero (NaN included).
    fn nonzero_bits(self) -> u32;
    /// The lanes added in a fixed tree order: `a_l + a_(l+4)`, then
    /// `b_l + b_(l+2)`, then `c_0 + c_1` (what two AVX shuffles and adds do).
    #[inline(always)]
    fn sum(self) -> f32 {
        let a = self.to_array();
        let b = [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]];
        let c = [b[0] + b[2], b[1] + b[3]];
        c[0] + c[1]
    }
}

/// The lane indices as floats, for [`Lanes::mask`].
const INDEX: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

impl Real for f32 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if self > other { self } else { other }
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        if self < other { self } else { other }
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
}

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for F8 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, rhs: F8) -> F8 {
                let mut out = [0.0; LANES];
                for l in 0..LANES {
                    out[l] = self.0[l] $op rhs.0[l];
                }
                F8(out)
            }
        }
    };
}

lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        F8::splat(0.0) - self
    }
}

impl AddAssign for F8 {
    #[inline(always)]
    fn add_assign(&mut self, rhs: F8) {
        *self = *self + rhs;
    }
}

impl Lanes for F8 {
    #[inline(always)]
    fn load(v: &[f32], j: usize) -> F8 {
        let a: &[f32; LANES] = v[j..j + LANES]
            .first_chunk::<LANES>()
            .expect("a slice of LANES entries");
        F8(*a)
    }
    #[inline(always)]
    fn lt_mask(self, other: F8) -> F8 {
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = if self.0[l] < other.0[l] { 1.0 } else { 0.0 };
        }
        F8(out)
    }
    #[inline(always)]
    fn nonzero_bits(self) -> u32 {
        let mut bits = 0;
        for l in 0..LANES {
            bits |= u32::from(self.0[l] != 0.0) << l;
        }
        bits
    }
    #[inline(always)]
    fn mask(valid: usize) -> F8 {
        let v = valid.min(LANES) as f32;
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = if INDEX[l] < v { 1.0 } else { 0.0 };
        }
        F8(out)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        self.0
    }
}

impl Real for F8 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        F8([v; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = self.0[l].sqrt();
        }
        F8(out)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = Real::max(self.0[l], other.0[l]);
        }
        F8(out)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = Real::min(self.0[l], other.0[l]);
        }
        F8(out)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut out = [0.0; LANES];
        for l in 0..LANES {
            out[l] = self.0[l].mul_add(a.0[l], b.0[l]);
        }
        F8(out)
    }
}

/// The AVX lanes. Only the passes' AVX entry points construct them, and
/// those run only after `is_x86_feature_detected!` found AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
pub(crate) mod avx {
    use core::arch::x86_64::{
        __m256, _CMP_LT_OQ, _CMP_NEQ_UQ, _mm_add_ps, _mm_add_ss, _mm_cvtss_f32, _mm_movehl_ps,
        _mm_shuffle_ps, _mm256_add_ps, _mm256_and_ps, _mm256_castps256_ps128, _mm256_cmp_ps,
        _mm256_div_ps, _mm256_extractf128_ps, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_max_ps,
        _mm256_min_ps, _mm256_movemask_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps,
        _mm256_sqrt_ps, _mm256_storeu_ps, _mm256_sub_ps,
    };
    use core::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

    use super::{INDEX, LANES, Lanes, Real};

    /// Eight lanes in one AVX register.
    ///
    /// Every method is `#[inline(always)]` and calls an AVX intrinsic: it is
    /// sound only inside a function compiled with AVX enabled, running on a
    /// CPU that has it, which is where the passes use it (and nowhere else:
    /// the type is private to the crate).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx8(__m256);

    macro_rules! op {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for Avx8 {
                type Output = Avx8;
                #[inline(always)]
                fn $method(self, rhs: Avx8) -> Avx8 {
                    // SAFETY: see the type: only reached from AVX-enabled code.
                    Avx8(unsafe { $intrinsic(self.0, rhs.0) })
                }
            }
        };
    }

    op!(Add, add, _mm256_add_ps);
    op!(Sub, sub, _mm256_sub_ps);
    op!(Mul, mul, _mm256_mul_ps);
    op!(Div, div, _mm256_div_ps);

    impl Neg for Avx8 {
        type Output = Avx8;
        #[inline(always)]
        fn neg(self) -> Avx8 {
            Avx8::splat(0.0) - self
        }
    }

    impl AddAssign for Avx8 {
        #[inline(always)]
        fn add_assign(&mut self, rhs: Avx8) {
            *self = *self + rhs;
        }
    }

    impl Real for Avx8 {
        #[inline(always)]
        fn splat(v: f32) -> Self {
            // SAFETY: see the type.
            Avx8(unsafe { _mm256_set1_ps(v) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: see the type.
            Avx8(unsafe { _mm256_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn max(self, other: Self) -> Self {
            // SAFETY: see the type. `maxps(a, b)` is `a > b ? a : b`.
            Avx8(unsafe { _mm256_max_ps(self.0, other.0) })
        }
        #[inline(always)]
        fn min(self, other: Self) -> Self {
            // SAFETY: see the type. `minps(a, b)` is `a < b ? a : b`.
            Avx8(unsafe { _mm256_min_ps(self.0, other.0) })
        }
        #[inline(always)]
        fn mul_add(self, a: Self, b: Self) -> Self {
            // SAFETY: see the type (FMA is detected with AVX2).
            Avx8(unsafe { _mm256_fmadd_ps(self.0, a.0, b.0) })
        }
    }

    impl Lanes for Avx8 {
        #[inline(always)]
        fn load(v: &[f32], j: usize) -> Self {
            let a: &[f32; LANES] = v[j..j + LANES]
                .first_chunk::<LANES>()
                .expect("a slice of LANES entries");
            // SAFETY: see the type; `a` is 8 readable f32s (unaligned load).
            Avx8(unsafe { _mm256_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn mask(valid: usize) -> Self {
            let v = Avx8::splat(valid.min(LANES) as f32);
            // SAFETY: see the type; INDEX is 8 readable f32s. Lanes with
            // index < valid keep all bits of 1.0, the others none.
            Avx8(unsafe {
                let index = _mm256_loadu_ps(INDEX.as_ptr());
                _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(index, v.0), _mm256_set1_ps(1.0))
            })
        }
        #[inline(always)]
        fn nonzero_bits(self) -> u32 {
            // SAFETY: see the type. The sign bits of the lanes' `≠ 0` masks.
            unsafe {
                _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NEQ_UQ>(self.0, _mm256_setzero_ps())) as u32
            }
        }
        #[inline(always)]
        fn lt_mask(self, other: Self) -> Self {
            // SAFETY: see the type. All bits of 1.0 where `self < other`.
            Avx8(unsafe {
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, other.0),
                    _mm256_set1_ps(1.0),
                )
            })
        }
        #[inline(always)]
        fn sum(self) -> f32 {
            // SAFETY: see the type. The tree of `Lanes::sum`, in registers.
            unsafe {
                let b = _mm_add_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let c = _mm_add_ps(b, _mm_movehl_ps(b, b));
                _mm_cvtss_f32(_mm_add_ss(c, _mm_shuffle_ps::<0b01>(c, c)))
            }
        }
        #[inline(always)]
        fn to_array(self) -> [f32; LANES] {
            let mut out = [0.0f32; LANES];
            // SAFETY: see the type; `out` is 8 writable f32s.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }
    }

    /// Whether this CPU runs the AVX passes (AVX2 and FMA, as the passes are
    /// compiled with both enabled). `std` caches the answer.
    #[inline]
    pub(crate) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_match_scalar_arithmetic() {
        let a = F8([1.0, -2.0, 3.5, 0.0, 9.0, 1e-3, -7.0, 2.0]);
        let b = F8([0.5, 4.0, -1.0, 2.0, 3.0, 1e3, 7.0, -2.0]);
        for l in 0..LANES {
            let (x, y) = (a.0[l], b.0[l]);
            assert_eq!((a + b).0[l], x + y);
            assert_eq!((a * b).0[l], x * y);
            assert_eq!((a / b).0[l], x / y);
            assert_eq!((a - b).0[l], x - y);
            assert_eq!(a.max(b).0[l], Real::max(x, y));
            assert_eq!(a.min(b).0[l], Real::min(x, y));
            assert_eq!(a.mul_add(b, a).0[l], x.mul_add(y, x));
            assert_eq!(a.lt_mask(b).0[l], if x < y { 1.0 } else { 0.0 });
        }
        // Rounded once: 1/3 · 3 − 1 is 2^-25 fused (0 if rounded twice).
        let third = F8::splat(1.0 / 3.0);
        assert_ne!(third.mul_add(F8::splat(3.0), F8::splat(-1.0)).0[0], 0.0);
        assert_eq!(F8::mask(3).0, [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(F8::mask(0).0, [0.0; 8]);
        assert_eq!(F8::mask(100).0, [1.0; 8]);
        assert_eq!(F8::splat(1.0).sum(), 8.0);
        assert_eq!(portable_ops()[5], 0b1111_0111 as f32);
        assert_eq!(
            F8([0.0, f32::NAN, -0.0, 1.0, 0.0, 0.0, 0.0, 2.0]).nonzero_bits(),
            0b1000_1010
        );
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_give_the_same_bits_as_portable_lanes() {
        if !avx::available() {
            eprintln!("skipped: this CPU has no AVX2 + FMA");
            return;
        }
        // SAFETY: AVX2 and FMA were detected just above.
        #[allow(unsafe_code)]
        let got = unsafe { avx_ops() };
        assert_eq!(got, portable_ops());
    }

    /// A mix of every operation, on lanes of type `L`.
    #[inline(always)]
    fn ops<L: Lanes>() -> [f32; 8] {
        let v = [
            1.0f32, -2.0, 3.5, 0.0, 9.0, 1e-3, -7.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ];
        let w = [
            0.5f32, 4.0, -1.0, 2.0, 3.0, 1e3, 7.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ];
        let (a, b) = (L::load(&v, 0), L::load(&w, 0));
        let x =
            (a * b + a / b - b).max(L::splat(0.25)).min(a) + (a * a + b * b).sqrt() * L::mask(5);
        // A fused multiply–add differs from `a · b + c` in the last bits
        // (1/3 · 3 − 1 is 0 unfused, 2^-25 fused): both lanes must fuse.
        let third = L::splat(1.0 / 3.0);
        let x = x + third.mul_add(L::splat(3.0), L::splat(-1.0)) * L::splat(1e20) * a.lt_mask(b);
        let mut out = x.to_array();
        out[6] = (x * L::splat(1.37)).sum();
        out[7] = x.sum() + (-x).sum();
        // The nonzero lanes of `a` (lanes 3 and 8.. are zero): bits 0b1111_0111.
        out[5] = a.nonzero_bits() as f32;
        out
    }

    fn portable_ops() -> [f32; 8] {
        ops::<F8>()
    }

    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    #[target_feature(enable = "avx,avx2,fma")]
    unsafe fn avx_ops() -> [f32; 8] {
        ops::<avx::Avx8>()
    }
}
