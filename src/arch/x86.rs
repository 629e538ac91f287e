//! x86-64 lanes: SSE2 (part of every x86-64 CPU), AVX2 and AVX-512F (detected at run time).
//!
//! The lane types are private to this module: code elsewhere reaches them only through
//! [`super::Element::dispatch`], which runs [`with_avx2`] or [`with_avx512`] only for an
//! [`super::Isa`] that detection produced. That is what makes the `unsafe` blocks below
//! sound: every AVX2 or AVX-512 intrinsic here executes on a CPU that has it.
//!
//! Operation by operation these are the IEEE instructions of the scalar code (`addps`,
//! `mulps`, `divps`, `sqrtps`, ordered quiet compares, blends); negation flips the sign
//! bit, like scalar `-x`. Nothing here is fused or approximate.

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use super::{LaneJob, Lanes, Mask};
use crate::precision::Real;

/// Call intrinsics of the instruction set of the lane type whose method this is.
///
/// SAFETY (of every use): that instruction set is present. SSE2 is part of x86-64, so
/// every CPU this code runs on has it; the AVX2 and AVX-512 lane types are used only
/// inside [`with_avx2`] and [`with_avx512`], which are called only for an `Isa` that
/// run-time detection produced (module docs). The intrinsics used are arithmetic,
/// compares, blends, casts and broadcasts: none reads or writes memory. (Loads and
/// stores, which do, have `unsafe` blocks of their own with a bounds argument.)
macro_rules! present {
    ($($body:tt)*) => {
        unsafe { $($body)* }
    };
}

/// Run `job` on lanes `L` in a function compiled for AVX2. The job's `run` is inlined
/// into it (`#[inline(always)]`), so the whole kernel is compiled with AVX2.
#[target_feature(enable = "avx2")]
pub(super) fn with_avx2<T: Real, L: Lanes<Elem = T>, J: LaneJob<T>>(job: J) -> J::Output {
    job.run::<L>()
}

/// Run `job` on lanes `L` in a function compiled for AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) fn with_avx512<T: Real, L: Lanes<Elem = T>, J: LaneJob<T>>(job: J) -> J::Output {
    job.run::<L>()
}

/// Arithmetic operators of a lane type from its intrinsics.
macro_rules! ops {
    ($ty:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        impl Add for $ty {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $ty(present! { $add(self.0, o.0) })
            }
        }
        impl Sub for $ty {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $ty(present! { $sub(self.0, o.0) })
            }
        }
        impl Mul for $ty {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                $ty(present! { $mul(self.0, o.0) })
            }
        }
        impl Div for $ty {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                $ty(present! { $div(self.0, o.0) })
            }
        }
    };
}

/// Bitwise mask operators of a mask held in a float vector (all-ones lanes are set).
macro_rules! vector_mask {
    ($ty:ident, $and:ident, $or:ident, $xor:ident, $ones:expr, $movemask:ident) => {
        impl BitAnd for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $ty(present! { $and(self.0, o.0) })
            }
        }
        impl BitOr for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $ty(present! { $or(self.0, o.0) })
            }
        }
        impl Not for $ty {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $ty(present! { $xor(self.0, $ones) })
            }
        }
        impl Mask for $ty {
            #[inline(always)]
            fn any(self) -> bool {
                present! {
                    $movemask(self.0) != 0
                }
            }
        }
    };
}

/// Mask operators of an AVX-512 mask register value (one bit per lane).
macro_rules! bit_mask {
    ($ty:ident) => {
        impl BitAnd for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $ty(self.0 & o.0)
            }
        }
        impl BitOr for $ty {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $ty(self.0 | o.0)
            }
        }
        impl Not for $ty {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $ty(!self.0)
            }
        }
        impl Mask for $ty {
            #[inline(always)]
            fn any(self) -> bool {
                self.0 != 0
            }
        }
    };
}

// ---------------------------------------------------------------------------------------
// SSE2: 4 × f32, 2 × f64.

/// 4 × `f32` in an SSE register.
#[derive(Clone, Copy, Debug)]
pub struct F32x4(__m128);
/// Mask of [`F32x4`].
#[derive(Clone, Copy, Debug)]
pub struct M32x4(__m128);

ops!(F32x4, _mm_add_ps, _mm_sub_ps, _mm_mul_ps, _mm_div_ps);
vector_mask!(
    M32x4,
    _mm_and_ps,
    _mm_or_ps,
    _mm_xor_ps,
    _mm_castsi128_ps(_mm_set1_epi32(-1)),
    _mm_movemask_ps
);

