//! x86-64 lanes: SSE2 (part of every x86-64 CPU), AVX2 and AVX-512F (detected at run time).
//!
//! The lane types are private to this module: code elsewhere reaches them only through
//! [`super::Element::dispatch`], which runs [`with_avx2`] or [`with_avx512`] only for an
//! [`super::Isa`] that detection produced. That is what makes the `unsafe` blocks below
//! sound: every AVX2 or AVX-512 intrinsic here executes on a CPU that has it.
//!
//! Operation by operation these are the IEEE instructions of the scalar code (`addps`,
//! `mulps`, `divps`, `sqrtps`, ordered quiet compares, blends); negation flips the sign
//! bit, like scalar `-x`. Nothing here is fused or approximate. The six lane types are
//! written by two macros, one for vector masks (SSE2, AVX2) and one for mask registers
//! (AVX-512), from the intrinsics of each; `tests` in the parent module check every
//! operation of every type against one lane of plain Rust, bit for bit.

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use super::portable::IdBits;
use super::{LaneJob, Lanes, Mask};
use crate::precision::Real;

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

/// What every lane type has in common, given its type, mask type, scalar, width and the
/// intrinsics of its register: the arithmetic operators, the loads and stores, and the
/// `Lanes` methods that are one intrinsic each. `$rest` are the type's other methods.
macro_rules! lanes_common {
    (
        $ty:ident($reg:ty), $mask:ident, $elem:ty, $w:literal,
        add $add:ident, sub $sub:ident, mul $mul:ident, div $div:ident,
        sqrt $sqrt:ident, min $min:ident, max $max:ident,
        set1 $set1:ident, loadu $loadu:ident, storeu $storeu:ident,
        { $($rest:tt)* }
    ) => {
        #[doc = concat!($w, " × `", stringify!($elem), "` in one register.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $ty($reg);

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

        impl Lanes for $ty {
            type Elem = $elem;
            type Mask = $mask;
            const WIDTH: usize = $w;

            #[inline(always)]
            fn splat(x: $elem) -> Self {
                $ty(present! { $set1(x) })
            }
            #[inline(always)]
            fn load(values: &[$elem]) -> Self {
                let v = &values[..$w];
                // SAFETY: `v` holds WIDTH values; `loadu` needs no alignment; the
                // instruction set is present (see `present!`).
                $ty(unsafe { $loadu(v.as_ptr()) })
            }
            #[inline(always)]
            fn store(self, out: &mut [$elem]) {
                let o = &mut out[..$w];
                // SAFETY: `o` has room for WIDTH values; `storeu` needs no alignment; the
                // instruction set is present.
                unsafe { $storeu(o.as_mut_ptr(), self.0) }
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $ty(present! { $sqrt(self.0) })
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                $ty(present! { $min(self.0, o.0) })
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                $ty(present! { $max(self.0, o.0) })
            }
            #[inline(always)]
            fn splat_id(id: u32) -> Self {
                // The id's bits in a lane; moved and blended, never computed with.
                Self::splat(<$elem as IdBits>::from_id(id))
            }
            #[inline(always)]
            fn store_ids(self, out: &mut [u32]) {
                let mut v = [<$elem>::default(); $w];
                self.store(&mut v);
                for (o, x) in out[..$w].iter_mut().zip(v) {
                    *o = x.to_id();
                }
            }
            $($rest)*
        }
    };
}

