//! What depends on the machine the tracer runs on: the SIMD instruction sets of the CPU,
//! chosen at run time, and huge-page advice for large buffers.
//!
//! **This is the only module of the crate allowed to contain `unsafe` code** (the crate
//! root denies it everywhere else). Every `unsafe` block here carries a `SAFETY:` comment.
//! There are three kinds:
//!
//! 1. *Calling a function compiled for an instruction set* (`#[target_feature]`), which the
//!    default build may not assume (the release build is portable: no `target-cpu=native`).
//!    Sound because [`Isa`] values for AVX2 and AVX-512 exist only after the CPU was asked
//!    (`is_x86_feature_detected!`), and the lane types of those instruction sets are
//!    private to [`x86`]: the only way to run code on them is [`Element::dispatch`] with
//!    a detected [`Isa`].
//! 2. *Intrinsics and unaligned loads/stores* inside those lane types: the instruction set
//!    is present (point 1) and every load and store is bounds-checked first.
//! 3. *`madvise`* in [`memory`], which only gives the kernel advice about pages of a
//!    buffer we own.
//!
//! # Lanes
//!
//! The fast render kernel is written once, generic over [`Lanes`]: `WIDTH` numbers of one
//! precision side by side, with exactly the IEEE operations of the scalar code — add,
//! subtract, multiply, divide, square root, compare, select. There is no fused
//! multiply-add, no approximate reciprocal or reciprocal square root: IEEE `+ − × ÷ √`
//! are correctly rounded in every width, so lane `k` computes bit for bit what the scalar
//! teaching loop computes for the same ray. The widths:
//!
//! | [`Isa`] | `f32` lanes | `f64` lanes | where |
//! |---|---|---|---|
//! | `avx512` | 16 | 8 | x86-64 with AVX-512F (detected at run time) |
//! | `avx2` | 8 | 4 | x86-64 with AVX2 (detected at run time) |
//! | `sse2` | 4 | 2 | every x86-64 CPU (part of the architecture) |
//! | `portable` | 1 | 1 | every CPU: plain Rust, no intrinsics |

#![allow(unsafe_code)]

pub mod memory;
mod portable;
#[cfg(target_arch = "x86_64")]
mod x86;

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use crate::precision::Real;

/// A SIMD instruction set the fast kernel can run on, known to be present on this CPU.
///
/// Values are only made by [`Isa::available`], [`Isa::widest`], [`Isa::named`] and
/// [`Isa::PORTABLE`], each of which checks the CPU first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Isa(Level);

/// The instruction sets, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Level {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Sse2,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    /// Plain Rust, one lane: runs on every CPU.
    pub const PORTABLE: Isa = Isa(Level::Portable);

    /// Every instruction set this CPU runs, narrowest first.
    pub fn available() -> Vec<Isa> {
        static DETECTED: std::sync::OnceLock<Vec<Isa>> = std::sync::OnceLock::new();
        DETECTED
            .get_or_init(|| {
                #[allow(unused_mut)]
                let mut v = vec![Isa::PORTABLE];
                #[cfg(target_arch = "x86_64")]
                {
                    // SSE2 is part of x86-64: every such CPU has it.
                    v.push(Isa(Level::Sse2));
                    if std::arch::is_x86_feature_detected!("avx2") {
                        v.push(Isa(Level::Avx2));
                    }
                    // `avx512f` code is compiled with the features it implies (AVX2, FMA,
                    // F16C), so the CPU must have those too (every AVX-512 CPU does).
                    if std::arch::is_x86_feature_detected!("avx512f")
                        && std::arch::is_x86_feature_detected!("avx2")
                        && std::arch::is_x86_feature_detected!("fma")
                        && std::arch::is_x86_feature_detected!("f16c")
                    {
                        v.push(Isa(Level::Avx512));
                    }
                }
                v
            })
            .clone()
    }

    /// The widest instruction set of this CPU.
    pub fn widest() -> Isa {
        *Isa::available()
            .last()
            .expect("portable is always available")
    }

    /// The instruction set `--kernel auto` uses: the widest. Measured on the development
    /// machine (a Zen 4 EPYC, whose AVX-512 units are 256 bits wide inside), AVX-512 beat
    /// AVX2 by 6–116 % in all but one of the benchmark cases (10 000 spheres in `f64`:
    /// 8 % slower; `docs/performance.md`): fewer instructions per ray, and compares
    /// straight into mask registers.
    pub fn fastest() -> Isa {
        Isa::widest()
    }

    /// The instruction set called `name` (as [`Isa::name`] spells it), if this CPU has it.
    pub fn named(name: &str) -> Option<Isa> {
        Isa::available().into_iter().find(|isa| isa.name() == name)
    }

    /// `"avx512"`, `"avx2"`, `"sse2"` or `"portable"`.
    pub fn name(self) -> &'static str {
        match self.0 {
            Level::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Level::Sse2 => "sse2",
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => "avx512",
        }
    }

    /// Lanes per vector for numbers of `bytes` bytes (4 for `f32`, 8 for `f64`).
    pub fn lanes(self, bytes: usize) -> usize {
        let _ = bytes; // unused where only `portable` exists
        match self.0 {
            Level::Portable => 1,
            #[cfg(target_arch = "x86_64")]
            Level::Sse2 => 16 / bytes,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => 32 / bytes,
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => 64 / bytes,
        }
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A mask: one yes/no per lane, the result of comparing [`Lanes`].
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Some lane is set.
    fn any(self) -> bool;
}

