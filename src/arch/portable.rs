//! One lane of plain Rust: the fallback that runs on every CPU, and the reference the
//! instruction-set lanes are tested against. No `unsafe` here.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use super::{Lanes, Mask};
use crate::precision::Real;

/// A single number in the role of a vector.
#[derive(Clone, Copy, Debug)]
pub struct One<T>(T);

/// The mask of [`One`].
#[derive(Clone, Copy, Debug)]
pub struct OneMask(bool);

impl BitAnd for OneMask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        OneMask(self.0 & o.0)
    }
}

impl BitOr for OneMask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        OneMask(self.0 | o.0)
    }
}

impl Not for OneMask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        OneMask(!self.0)
    }
}

impl Mask for OneMask {
    #[inline(always)]
    fn any(self) -> bool {
        self.0
    }
}

macro_rules! one_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<T: Real> $tr for One<T> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                One(self.0 $op o.0)
            }
        }
    };
}

one_op!(Add, add, +);
one_op!(Sub, sub, -);
one_op!(Mul, mul, *);
one_op!(Div, div, /);

impl<T: Real> Neg for One<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        One(-self.0)
    }
}

/// The id bit patterns of [`Lanes::splat_id`], for `f32` and `f64`.
pub trait IdBits: Real {
    /// `id` as this type's bits.
    fn from_id(id: u32) -> Self;
    /// The id back.
    fn to_id(self) -> u32;
}

impl IdBits for f32 {
    #[inline(always)]
    fn from_id(id: u32) -> f32 {
        f32::from_bits(id)
    }
    #[inline(always)]
    fn to_id(self) -> u32 {
        self.to_bits()
    }
}

impl IdBits for f64 {
    #[inline(always)]
    fn from_id(id: u32) -> f64 {
        f64::from_bits(u64::from(id))
    }
    #[inline(always)]
    fn to_id(self) -> u32 {
        self.to_bits() as u32
    }
}

impl<T: IdBits> Lanes for One<T> {
    type Elem = T;
    type Mask = OneMask;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(x: T) -> Self {
        One(x)
    }
    #[inline(always)]
    fn load(values: &[T]) -> Self {
        One(values[0])
    }
    #[inline(always)]
    fn store(self, out: &mut [T]) {
        out[0] = self.0;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        One(self.0.sqrt())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        One(if self.0 < o.0 { self.0 } else { o.0 })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        One(if self.0 > o.0 { self.0 } else { o.0 })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> OneMask {
        OneMask(self.0 < o.0)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> OneMask {
        OneMask(self.0 > o.0)
    }
    #[inline(always)]
    fn le(self, o: Self) -> OneMask {
        OneMask(self.0 <= o.0)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> OneMask {
        OneMask(self.0 == o.0)
    }
    #[inline(always)]
    fn is_nan(self) -> OneMask {
        OneMask(self.0.is_nan())
    }
    #[inline(always)]
    fn sign_negative(self) -> OneMask {
        OneMask(self.0.is_sign_negative())
    }
    #[inline(always)]
    fn select(mask: OneMask, a: Self, b: Self) -> Self {
        if mask.0 { a } else { b }
    }
    #[inline(always)]
    fn splat_id(id: u32) -> Self {
        One(T::from_id(id))
    }
    #[inline(always)]
    fn store_ids(self, out: &mut [u32]) {
        out[0] = self.0.to_id();
    }
}