/// A lane type whose masks are vectors of all-ones or all-zeros lanes (SSE2, AVX2).
/// The compares, sign test, select and negation are given as expressions of their
/// arguments, `$ones` is an all-ones mask.
macro_rules! vector_lanes {
    (
        $ty:ident($reg:ty), $mask:ident, $elem:ty, $w:literal,
        add $add:ident, sub $sub:ident, mul $mul:ident, div $div:ident,
        sqrt $sqrt:ident, min $min:ident, max $max:ident,
        set1 $set1:ident, loadu $loadu:ident, storeu $storeu:ident,
        and $and:ident, or $or:ident, xor $xor:ident, movemask $movemask:ident, ones $ones:expr,
        lt |$la:ident, $lb:ident| $lt:expr,
        gt |$ga:ident, $gb:ident| $gt:expr,
        le |$ea:ident, $eb:ident| $le:expr,
        eq |$qa:ident, $qb:ident| $eq:expr,
        unord |$ua:ident| $unord:expr,
        sign |$sa:ident| $sign:expr,
        select |$m:ident, $a:ident, $b:ident| $select:expr,
        neg |$na:ident| $neg:expr
        $(, $f32_store:ident)?
    ) => {
        #[doc = concat!("Mask of [`", stringify!($ty), "`]: all-ones lanes are set.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $mask($reg);

        impl BitAnd for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $mask(present! { $and(self.0, o.0) })
            }
        }
        impl BitOr for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $mask(present! { $or(self.0, o.0) })
            }
        }
        impl Not for $mask {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $mask(present! { $xor(self.0, $ones) })
            }
        }
        impl Mask for $mask {
            #[inline(always)]
            fn any(self) -> bool {
                present! { $movemask(self.0) != 0 }
            }
        }
        impl Neg for $ty {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                let $na = self.0;
                $ty(present! { $neg })
            }
        }

        lanes_common! {
            $ty($reg), $mask, $elem, $w,
            add $add, sub $sub, mul $mul, div $div, sqrt $sqrt, min $min, max $max,
            set1 $set1, loadu $loadu, storeu $storeu,
            {
                #[inline(always)]
                fn lt(self, o: Self) -> $mask {
                    let ($la, $lb) = (self.0, o.0);
                    $mask(present! { $lt })
                }
                #[inline(always)]
                fn gt(self, o: Self) -> $mask {
                    let ($ga, $gb) = (self.0, o.0);
                    $mask(present! { $gt })
                }
                #[inline(always)]
                fn le(self, o: Self) -> $mask {
                    let ($ea, $eb) = (self.0, o.0);
                    $mask(present! { $le })
                }
                #[inline(always)]
                fn eq(self, o: Self) -> $mask {
                    let ($qa, $qb) = (self.0, o.0);
                    $mask(present! { $eq })
                }
                #[inline(always)]
                fn is_nan(self) -> $mask {
                    let $ua = self.0;
                    $mask(present! { $unord })
                }
                #[inline(always)]
                fn sign_negative(self) -> $mask {
                    let $sa = self.0;
                    $mask(present! { $sign })
                }
                #[inline(always)]
                fn select(mask: $mask, a: Self, b: Self) -> Self {
                    let ($m, $a, $b) = (mask.0, a.0, b.0);
                    $ty(present! { $select })
                }
                $(
                    #[inline(always)]
                    fn $f32_store(self, out: &mut [f32]) {
                        self.store(out);
                    }
                )?
            }
        }
    };
}

/// A lane type of AVX-512F, masks in mask registers (one bit per lane). Only AVX-512F
/// instructions are used (no DQ/VL/BW), so every AVX-512 CPU runs them.
macro_rules! mask_register_lanes {
    (
        $ty:ident($reg:ty), $mask:ident($bits:ty), $elem:ty, $w:literal,
        add $add:ident, sub $sub:ident, mul $mul:ident, div $div:ident,
        sqrt $sqrt:ident, min $min:ident, max $max:ident,
        set1 $set1:ident, loadu $loadu:ident, storeu $storeu:ident,
        cmp $cmp:ident, blend $blend:ident,
        // The sign bit as an integer compare, and negation as an integer xor (a float
        // xor would need AVX-512DQ).
        sign |$sa:ident| $sign:expr,
        neg |$na:ident| $neg:expr
        $(, $f32_store:ident)?
    ) => {
        #[doc = concat!("Mask of [`", stringify!($ty), "`]: one bit per lane.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $mask($bits);

        impl BitAnd for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $mask(self.0 & o.0)
            }
        }
        impl BitOr for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $mask(self.0 | o.0)
            }
        }
        impl Not for $mask {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $mask(!self.0)
            }
        }
        impl Mask for $mask {
            #[inline(always)]
            fn any(self) -> bool {
                self.0 != 0
            }
        }
        impl Neg for $ty {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                let $na = self.0;
                $ty(present! { $neg })
            }
        }

        lanes_common! {
            $ty($reg), $mask, $elem, $w,
            add $add, sub $sub, mul $mul, div $div, sqrt $sqrt, min $min, max $max,
            set1 $set1, loadu $loadu, storeu $storeu,
            {
                #[inline(always)]
                fn lt(self, o: Self) -> $mask {
                    $mask(present! { $cmp::<_CMP_LT_OQ>(self.0, o.0) })
                }
                #[inline(always)]
                fn gt(self, o: Self) -> $mask {
                    $mask(present! { $cmp::<_CMP_GT_OQ>(self.0, o.0) })
                }
                #[inline(always)]
                fn le(self, o: Self) -> $mask {
                    $mask(present! { $cmp::<_CMP_LE_OQ>(self.0, o.0) })
                }
                #[inline(always)]
                fn eq(self, o: Self) -> $mask {
                    $mask(present! { $cmp::<_CMP_EQ_OQ>(self.0, o.0) })
                }
                #[inline(always)]
                fn is_nan(self) -> $mask {
                    $mask(present! { $cmp::<_CMP_UNORD_Q>(self.0, self.0) })
                }
                #[inline(always)]
                fn sign_negative(self) -> $mask {
                    let $sa = self.0;
                    $mask(present! { $sign })
                }
                #[inline(always)]
                fn select(mask: $mask, a: Self, b: Self) -> Self {
                    // `mask_blend(k, x, y)` takes y where k is set.
                    $ty(present! { $blend(mask.0, b.0, a.0) })
                }
                $(
                    #[inline(always)]
                    fn $f32_store(self, out: &mut [f32]) {
                        self.store(out);
                    }
                )?
            }
        }
    };
}

