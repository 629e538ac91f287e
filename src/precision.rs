//! The number types the lecture math is generic over.
//!
//! Every formula whose accuracy is part of the lesson (the pixel-to-ray mapping, the
//! sphere quadratic, the slab intervals, the render loop) is written once, generic over
//! [`Real`], and instantiated at `f32` or `f64` (`--precision`). Each precision names a
//! [`Real::Reference`] one step more precise — `f64` for `f32`, double-double
//! ([`twofloat::TwoFloat`], about 106 significant bits) for `f64` — in which the same
//! formulas are evaluated from the same inputs to measure the error of a run.
//!
//! Vectors are `glam`'s [`glam::Vec3`] and [`glam::DVec3`] (plain scalar structs, no SIMD
//! lanes, so results do not depend on the CPU), and [`DdVec3`] for the double-double
//! reference.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

use glam::{DVec3, Vec3};
use twofloat::TwoFloat;

/// A floating-point type the lecture formulas can be evaluated in.
pub trait Real:
    Copy
    + Send
    + Sync
    + PartialEq
    + PartialOrd
    + fmt::Debug
    + fmt::Display
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The 3-vector of this precision.
    type V3: Vector3<Self>;
    /// The next more precise type, used as the error reference of a run.
    type Reference: Real;
    /// `"f32"`, `"f64"` or `"dd"`.
    const NAME: &'static str;
    /// Unit roundoff `ε = 2^-p` (half an ulp of 1): `2^-24`, `2^-53`, `2^-104`.
    const UNIT_ROUNDOFF: f64;
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// ½.
    const HALF: Self;
    /// +∞ (for double-double: its `f64` infinity; never used in arithmetic).
    const INFINITY: Self;

    /// Round an `f64` to this precision.
    fn from_f64(x: f64) -> Self;
    /// Widen (or, for double-double, round) to `f64`.
    fn to_f64(self) -> f64;
    /// Convert exactly into the reference precision.
    fn to_reference(self) -> Self::Reference;
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// Neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// NaN.
    fn is_nan(self) -> bool;
    /// The sign bit is set (true for −0 and −∞).
    fn is_sign_negative(self) -> bool;
    /// Write this number to a JSON serializer at its own precision (shortest round-trip
    /// digits, so an `f32` prints as `0.1`, not `0.10000000149011612`).
    fn serialize_number<S: serde::Serializer>(self, s: S) -> Result<S::Ok, S::Error>;

    /// `γ_n = nε / (1 − nε)`, the classic bound on the relative error of `n` rounded
    /// operations (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1).
    fn gamma_n(n: u32) -> Self {
        let ne = f64::from(n) * Self::UNIT_ROUNDOFF;
        Self::from_f64(ne / (1.0 - ne))
    }
}

/// A 3-vector over a [`Real`], with the operations the lecture uses.
pub trait Vector3<T>:
    Copy
    + Send
    + Sync
    + fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<T, Output = Self>
    + Neg<Output = Self>
{
    /// `(x, y, z)`.
    fn new(x: T, y: T, z: T) -> Self;
    /// Component `i` (0 = x, 1 = y, 2 = z).
    fn axis(self, i: usize) -> T;
    /// Dot product `a·b` (summed x, y, z in that order).
    fn dot(self, other: Self) -> T;
    /// Cross product `a × b`.
    fn cross(self, other: Self) -> Self;
    /// `(x, y, z)` as an array.
    fn to_array(self) -> [T; 3];
    /// Round an `f64` vector to this precision.
    fn from_dvec3(v: DVec3) -> Self;
    /// Widen (or round) to an `f64` vector.
    fn to_dvec3(self) -> DVec3;

    /// `|a|² = a·a`.
    fn length_squared(self) -> T {
        self.dot(self)
    }
    /// `|a|`.
    fn length(self) -> T
    where
        T: Real,
    {
        self.length_squared().sqrt()
    }
    /// `a / |a|`.
    fn normalize(self) -> Self
    where
        T: Real,
    {
        self * (T::ONE / self.length())
    }
    /// Build from an array.
    fn from_array(a: [T; 3]) -> Self {
        let [x, y, z] = a;
        Self::new(x, y, z)
    }
}

/// The precision of a run, chosen with `--precision`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// IEEE single precision (24-bit significand); the default.
    F32,
    /// IEEE double precision (53-bit significand).
    F64,
}

impl Precision {
    /// `"f32"` or `"f64"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => f32::NAME,
            Precision::F64 => f64::NAME,
        }
    }
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

macro_rules! impl_real_ieee {
    ($t:ty, $v:ty, $reference:ty, $name:literal, $bits:literal, $widen:expr) => {
        impl Real for $t {
            type V3 = $v;
            type Reference = $reference;
            const NAME: &'static str = $name;
            const UNIT_ROUNDOFF: f64 = 1.0 / (1u128 << $bits) as f64;
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const INFINITY: Self = <$t>::INFINITY;

            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            #[inline]
            fn to_reference(self) -> $reference {
                $widen(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline]
            fn is_sign_negative(self) -> bool {
                <$t>::is_sign_negative(self)
            }
            fn serialize_number<S: serde::Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
                serde::Serialize::serialize(&self, s)
            }
        }

        impl Vector3<$t> for $v {
            #[inline]
            fn new(x: $t, y: $t, z: $t) -> Self {
                <$v>::new(x, y, z)
            }
            #[inline]
            fn axis(self, i: usize) -> $t {
                self[i]
            }
            #[inline]
            fn dot(self, other: Self) -> $t {
                <$v>::dot(self, other)
            }
            #[inline]
            fn cross(self, other: Self) -> Self {
                <$v>::cross(self, other)
            }
            #[inline]
            fn to_array(self) -> [$t; 3] {
                <$v>::to_array(&self)
            }
            #[inline]
            fn from_dvec3(v: DVec3) -> Self {
                <$v>::new(v.x as $t, v.y as $t, v.z as $t)
            }
            #[inline]
            fn to_dvec3(self) -> DVec3 {
                DVec3::new(f64::from(self.x), f64::from(self.y), f64::from(self.z))
            }
        }
    };
}