impl Neg for F32x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F32x4(present! { _mm_xor_ps(self.0, _mm_set1_ps(-0.0)) })
    }
}

impl Lanes for F32x4 {
    type Elem = f32;
    #[inline(always)]
    fn store_f32(self, out: &mut [f32]) {
        self.store(out);
    }

    type Mask = M32x4;
    const WIDTH: usize = 4;

    #[inline(always)]
    fn splat(x: f32) -> Self {
        F32x4(present! { _mm_set1_ps(x) })
    }
    #[inline(always)]
    fn load(values: &[f32]) -> Self {
        let v = &values[..4];
        // SAFETY: `v` holds 4 floats; `loadu` needs no alignment.
        F32x4(unsafe { _mm_loadu_ps(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let o = &mut out[..4];
        // SAFETY: `o` has room for 4 floats; `storeu` needs no alignment.
        unsafe { _mm_storeu_ps(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F32x4(present! { _mm_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F32x4(present! { _mm_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F32x4(present! { _mm_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M32x4 {
        M32x4(present! { _mm_cmplt_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M32x4 {
        M32x4(present! { _mm_cmpgt_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> M32x4 {
        M32x4(present! { _mm_cmple_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M32x4 {
        M32x4(present! { _mm_cmpeq_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn is_nan(self) -> M32x4 {
        M32x4(present! { _mm_cmpunord_ps(self.0, self.0) })
    }
    #[inline(always)]
    fn sign_negative(self) -> M32x4 {
        // Spread the sign bit over the lane.
        M32x4(present! { _mm_castsi128_ps(_mm_srai_epi32::<31>(_mm_castps_si128(self.0))) })
    }
    #[inline(always)]
    fn select(m: M32x4, a: Self, b: Self) -> Self {
        F32x4(present! { _mm_or_ps(_mm_and_ps(m.0, a.0), _mm_andnot_ps(m.0, b.0)) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F32x4(present! { _mm_castsi128_ps(_mm_set1_epi32(id as i32)) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f32; 4];
        self.store(&mut v);
        for (o, x) in out[..4].iter_mut().zip(v) {
            *o = x.to_bits();
        }
    }
}

/// 2 × `f64` in an SSE register.
#[derive(Clone, Copy, Debug)]
pub struct F64x2(__m128d);
/// Mask of [`F64x2`].
#[derive(Clone, Copy, Debug)]
pub struct M64x2(__m128d);

ops!(F64x2, _mm_add_pd, _mm_sub_pd, _mm_mul_pd, _mm_div_pd);
vector_mask!(
    M64x2,
    _mm_and_pd,
    _mm_or_pd,
    _mm_xor_pd,
    _mm_castsi128_pd(_mm_set1_epi32(-1)),
    _mm_movemask_pd
);

impl Neg for F64x2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x2(present! { _mm_xor_pd(self.0, _mm_set1_pd(-0.0)) })
    }
}

impl Lanes for F64x2 {
    type Elem = f64;
    type Mask = M64x2;
    const WIDTH: usize = 2;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x2(present! { _mm_set1_pd(x) })
    }
    #[inline(always)]
    fn load(values: &[f64]) -> Self {
        let v = &values[..2];
        // SAFETY: `v` holds 2 doubles; `loadu` needs no alignment.
        F64x2(unsafe { _mm_loadu_pd(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        let o = &mut out[..2];
        // SAFETY: `o` has room for 2 doubles; `storeu` needs no alignment.
        unsafe { _mm_storeu_pd(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x2(present! { _mm_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F64x2(present! { _mm_min_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F64x2(present! { _mm_max_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M64x2 {
        M64x2(present! { _mm_cmplt_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M64x2 {
        M64x2(present! { _mm_cmpgt_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn le(self, o: Self) -> M64x2 {
        M64x2(present! { _mm_cmple_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M64x2 {
        M64x2(present! { _mm_cmpeq_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn is_nan(self) -> M64x2 {
        M64x2(present! { _mm_cmpunord_pd(self.0, self.0) })
    }
    #[inline(always)]
    fn sign_negative(self) -> M64x2 {
        // SSE2 has no 64-bit arithmetic shift: spread the sign over the high 32 bits of
        // each lane, then copy each high half over its low half.
        M64x2(present! {
            let high = _mm_srai_epi32::<31>(_mm_castpd_si128(self.0));
            _mm_castsi128_pd(_mm_shuffle_epi32::<0b11_11_01_01>(high))
        })
    }
    #[inline(always)]
    fn select(m: M64x2, a: Self, b: Self) -> Self {
        F64x2(present! { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F64x2(present! { _mm_castsi128_pd(_mm_set1_epi64x(i64::from(id))) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f64; 2];
        self.store(&mut v);
        for (o, x) in out[..2].iter_mut().zip(v) {
            *o = x.to_bits() as u32;
        }
    }
}

// ---------------------------------------------------------------------------------------
// AVX2: 8 × f32, 4 × f64. Every intrinsic call is `unsafe` because these functions are
// not themselves compiled for AVX; they run only inside `with_avx2` (module docs).

/// 8 × `f32` in an AVX register.
#[derive(Clone, Copy, Debug)]
pub struct F32x8(__m256);
/// Mask of [`F32x8`].
#[derive(Clone, Copy, Debug)]
pub struct M32x8(__m256);

ops!(
    F32x8,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps
);
vector_mask!(
    M32x8,
    _mm256_and_ps,
    _mm256_or_ps,
    _mm256_xor_ps,
    _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
    _mm256_movemask_ps
);

impl Neg for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F32x8(present! { _mm256_xor_ps(self.0, _mm256_set1_ps(-0.0)) })
    }
}

/// `_mm256_cmp_ps` with a predicate.
macro_rules! cmp256 {
    ($a:expr, $b:expr, $pred:ident) => {
        present! { _mm256_cmp_ps::<$pred>($a, $b) }
    };
}

impl Lanes for F32x8 {
    type Elem = f32;
    #[inline(always)]
    fn store_f32(self, out: &mut [f32]) {
        self.store(out);
    }

    type Mask = M32x8;
    const WIDTH: usize = 8;

    #[inline(always)]
    fn splat(x: f32) -> Self {
        F32x8(present! { _mm256_set1_ps(x) })
    }
    #[inline(always)]
    fn load(values: &[f32]) -> Self {
        let v = &values[..8];
        // SAFETY: `v` holds 8 floats; `loadu` needs no alignment; AVX2 is present.
        F32x8(unsafe { _mm256_loadu_ps(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let o = &mut out[..8];
        // SAFETY: `o` has room for 8 floats; `storeu` needs no alignment; AVX2 is present.
        unsafe { _mm256_storeu_ps(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F32x8(present! { _mm256_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F32x8(present! { _mm256_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F32x8(present! { _mm256_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M32x8 {
        M32x8(cmp256!(self.0, o.0, _CMP_LT_OQ))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M32x8 {
        M32x8(cmp256!(self.0, o.0, _CMP_GT_OQ))
    }
    #[inline(always)]
    fn le(self, o: Self) -> M32x8 {
        M32x8(cmp256!(self.0, o.0, _CMP_LE_OQ))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M32x8 {
        M32x8(cmp256!(self.0, o.0, _CMP_EQ_OQ))
    }
    #[inline(always)]
    fn is_nan(self) -> M32x8 {
        M32x8(cmp256!(self.0, self.0, _CMP_UNORD_Q))
    }
    #[inline(always)]
    fn sign_negative(self) -> M32x8 {
        // `blendv` chooses by the sign bit: all ones where it is set, else zero.
        M32x8(present! {
            _mm256_blendv_ps(
                _mm256_setzero_ps(),
                _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
                self.0,
            )
        })
    }
    #[inline(always)]
    fn select(m: M32x8, a: Self, b: Self) -> Self {
        F32x8(present! { _mm256_blendv_ps(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F32x8(present! { _mm256_castsi256_ps(_mm256_set1_epi32(id as i32)) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f32; 8];
        self.store(&mut v);
        for (o, x) in out[..8].iter_mut().zip(v) {
            *o = x.to_bits();
        }
    }
}

/// 4 × `f64` in an AVX register.
#[derive(Clone, Copy, Debug)]
pub struct F64x4(__m256d);
/// Mask of [`F64x4`].
#[derive(Clone, Copy, Debug)]
pub struct M64x4(__m256d);

ops!(
    F64x4,
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd
);
vector_mask!(
    M64x4,
    _mm256_and_pd,
    _mm256_or_pd,
    _mm256_xor_pd,
    _mm256_castsi256_pd(_mm256_set1_epi32(-1)),
    _mm256_movemask_pd
);

impl Neg for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x4(present! { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

/// `_mm256_cmp_pd` with a predicate.
macro_rules! cmp256d {
    ($a:expr, $b:expr, $pred:ident) => {
        present! { _mm256_cmp_pd::<$pred>($a, $b) }
    };
}

impl Lanes for F64x4 {
    type Elem = f64;
    type Mask = M64x4;
    const WIDTH: usize = 4;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x4(present! { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn load(values: &[f64]) -> Self {
        let v = &values[..4];
        // SAFETY: `v` holds 4 doubles; `loadu` needs no alignment; AVX2 is present.
        F64x4(unsafe { _mm256_loadu_pd(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        let o = &mut out[..4];
        // SAFETY: `o` has room for 4 doubles; `storeu` needs no alignment; AVX2 is present.
        unsafe { _mm256_storeu_pd(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x4(present! { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F64x4(present! { _mm256_min_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F64x4(present! { _mm256_max_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M64x4 {
        M64x4(cmp256d!(self.0, o.0, _CMP_LT_OQ))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M64x4 {
        M64x4(cmp256d!(self.0, o.0, _CMP_GT_OQ))
    }
    #[inline(always)]
    fn le(self, o: Self) -> M64x4 {
        M64x4(cmp256d!(self.0, o.0, _CMP_LE_OQ))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M64x4 {
        M64x4(cmp256d!(self.0, o.0, _CMP_EQ_OQ))
    }
    #[inline(always)]
    fn is_nan(self) -> M64x4 {
        M64x4(cmp256d!(self.0, self.0, _CMP_UNORD_Q))
    }
    #[inline(always)]
    fn sign_negative(self) -> M64x4 {
        M64x4(present! {
            _mm256_blendv_pd(
                _mm256_setzero_pd(),
                _mm256_castsi256_pd(_mm256_set1_epi32(-1)),
                self.0,
            )
        })
    }
    #[inline(always)]
    fn select(m: M64x4, a: Self, b: Self) -> Self {
        F64x4(present! { _mm256_blendv_pd(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F64x4(present! { _mm256_castsi256_pd(_mm256_set1_epi64x(i64::from(id))) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f64; 4];
        self.store(&mut v);
        for (o, x) in out[..4].iter_mut().zip(v) {
            *o = x.to_bits() as u32;
        }
    }
}

// ---------------------------------------------------------------------------------------
// AVX-512F: 16 × f32, 8 × f64, masks in mask registers. Only AVX-512F instructions are
// used (no DQ/VL/BW), so every AVX-512 CPU runs them.

/// 16 × `f32` in an AVX-512 register.
#[derive(Clone, Copy, Debug)]
pub struct F32x16(__m512);
/// Mask of [`F32x16`]: one bit per lane.
#[derive(Clone, Copy, Debug)]
pub struct K16(__mmask16);

ops!(
    F32x16,
    _mm512_add_ps,
    _mm512_sub_ps,
    _mm512_mul_ps,
    _mm512_div_ps
);
bit_mask!(K16);

impl Neg for F32x16 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // Flip the sign bit with an integer xor (a float xor would need AVX-512DQ).
        F32x16(present! {
            _mm512_castsi512_ps(_mm512_xor_si512(
                _mm512_castps_si512(self.0),
                _mm512_set1_epi32(i32::MIN),
            ))
        })
    }
}

/// `_mm512_cmp_ps_mask` with a predicate.
macro_rules! cmp512 {
    ($a:expr, $b:expr, $pred:ident) => {
        present! { _mm512_cmp_ps_mask::<$pred>($a, $b) }
    };
}

impl Lanes for F32x16 {
    type Elem = f32;
    #[inline(always)]
    fn store_f32(self, out: &mut [f32]) {
        self.store(out);
    }

    type Mask = K16;
    const WIDTH: usize = 16;

    #[inline(always)]
    fn splat(x: f32) -> Self {
        F32x16(present! { _mm512_set1_ps(x) })
    }
    #[inline(always)]
    fn load(values: &[f32]) -> Self {
        let v = &values[..16];
        // SAFETY: `v` holds 16 floats; `loadu` needs no alignment; AVX-512F is present.
        F32x16(unsafe { _mm512_loadu_ps(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let o = &mut out[..16];
        // SAFETY: `o` has room for 16 floats; `storeu` needs no alignment; AVX-512F is
        // present.
        unsafe { _mm512_storeu_ps(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F32x16(present! { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F32x16(present! { _mm512_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F32x16(present! { _mm512_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> K16 {
        K16(cmp512!(self.0, o.0, _CMP_LT_OQ))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> K16 {
        K16(cmp512!(self.0, o.0, _CMP_GT_OQ))
    }
    #[inline(always)]
    fn le(self, o: Self) -> K16 {
        K16(cmp512!(self.0, o.0, _CMP_LE_OQ))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> K16 {
        K16(cmp512!(self.0, o.0, _CMP_EQ_OQ))
    }
    #[inline(always)]
    fn is_nan(self) -> K16 {
        K16(cmp512!(self.0, self.0, _CMP_UNORD_Q))
    }
    #[inline(always)]
    fn sign_negative(self) -> K16 {
        // As integers, a set sign bit is a negative number.
        K16(
            present! { _mm512_cmplt_epi32_mask(_mm512_castps_si512(self.0), _mm512_setzero_si512()) },
        )
    }
    #[inline(always)]
    fn select(m: K16, a: Self, b: Self) -> Self {
        F32x16(present! { _mm512_mask_blend_ps(m.0, b.0, a.0) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F32x16(present! { _mm512_castsi512_ps(_mm512_set1_epi32(id as i32)) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f32; 16];
        self.store(&mut v);
        for (o, x) in out[..16].iter_mut().zip(v) {
            *o = x.to_bits();
        }
    }
}

/// 8 × `f64` in an AVX-512 register.
#[derive(Clone, Copy, Debug)]
pub struct F64x8(__m512d);
/// Mask of [`F64x8`]: one bit per lane.
#[derive(Clone, Copy, Debug)]
pub struct K8(__mmask8);

ops!(
    F64x8,
    _mm512_add_pd,
    _mm512_sub_pd,
    _mm512_mul_pd,
    _mm512_div_pd
);
bit_mask!(K8);

impl Neg for F64x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x8(present! {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}

/// `_mm512_cmp_pd_mask` with a predicate.
macro_rules! cmp512d {
    ($a:expr, $b:expr, $pred:ident) => {
        present! { _mm512_cmp_pd_mask::<$pred>($a, $b) }
    };
}

impl Lanes for F64x8 {
    type Elem = f64;
    type Mask = K8;
    const WIDTH: usize = 8;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x8(present! { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn load(values: &[f64]) -> Self {
        let v = &values[..8];
        // SAFETY: `v` holds 8 doubles; `loadu` needs no alignment; AVX-512F is present.
        F64x8(unsafe { _mm512_loadu_pd(v.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        let o = &mut out[..8];
        // SAFETY: `o` has room for 8 doubles; `storeu` needs no alignment; AVX-512F is
        // present.
        unsafe { _mm512_storeu_pd(o.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x8(present! { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F64x8(present! { _mm512_min_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F64x8(present! { _mm512_max_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> K8 {
        K8(cmp512d!(self.0, o.0, _CMP_LT_OQ))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> K8 {
        K8(cmp512d!(self.0, o.0, _CMP_GT_OQ))
    }
    #[inline(always)]
    fn le(self, o: Self) -> K8 {
        K8(cmp512d!(self.0, o.0, _CMP_LE_OQ))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> K8 {
        K8(cmp512d!(self.0, o.0, _CMP_EQ_OQ))
    }
    #[inline(always)]
    fn is_nan(self) -> K8 {
        K8(cmp512d!(self.0, self.0, _CMP_UNORD_Q))
    }
    #[inline(always)]
    fn sign_negative(self) -> K8 {
        K8(
            present! { _mm512_cmplt_epi64_mask(_mm512_castpd_si512(self.0), _mm512_setzero_si512()) },
        )
    }
    #[inline(always)]
    fn select(m: K8, a: Self, b: Self) -> Self {
        F64x8(present! { _mm512_mask_blend_pd(m.0, b.0, a.0) })
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        F64x8(present! { _mm512_castsi512_pd(_mm512_set1_epi64(i64::from(id))) })
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        let mut v = [0.0f64; 8];
        self.store(&mut v);
        for (o, x) in out[..8].iter_mut().zip(v) {
            *o = x.to_bits() as u32;
        }
    }
}
