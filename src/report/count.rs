//! Counting the operations of a form: a number type that is `f64` and counts every
//! arithmetic operation and comparison made with it, so `tracer report` can give each
//! form's machine-independent cost (operations per test) beside its speed.
//!
//! The forms are generic over [`Real`], so they run unchanged on [`Counted`]. The counts
//! are those of the source: what the compiler then fuses or hoists is not seen, which is
//! what makes them the same on every machine.

use std::cell::Cell;
use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

use glam::DVec3;
use serde::Serialize;

use crate::precision::{Real, Vector3};

thread_local! {
    static COUNTS: Cell<Ops> = const { Cell::new(Ops::ZERO) };
}

/// Operations counted, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Ops {
    /// Additions and subtractions.
    pub add: f64,
    /// Multiplications.
    pub mul: f64,
    /// Divisions.
    pub div: f64,
    /// Square roots.
    pub sqrt: f64,
    /// Comparisons.
    pub cmp: f64,
}

impl Ops {
    const ZERO: Ops = Ops {
        add: 0.0,
        mul: 0.0,
        div: 0.0,
        sqrt: 0.0,
        cmp: 0.0,
    };

    /// Arithmetic operations: additions, multiplications, divisions and square roots.
    pub fn flops(&self) -> f64 {
        self.add + self.mul + self.div + self.sqrt
    }

    /// Every count divided by `n`.
    pub fn per(self, n: usize) -> Ops {
        let n = n.max(1) as f64;
        Ops {
            add: self.add / n,
            mul: self.mul / n,
            div: self.div / n,
            sqrt: self.sqrt / n,
            cmp: self.cmp / n,
        }
    }
}

/// Count one operation of the kind `field` selects.
fn bump(field: impl Fn(&mut Ops) -> &mut f64) {
    COUNTS.with(|c| {
        let mut ops = c.get();
        *field(&mut ops) += 1.0;
        c.set(ops);
    });
}

/// The operations `work` makes with [`Counted`] numbers on this thread.
pub fn count(work: impl FnOnce()) -> Ops {
    COUNTS.with(|c| c.set(Ops::ZERO));
    work();
    COUNTS.with(|c| c.get())
}

/// An `f64` that counts its operations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Counted(pub f64);

impl PartialOrd for Counted {
    fn partial_cmp(&self, o: &Counted) -> Option<std::cmp::Ordering> {
        bump(|c| &mut c.cmp);
        self.0.partial_cmp(&o.0)
    }
}

impl fmt::Display for Counted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

macro_rules! counted_op {
    ($tr:ident, $f:ident, $op:tt, $kind:ident) => {
        impl $tr for Counted {
            type Output = Counted;
            fn $f(self, o: Counted) -> Counted {
                bump(|c| &mut c.$kind);
                Counted(self.0 $op o.0)
            }
        }
    };
}

counted_op!(Add, add, +, add);
counted_op!(Sub, sub, -, add);
counted_op!(Mul, mul, *, mul);
counted_op!(Div, div, /, div);

impl Neg for Counted {
    type Output = Counted;
    fn neg(self) -> Counted {
        Counted(-self.0)
    }
}

impl Real for Counted {
    type V3 = CountedVec3;
    type Reference = Counted;
    const NAME: &'static str = "counted";
    const UNIT_ROUNDOFF: f64 = f64::UNIT_ROUNDOFF;
    const ZERO: Self = Counted(0.0);
    const ONE: Self = Counted(1.0);
    const TWO: Self = Counted(2.0);
    const HALF: Self = Counted(0.5);
    const INFINITY: Self = Counted(f64::INFINITY);

    fn from_f64(x: f64) -> Self {
        Counted(x)
    }
    fn to_f64(self) -> f64 {
        self.0
    }
    fn to_reference(self) -> Self {
        self
    }
    fn sqrt(self) -> Self {
        bump(|c| &mut c.sqrt);
        Counted(self.0.sqrt())
    }
    /// A fused multiply-add counts as a multiplication and an addition.
    fn mul_add(self, a: Self, b: Self) -> Self {
        bump(|c| &mut c.mul);
        bump(|c| &mut c.add);
        Counted(self.0.mul_add(a.0, b.0))
    }
    fn abs(self) -> Self {
        Counted(self.0.abs())
    }
    fn is_finite(self) -> bool {
        self.0.is_finite()
    }
    fn is_nan(self) -> bool {
        self.0.is_nan()
    }
    fn is_sign_negative(self) -> bool {
        self.0.is_sign_negative()
    }
    fn serialize_number<S: serde::Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.0)
    }
}

/// A 3-vector of [`Counted`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CountedVec3 {
    /// x.
    pub x: Counted,
    /// y.
    pub y: Counted,
    /// z.
    pub z: Counted,
}

impl Add for CountedVec3 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        CountedVec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for CountedVec3 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        CountedVec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<Counted> for CountedVec3 {
    type Output = Self;
    fn mul(self, k: Counted) -> Self {
        CountedVec3::new(self.x * k, self.y * k, self.z * k)
    }
}

impl Neg for CountedVec3 {
    type Output = Self;
    fn neg(self) -> Self {
        CountedVec3::new(-self.x, -self.y, -self.z)
    }
}

impl Vector3<Counted> for CountedVec3 {
    fn new(x: Counted, y: Counted, z: Counted) -> Self {
        CountedVec3 { x, y, z }
    }
    fn axis(self, i: usize) -> Counted {
        [self.x, self.y, self.z][i]
    }
    fn dot(self, o: Self) -> Counted {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    fn cross(self, o: Self) -> Self {
        CountedVec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    fn to_array(self) -> [Counted; 3] {
        [self.x, self.y, self.z]
    }
    fn from_dvec3(v: DVec3) -> Self {
        CountedVec3::new(Counted(v.x), Counted(v.y), Counted(v.z))
    }
    fn to_dvec3(self) -> DVec3 {
        DVec3::new(self.x.0, self.y.0, self.z.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::sphere::sphere_lecture;

    #[test]
    fn a_dot_product_is_three_multiplications_and_two_additions() {
        let a = CountedVec3::from_dvec3(DVec3::new(1.0, 2.0, 3.0));
        let ops = count(|| {
            let _ = a.dot(a);
        });
        assert_eq!((ops.mul, ops.add, ops.div, ops.sqrt), (3.0, 2.0, 0.0, 0.0));
    }

    #[test]
    fn the_lecture_sphere_is_counted_as_written() {
        let v = |x, y, z| CountedVec3::from_dvec3(DVec3::new(x, y, z));
        let ops = count(|| {
            let _ = sphere_lecture(
                v(0.0, 0.0, 5.0),
                v(0.0, 0.0, -1.0),
                v(0.0, 0.0, 0.0),
                Counted(1.0),
                Counted(0.0),
            );
        });
        // A hit: the square root and two root divisions are there; about 30 operations.
        assert_eq!((ops.sqrt, ops.div), (1.0, 2.0));
        assert!(ops.flops() > 20.0 && ops.flops() < 45.0, "{ops:?}");
    }
}