impl_real_ieee!(f32, Vec3, f64, "f32", 24, f64::from);
impl_real_ieee!(f64, DVec3, TwoFloat, "f64", 53, TwoFloat::from_f64);

impl Real for TwoFloat {
    type V3 = DdVec3;
    type Reference = TwoFloat;
    const NAME: &'static str = "dd";
    // Double-double arithmetic is accurate to about 2^-104 relative per operation
    // (Joldes, Muller, Popescu 2017 bound the basic operations by small multiples of
    // 2^-106); 2^-104 is a safe single figure.
    const UNIT_ROUNDOFF: f64 = 1.0 / (1u128 << 104) as f64;
    const ZERO: Self = TwoFloat::from_f64(0.0);
    const ONE: Self = TwoFloat::from_f64(1.0);
    const TWO: Self = TwoFloat::from_f64(2.0);
    const HALF: Self = TwoFloat::from_f64(0.5);
    const INFINITY: Self = TwoFloat::from_f64(f64::INFINITY);

    fn from_f64(x: f64) -> Self {
        TwoFloat::from_f64(x)
    }
    fn to_f64(self) -> f64 {
        self.hi() + self.lo()
    }
    fn to_reference(self) -> Self {
        self
    }
    fn sqrt(self) -> Self {
        TwoFloat::sqrt(self)
    }
    fn abs(self) -> Self {
        TwoFloat::abs(&self)
    }
    fn is_finite(self) -> bool {
        self.hi().is_finite()
    }
    fn is_nan(self) -> bool {
        self.hi().is_nan()
    }
    fn is_sign_negative(self) -> bool {
        TwoFloat::is_sign_negative(&self)
    }
    fn serialize_number<S: serde::Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.to_f64())
    }
}

/// A 3-vector of double-double numbers: the reference precision of `f64` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DdVec3 {
    /// x component.
    pub x: TwoFloat,
    /// y component.
    pub y: TwoFloat,
    /// z component.
    pub z: TwoFloat,
}

impl Add for DdVec3 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        DdVec3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for DdVec3 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        DdVec3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Mul<TwoFloat> for DdVec3 {
    type Output = Self;
    fn mul(self, k: TwoFloat) -> Self {
        DdVec3 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
}

impl Neg for DdVec3 {
    type Output = Self;
    fn neg(self) -> Self {
        DdVec3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl Vector3<TwoFloat> for DdVec3 {
    fn new(x: TwoFloat, y: TwoFloat, z: TwoFloat) -> Self {
        DdVec3 { x, y, z }
    }
    fn axis(self, i: usize) -> TwoFloat {
        [self.x, self.y, self.z][i]
    }
    fn dot(self, o: Self) -> TwoFloat {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    fn cross(self, o: Self) -> Self {
        DdVec3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    fn to_array(self) -> [TwoFloat; 3] {
        [self.x, self.y, self.z]
    }
    fn from_dvec3(v: DVec3) -> Self {
        DdVec3 {
            x: v.x.into(),
            y: v.y.into(),
            z: v.z.into(),
        }
    }
    fn to_dvec3(self) -> DVec3 {
        DVec3::new(self.x.to_f64(), self.y.to_f64(), self.z.to_f64())
    }
}

/// Widen a vector exactly into the reference precision of its scalar type.
pub fn widen<T: Real>(v: T::V3) -> <T::Reference as Real>::V3 {
    let [x, y, z] = v.to_array();
    <T::Reference as Real>::V3::new(x.to_reference(), y.to_reference(), z.to_reference())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_roundoff_matches_the_machine_epsilon() {
        // Rust's EPSILON is the gap between 1 and the next number, twice the unit roundoff.
        assert_eq!(f32::UNIT_ROUNDOFF, f64::from(f32::EPSILON) / 2.0);
        assert_eq!(f64::UNIT_ROUNDOFF, f64::EPSILON / 2.0);
    }

    #[test]
    fn widening_to_the_reference_is_exact() {
        let x = 0.1f32;
        assert_eq!(x.to_reference(), f64::from(x));
        let y = 0.1f64;
        let dd = y.to_reference();
        assert_eq!(dd.hi(), y);
        assert_eq!(dd.lo(), 0.0);
    }

    #[test]
    fn double_double_carries_more_digits_than_f64() {
        // 1 + 2^-70 is 1 in f64 but not in double-double.
        let tiny = TwoFloat::from_f64(2f64.powi(-70));
        let sum = TwoFloat::ONE + tiny;
        assert_eq!(sum.hi(), 1.0);
        assert_eq!(sum.lo(), 2f64.powi(-70));
        let v = DdVec3::new(sum, TwoFloat::ZERO, TwoFloat::ZERO);
        assert_eq!(
            (v - DdVec3::new(TwoFloat::ONE, TwoFloat::ZERO, TwoFloat::ZERO))
                .x
                .to_f64(),
            2f64.powi(-70)
        );
    }

    #[test]
    fn gamma_n_is_the_standard_bound() {
        let g3 = f32::gamma_n(3);
        let expected = 3.0 * 2f64.powi(-24) / (1.0 - 3.0 * 2f64.powi(-24));
        assert_eq!(g3, expected as f32);
    }
}