/// `WIDTH` numbers of one precision, operated on together; see the module docs.
///
/// Every operation is the IEEE operation of the scalar type applied lane by lane, with
/// the scalar's rounding: lane `k` of `a + b` is exactly `a[k] + b[k]`. Comparisons are
/// the ordered, non-signalling ones of Rust (`false` when either side is NaN).
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The scalar type of a lane.
    type Elem: Real;
    /// The result of a comparison.
    type Mask: Mask;
    /// Lanes per vector.
    const WIDTH: usize;

    /// Every lane `x`.
    fn splat(x: Self::Elem) -> Self;
    /// The first `WIDTH` values of `values` (panics if there are fewer).
    fn load(values: &[Self::Elem]) -> Self;
    /// Write the lanes to the first `WIDTH` places of `out` (panics if there are fewer).
    fn store(self, out: &mut [Self::Elem]);
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// The smaller of each pair. For inputs without NaN; of `±0` either may come back.
    fn min(self, other: Self) -> Self;
    /// The larger of each pair. For inputs without NaN; of `±0` either may come back.
    fn max(self, other: Self) -> Self;
    /// `self < other`.
    fn lt(self, other: Self) -> Self::Mask;
    /// `self > other`.
    fn gt(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn le(self, other: Self) -> Self::Mask;
    /// `self == other` (`+0 == −0`).
    fn eq(self, other: Self) -> Self::Mask;
    /// The lane is NaN.
    fn is_nan(self) -> Self::Mask;
    /// The sign bit is set (true for `−0` and `−∞`), as [`Real::is_sign_negative`].
    fn sign_negative(self) -> Self::Mask;
    /// `a` where `mask` is set, else `b`: the bits of the chosen lane, unchanged.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Every lane holding the bit pattern `id` (an object index carried through
    /// [`Lanes::select`], never used in arithmetic).
    fn splat_id(id: u32) -> Self;
    /// The ids of [`Lanes::splat_id`] back, into the first `WIDTH` places of `out`.
    fn store_ids(self, out: &mut [u32]);

    /// Each lane rounded to `f32` (`x as f32`: to nearest, ties to even), into the first
    /// `WIDTH` places of `out`. Exact for `f32` lanes.
    #[inline(always)]
    fn store_f32(self, out: &mut [f32]) {
        let mut lanes = [Self::Elem::ZERO; 16];
        self.store(&mut lanes);
        for (o, x) in out[..Self::WIDTH].iter_mut().zip(lanes) {
            *o = x.to_f64() as f32;
        }
    }
}

/// Work to run on lanes of precision `T`, at whichever width [`Element::dispatch`]
/// chooses. Implementations mark `run` `#[inline(always)]`, so that it is compiled
/// inside the instruction-set function that calls it.
pub trait LaneJob<T: Real> {
    /// What the work returns.
    type Output;
    /// Do the work with lanes `L`.
    fn run<L: Lanes<Elem = T>>(self) -> Self::Output;
}

/// A precision the fast kernel runs in (`f32`, `f64`): it knows its lane types.
pub trait Element: Real {
    /// Run `job` with this precision's lanes of `isa`.
    fn dispatch<J: LaneJob<Self>>(isa: Isa, job: J) -> J::Output;
}

macro_rules! impl_element {
    ($t:ty, $sse:ident, $avx2:ident, $avx512:ident) => {
        impl Element for $t {
            #[inline]
            fn dispatch<J: LaneJob<$t>>(isa: Isa, job: J) -> J::Output {
                match isa.0 {
                    Level::Portable => job.run::<portable::One<$t>>(),
                    #[cfg(target_arch = "x86_64")]
                    Level::Sse2 => job.run::<x86::$sse>(),
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: an `Isa` with `Level::Avx2` is only made by `Isa::available`
                    // after `is_x86_feature_detected!("avx2")` said yes.
                    Level::Avx2 => unsafe { x86::with_avx2::<$t, x86::$avx2, J>(job) },
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: as above, with `avx512f` and the features it implies detected.
                    Level::Avx512 => unsafe { x86::with_avx512::<$t, x86::$avx512, J>(job) },
                }
            }
        }
    };
}