// SSE2: 4 × f32, 2 × f64.

vector_lanes! {
    F32x4(__m128), M32x4, f32, 4,
    add _mm_add_ps, sub _mm_sub_ps, mul _mm_mul_ps, div _mm_div_ps,
    sqrt _mm_sqrt_ps, min _mm_min_ps, max _mm_max_ps,
    set1 _mm_set1_ps, loadu _mm_loadu_ps, storeu _mm_storeu_ps,
    and _mm_and_ps, or _mm_or_ps, xor _mm_xor_ps, movemask _mm_movemask_ps,
    ones _mm_castsi128_ps(_mm_set1_epi32(-1)),
    lt |a, b| _mm_cmplt_ps(a, b),
    gt |a, b| _mm_cmpgt_ps(a, b),
    le |a, b| _mm_cmple_ps(a, b),
    eq |a, b| _mm_cmpeq_ps(a, b),
    unord |a| _mm_cmpunord_ps(a, a),
    // Spread the sign bit over the lane.
    sign |x| _mm_castsi128_ps(_mm_srai_epi32::<31>(_mm_castps_si128(x))),
    select |m, a, b| _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b)),
    neg |x| _mm_xor_ps(x, _mm_set1_ps(-0.0)),
    store_f32
}

vector_lanes! {
    F64x2(__m128d), M64x2, f64, 2,
    add _mm_add_pd, sub _mm_sub_pd, mul _mm_mul_pd, div _mm_div_pd,
    sqrt _mm_sqrt_pd, min _mm_min_pd, max _mm_max_pd,
    set1 _mm_set1_pd, loadu _mm_loadu_pd, storeu _mm_storeu_pd,
    and _mm_and_pd, or _mm_or_pd, xor _mm_xor_pd, movemask _mm_movemask_pd,
    ones _mm_castsi128_pd(_mm_set1_epi32(-1)),
    lt |a, b| _mm_cmplt_pd(a, b),
    gt |a, b| _mm_cmpgt_pd(a, b),
    le |a, b| _mm_cmple_pd(a, b),
    eq |a, b| _mm_cmpeq_pd(a, b),
    unord |a| _mm_cmpunord_pd(a, a),
    // SSE2 has no 64-bit arithmetic shift: spread the sign over the high 32 bits of each
    // lane, then copy each high half over its low half.
    sign |x| _mm_castsi128_pd(_mm_shuffle_epi32::<0b11_11_01_01>(_mm_srai_epi32::<31>(
        _mm_castpd_si128(x)
    ))),
    select |m, a, b| _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b)),
    neg |x| _mm_xor_pd(x, _mm_set1_pd(-0.0))
}

// AVX2: 8 × f32, 4 × f64. `blendv` chooses by the sign bit of the mask lane.