impl_element!(f32, F32x4, F32x8, F32x16);
impl_element!(f64, F64x2, F64x4, F64x8);

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the lane operations on fixed inputs and returns every lane's result as bits,
    /// so each instruction set can be compared with the portable one bit for bit.
    struct Exercise<T: Real>(Vec<T>, Vec<T>);

    impl<T: Real> LaneJob<T> for Exercise<T> {
        type Output = Vec<u64>;
        #[inline(always)]
        fn run<L: Lanes<Elem = T>>(self) -> Vec<u64> {
            let w = L::WIDTH;
            let mut out = Vec::new();
            let bits = |x: T| x.to_f64().to_bits();
            for (a, b) in self.0.chunks(w).zip(self.1.chunks(w)) {
                if a.len() < w {
                    break;
                }
                let (x, y) = (L::load(a), L::load(b));
                let one = L::splat(T::ONE);
                let zero = L::splat(T::ZERO);
                let results = [
                    x + y,
                    x - y,
                    x * y,
                    x / y,
                    -x,
                    x.sqrt(),
                    L::select(x.lt(y), one, zero),
                    L::select(x.gt(y), one, zero),
                    L::select(x.le(y), one, zero),
                    L::select(x.eq(y), one, zero),
                    L::select(x.is_nan(), one, zero),
                    L::select(x.sign_negative(), one, zero),
                    L::select(x.lt(y) & !y.is_nan(), x, y),
                    L::select(x.gt(y) | x.is_nan(), x, y),
                ];
                let mut lanes: Vec<Vec<T>> = Vec::new();
                for r in results {
                    let mut v = vec![T::ZERO; w];
                    r.store(&mut v);
                    lanes.push(v);
                }
                // min/max on NaN-free, non-zero pairs only (their documented domain).
                let (p, q) = (x * x + one, y * y + one);
                for r in [p.min(q), p.max(q)] {
                    let mut v = vec![T::ZERO; w];
                    r.store(&mut v);
                    lanes.push(v);
                }
                let mut ids = vec![0u32; w];
                L::select(x.lt(y), L::splat_id(7), L::splat_id(u32::MAX)).store_ids(&mut ids);
                // Pair-major, so every width lists the same values in the same order.
                for k in 0..w {
                    out.extend(lanes.iter().map(|v| bits(v[k])));
                    out.push(u64::from(ids[k]));
                }
            }
            out
        }
    }

    fn inputs<T: Real>() -> (Vec<T>, Vec<T>) {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e-40,
            3.5,
            -2.25,
            1e30,
            7.0,
            0.1,
            -0.3,
            2.0,
            1e-300,
        ];
        let mut a = Vec::new();
        let mut b = Vec::new();
        for (k, &x) in special.iter().enumerate() {
            for (m, &y) in special.iter().enumerate() {
                a.push(T::from_f64(x));
                b.push(T::from_f64(y * if (k + m) % 3 == 0 { -1.0 } else { 1.0 }));
            }
        }
        (a, b)
    }

    fn all_isas_agree<T: Element>() {
        let (a, b) = inputs::<T>();
        // 256 pairs: a multiple of every width, so every lane count sees every pair.
        let reference = T::dispatch(Isa::PORTABLE, Exercise(a.clone(), b.clone()));
        for isa in Isa::available() {
            let got = T::dispatch(isa, Exercise(a.clone(), b.clone()));
            assert_eq!(
                got,
                reference,
                "{} {} differs from portable",
                isa.name(),
                T::NAME
            );
        }
    }

    #[test]
    fn every_instruction_set_computes_the_portable_bits() {
        all_isas_agree::<f32>();
        all_isas_agree::<f64>();
    }

    #[test]
    fn any_is_true_when_one_lane_is_set() {
        struct AnyOfOne;
        impl LaneJob<f32> for AnyOfOne {
            type Output = Vec<bool>;
            #[inline(always)]
            fn run<L: Lanes<Elem = f32>>(self) -> Vec<bool> {
                (0..L::WIDTH)
                    .map(|k| {
                        let mut v = vec![0.0f32; L::WIDTH];
                        v[k] = 1.0;
                        L::load(&v).gt(L::splat(0.5)).any()
                    })
                    .chain([L::splat(0.0).gt(L::splat(0.5)).any()])
                    .collect()
            }
        }
        for isa in Isa::available() {
            let got = f32::dispatch(isa, AnyOfOne);
            let w = got.len() - 1;
            assert!(got[..w].iter().all(|&b| b), "{isa}");
            assert!(!got[w], "{isa}");
        }
    }

    #[test]
    fn isa_names_round_trip() {
        for isa in Isa::available() {
            assert_eq!(Isa::named(isa.name()), Some(isa));
        }
        assert_eq!(Isa::named("portable"), Some(Isa::PORTABLE));
        assert_eq!(Isa::named("no-such-isa"), None);
    }
}