vector_lanes! {
    F32x8(__m256), M32x8, f32, 8,
    add _mm256_add_ps, sub _mm256_sub_ps, mul _mm256_mul_ps, div _mm256_div_ps,
    sqrt _mm256_sqrt_ps, min _mm256_min_ps, max _mm256_max_ps,
    set1 _mm256_set1_ps, loadu _mm256_loadu_ps, storeu _mm256_storeu_ps,
    and _mm256_and_ps, or _mm256_or_ps, xor _mm256_xor_ps, movemask _mm256_movemask_ps,
    ones _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
    lt |a, b| _mm256_cmp_ps::<_CMP_LT_OQ>(a, b),
    gt |a, b| _mm256_cmp_ps::<_CMP_GT_OQ>(a, b),
    le |a, b| _mm256_cmp_ps::<_CMP_LE_OQ>(a, b),
    eq |a, b| _mm256_cmp_ps::<_CMP_EQ_OQ>(a, b),
    unord |a| _mm256_cmp_ps::<_CMP_UNORD_Q>(a, a),
    // All ones where the sign bit is set, else zero.
    sign |x| _mm256_blendv_ps(_mm256_setzero_ps(), _mm256_castsi256_ps(_mm256_set1_epi32(-1)), x),
    select |m, a, b| _mm256_blendv_ps(b, a, m),
    neg |x| _mm256_xor_ps(x, _mm256_set1_ps(-0.0)),
    store_f32
}

vector_lanes! {
    F64x4(__m256d), M64x4, f64, 4,
    add _mm256_add_pd, sub _mm256_sub_pd, mul _mm256_mul_pd, div _mm256_div_pd,
    sqrt _mm256_sqrt_pd, min _mm256_min_pd, max _mm256_max_pd,
    set1 _mm256_set1_pd, loadu _mm256_loadu_pd, storeu _mm256_storeu_pd,
    and _mm256_and_pd, or _mm256_or_pd, xor _mm256_xor_pd, movemask _mm256_movemask_pd,
    ones _mm256_castsi256_pd(_mm256_set1_epi32(-1)),
    lt |a, b| _mm256_cmp_pd::<_CMP_LT_OQ>(a, b),
    gt |a, b| _mm256_cmp_pd::<_CMP_GT_OQ>(a, b),
    le |a, b| _mm256_cmp_pd::<_CMP_LE_OQ>(a, b),
    eq |a, b| _mm256_cmp_pd::<_CMP_EQ_OQ>(a, b),
    unord |a| _mm256_cmp_pd::<_CMP_UNORD_Q>(a, a),
    sign |x| _mm256_blendv_pd(_mm256_setzero_pd(), _mm256_castsi256_pd(_mm256_set1_epi32(-1)), x),
    select |m, a, b| _mm256_blendv_pd(b, a, m),
    neg |x| _mm256_xor_pd(x, _mm256_set1_pd(-0.0))
}

// AVX-512F: 16 × f32, 8 × f64.

mask_register_lanes! {
    F32x16(__m512), K16(__mmask16), f32, 16,
    add _mm512_add_ps, sub _mm512_sub_ps, mul _mm512_mul_ps, div _mm512_div_ps,
    sqrt _mm512_sqrt_ps, min _mm512_min_ps, max _mm512_max_ps,
    set1 _mm512_set1_ps, loadu _mm512_loadu_ps, storeu _mm512_storeu_ps,
    cmp _mm512_cmp_ps_mask, blend _mm512_mask_blend_ps,
    sign |x| _mm512_cmplt_epi32_mask(_mm512_castps_si512(x), _mm512_setzero_si512()),
    neg |x| _mm512_castsi512_ps(_mm512_xor_si512(
        _mm512_castps_si512(x),
        _mm512_set1_epi32(i32::MIN)
    )),
    store_f32
}

mask_register_lanes! {
    F64x8(__m512d), K8(__mmask8), f64, 8,
    add _mm512_add_pd, sub _mm512_sub_pd, mul _mm512_mul_pd, div _mm512_div_pd,
    sqrt _mm512_sqrt_pd, min _mm512_min_pd, max _mm512_max_pd,
    set1 _mm512_set1_pd, loadu _mm512_loadu_pd, storeu _mm512_storeu_pd,
    cmp _mm512_cmp_pd_mask, blend _mm512_mask_blend_pd,
    sign |x| _mm512_cmplt_epi64_mask(_mm512_castpd_si512(x), _mm512_setzero_si512()),
    neg |x| _mm512_castsi512_pd(_mm512_xor_si512(
        _mm512_castpd_si512(x),
        _mm512_set1_epi64(i64::MIN)
    ))
}
