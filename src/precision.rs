//! The number types the lecture math is generic over.
//!
//! Every formula whose accuracy is part of the lesson (the pixel-to-ray mapping, the
//! sphere quadratic, the slab intervals, the render loop) is written once, generic over
//! [`Real`], and instantiated at `f32` or `f64` (`--precision`). Each precision names a
//! [`Real::Reference`] one step more precise — `f64` for `f32`, double-double
//! ([`Dd`]: `twofloat`'s, about 106 significant bits, with IEEE infinities) for `f64` —
//! in which the same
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
    /// `self·a + b` with one rounding (a fused multiply-add; for double-double, its own
    /// product and sum, exact to its precision).
    fn mul_add(self, a: Self, b: Self) -> Self;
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

/// `--precision`: a precision, or `auto` to choose one from the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PrecisionChoice {
    /// `f32` where the scene's geometry allows it, else `f64`: the bound of
    /// [`Precision::choose`].
    #[value(
        help = "f32 unless an a-priori bound on the scene's f32 depth error exceeds 1/16 of the pixel pitch, else f64"
    )]
    Auto,
    /// Always `f32`.
    F32,
    /// Always `f64`.
    F64,
}

/// What `--precision auto` decided, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Chosen {
    /// The precision of the run.
    pub precision: Precision,
    /// `"auto"`, or the precision asked for.
    pub asked: PrecisionChoice,
    /// The a-priori bound on the relative error of a hit distance in `f32` (see
    /// [`Precision::choose`]).
    pub f32_bound: f64,
    /// The angular pixel pitch `(H/Y)/d` in radians.
    pub pixel_pitch: f64,
    /// The object that sets the bound (its id), if any.
    pub worst_object: Option<usize>,
    /// One sentence.
    pub reason: String,
}

/// `K` of [`Precision::choose`]'s bound, a multiple of the unit roundoff per unit of
/// magnitude. Measured by `tracer report` (its `bound_ratio`, 100 000 cases per family;
/// docs/accuracy.md): the `f32` relative `t` error of the stable sphere form and the
/// robust slab test, divided by `ε·(|e| + |c| + |c − e| + R)/d`, has a 99th percentile of
/// at most 1.8 in every family, so 8 leaves a factor of 4 there. The largest single
/// ratios are 31 (the log-uniform sweep) and 7.4 (far spheres), rays within 0.1 % of
/// grazing, where the near root's error grows as `1/√h`; there a hit is off by up to 4×
/// the bound (a quarter pixel footprint at the 1/16 threshold). Eyes within `f32`'s
/// rounding of a sphere's surface can take the wrong root (ratio ~4e6), but then the
/// bound itself exceeds 1 and `f64` is chosen. Over the shipped scenes' rendered pixels
/// the worst ratio is 2.7 (`scenes/default.toml`, `scenes/far_sphere.toml`).
pub const AUTO_K: f64 = 8.0;

/// `f32` is enough when the bound on the relative depth error is below this fraction of
/// the pixel pitch: a depth error of `ρ·t|D|` then moves a hit point by less than a
/// sixteenth of a pixel's footprint at that distance.
pub const AUTO_FRACTION_OF_PITCH: f64 = 1.0 / 16.0;

/// `ε·(|e| + |c| + |c − e| + R)/d` for an object of centre `c` and size `R` whose
/// surface is `d` from the eye `e` (`ε = 2⁻²⁴`): the scale of the relative error of a hit
/// distance in `f32`, which [`Precision::choose`] multiplies by [`AUTO_K`]. `d` is kept
/// above `10⁻⁶ R`, so an eye on the surface gives a large finite bound, not infinity.
pub fn f32_error_scale(e: DVec3, centre: DVec3, size: f64, d: f64) -> f64 {
    let d = d.max(size * 1e-6).max(f64::MIN_POSITIVE);
    f32::UNIT_ROUNDOFF * (e.length() + centre.length() + (centre - e).length() + size) / d
}

/// [`f32_error_scale`] of a sphere seen from `e`: `d = | |c − e| − R |`.
pub fn sphere_error_scale(e: DVec3, center: DVec3, radius: f64) -> f64 {
    f32_error_scale(e, center, radius, ((center - e).length() - radius).abs())
}

/// [`f32_error_scale`] of a box seen from `e`: its centre, its half-diagonal, and `d` the
/// distance from the eye to the box (inside it, to the nearest face).
pub fn box_error_scale(e: DVec3, min: DVec3, max: DVec3) -> f64 {
    let centre = (min + max) * 0.5;
    let half = ((max - min) * 0.5).length();
    let outside = (min - e).max(e - max).max(DVec3::ZERO).length();
    let inside = (e - min).min(max - e).min_element();
    f32_error_scale(
        e,
        centre,
        half,
        if outside > 0.0 { outside } else { inside },
    )
}

impl Precision {
    /// The precision a scene needs, from an a-priori bound on the error its geometry
    /// produces in `f32`, against the pixel footprint.
    ///
    /// For every object with centre `c` and size `R` (a sphere's radius, a box's
    /// half-diagonal) seen from the eye `e` at distance `d` from its surface, the relative
    /// error of a hit distance in `f32` is bounded by `K·ε·(|e| + |c| + |c − e| + R)/d`
    /// (`ε = 2⁻²⁴`, [`AUTO_K`]): rounding the inputs to `f32` moves `e` and `c` by
    /// `ε|e|` and `ε|c|` (the *far eye* and far-scene term), the stable and robust forms'
    /// own errors scale with `|c − e| + R`, and all of it is relative to the distance `d`
    /// the ray travels (for a huge sphere just below the eye, `R/height`). A relative
    /// depth error `ρ` displaces the hit point by `ρ` times its distance; compared with
    /// the pixel footprint at that distance, `ψ` times it (`ψ = (H/Y)/d`, the angular
    /// pitch), `f32` is chosen when `ρ < ψ/16` for every object.
    #[allow(non_snake_case)] // H is the lecture's symbol.
    pub fn choose(scene: &crate::scene::Scene) -> Chosen {
        let c = &scene.camera;
        let H = 2.0 * c.distance * (c.fov_y.to_radians() / 2.0).tan();
        let pitch = H / f64::from(c.resolution[1]) / c.distance;
        let e = c.eye;
        let spheres = scene
            .spheres
            .iter()
            .map(|s| AUTO_K * sphere_error_scale(e, s.center, s.radius));
        let boxes = scene
            .boxes
            .iter()
            .map(|b| AUTO_K * box_error_scale(e, b.min, b.max));
        // A placed object as its world bound (the box, so `d` is at most the distance to
        // its surface), its error scaled by the condition number of its transform, which
        // magnifies every rounding of the ray in object space (`shapes::transform`).
        let placed = scene.placed.iter().map(|o| {
            let h = crate::shapes::transform::half_extents(&o.matrix, o.shape.bound());
            let c = o.matrix.w_axis.truncate();
            let kappa = crate::shapes::transform::condition(glam::DMat3::from_mat4(o.matrix));
            AUTO_K * kappa * box_error_scale(e, c - h, c + h)
        });
        let (worst, bound) = spheres.chain(boxes).chain(placed).enumerate().fold(
            (None, 0.0f64),
            |(w, b), (k, x)| if x > b { (Some(k), x) } else { (w, b) },
        );
        let limit = pitch * AUTO_FRACTION_OF_PITCH;
        let precision = if bound < limit {
            Precision::F32
        } else {
            Precision::F64
        };
        let reason = match (precision, worst) {
            (_, None) => "no objects: f32 is exact enough".to_string(),
            (Precision::F32, Some(k)) => format!(
                "f32: its depth error bound {bound:.1e} (object {k}) is below 1/16 of the pixel pitch {pitch:.1e} rad"
            ),
            (Precision::F64, Some(k)) => format!(
                "f64: in f32 the depth error bound {bound:.1e} (object {k}) exceeds 1/16 of the pixel pitch {pitch:.1e} rad"
            ),
        };
        Chosen {
            precision,
            asked: PrecisionChoice::Auto,
            f32_bound: bound,
            pixel_pitch: pitch,
            worst_object: worst,
            reason,
        }
    }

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
            fn mul_add(self, a: Self, b: Self) -> Self {
                <$t>::mul_add(self, a, b)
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
impl_real_ieee!(f64, DVec3, Dd, "f64", 53, Dd::from);

/// A double-double number: [`twofloat::TwoFloat`] (about 106 significant bits) with the
/// IEEE behaviour of `f64` at the infinities, which `twofloat` does not have — it orders
/// every non-finite value above every number (`3 > −∞` is false) and turns `∞·2` into
/// NaN, which the slab tests (`1/D = ±∞`, `tnear = −∞`) need. Finite operands and results
/// are double-double; where an operand or the result is not finite, the operation is the
/// `f64` one on the leading parts, exactly as IEEE `f64` would give it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dd(pub TwoFloat);

impl Dd {
    /// The leading `f64` part.
    pub fn hi(self) -> f64 {
        self.0.hi()
    }
    /// The trailing `f64` part (0 for infinities).
    pub fn lo(self) -> f64 {
        self.0.lo()
    }
}

impl PartialOrd for Dd {
    fn partial_cmp(&self, other: &Dd) -> Option<std::cmp::Ordering> {
        if self.hi().is_finite() && other.hi().is_finite() {
            self.0.partial_cmp(&other.0)
        } else {
            self.hi().partial_cmp(&other.hi())
        }
    }
}

impl fmt::Display for Dd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.hi().is_finite() {
            fmt::Display::fmt(&self.0, f)
        } else {
            fmt::Display::fmt(&self.hi(), f)
        }
    }
}

macro_rules! dd_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Dd {
            type Output = Dd;
            #[inline]
            fn $f(self, o: Dd) -> Dd {
                if self.hi().is_finite() && o.hi().is_finite() {
                    let r = self.0 $op o.0;
                    if r.hi().is_finite() {
                        return Dd(r);
                    }
                }
                Dd(TwoFloat::from_f64(self.hi() $op o.hi()))
            }
        }
    };
}

dd_op!(Add, add, +);
dd_op!(Sub, sub, -);
dd_op!(Mul, mul, *);

impl Div for Dd {
    type Output = Dd;
    /// Long division, as the QD library does it (Hida, Li and Bailey, 2001): three `f64`
    /// digits of the quotient, each remainder `a − q·b` computed to double-double accuracy
    /// by twofloat's FMA products. Not twofloat's own `TwoFloat / TwoFloat`: version 0.8.4
    /// takes Joldes, Muller and Popescu's Algorithm 18 without the FMA its first step
    /// needs (`1 − b_h·t_h`, which then rounds to 0), so its quotient is only as accurate
    /// as an `f64` division (`1/3` came out with a low word of 0); the test
    /// `double_double_division_is_accurate_to_its_precision` measures both.
    #[inline]
    fn div(self, o: Dd) -> Dd {
        if self.hi().is_finite() && o.hi().is_finite() && o.hi() != 0.0 {
            let q1 = self.hi() / o.hi();
            let r = self.0 - o.0 * q1;
            let q2 = r.hi() / o.hi();
            let r = r - o.0 * q2;
            let q3 = r.hi() / o.hi();
            let q = TwoFloat::new_add(q1, q2) + q3;
            if q.hi().is_finite() {
                return Dd(q);
            }
        }
        Dd(TwoFloat::from_f64(self.hi() / o.hi()))
    }
}

impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd(-self.0)
    }
}

impl From<f64> for Dd {
    fn from(x: f64) -> Dd {
        Dd(TwoFloat::from_f64(x))
    }
}

impl Real for Dd {
    type V3 = DdVec3;
    type Reference = Dd;
    const NAME: &'static str = "dd";
    // Double-double arithmetic is accurate to about 2^-104 relative per operation
    // (Joldes, Muller, Popescu 2017 bound the basic operations by small multiples of
    // 2^-106); 2^-104 is a safe single figure.
    const UNIT_ROUNDOFF: f64 = 1.0 / (1u128 << 104) as f64;
    const ZERO: Self = Dd(TwoFloat::from_f64(0.0));
    const ONE: Self = Dd(TwoFloat::from_f64(1.0));
    const TWO: Self = Dd(TwoFloat::from_f64(2.0));
    const HALF: Self = Dd(TwoFloat::from_f64(0.5));
    const INFINITY: Self = Dd(TwoFloat::from_f64(f64::INFINITY));

    fn from_f64(x: f64) -> Self {
        Dd(TwoFloat::from_f64(x))
    }
    fn to_f64(self) -> f64 {
        if self.hi().is_finite() {
            self.hi() + self.lo()
        } else {
            self.hi()
        }
    }
    fn to_reference(self) -> Self {
        self
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    fn sqrt(self) -> Self {
        if self.hi().is_finite() && self.hi() > 0.0 {
            Dd(self.0.sqrt())
        } else {
            Dd(TwoFloat::from_f64(self.hi().sqrt()))
        }
    }
    fn abs(self) -> Self {
        if self.is_sign_negative() { -self } else { self }
    }
    fn is_finite(self) -> bool {
        self.hi().is_finite()
    }
    fn is_nan(self) -> bool {
        self.hi().is_nan()
    }
    fn is_sign_negative(self) -> bool {
        self.hi().is_sign_negative()
    }
    fn serialize_number<S: serde::Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.to_f64())
    }
}

/// A 3-vector of double-double numbers: the reference precision of `f64` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DdVec3 {
    /// x component.
    pub x: Dd,
    /// y component.
    pub y: Dd,
    /// z component.
    pub z: Dd,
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

impl Mul<Dd> for DdVec3 {
    type Output = Self;
    fn mul(self, k: Dd) -> Self {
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

impl Vector3<Dd> for DdVec3 {
    fn new(x: Dd, y: Dd, z: Dd) -> Self {
        DdVec3 { x, y, z }
    }
    fn axis(self, i: usize) -> Dd {
        [self.x, self.y, self.z][i]
    }
    fn dot(self, o: Self) -> Dd {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    fn cross(self, o: Self) -> Self {
        DdVec3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    fn to_array(self) -> [Dd; 3] {
        [self.x, self.y, self.z]
    }
    fn from_dvec3(v: DVec3) -> Self {
        DdVec3 {
            x: Dd::from(v.x),
            y: Dd::from(v.y),
            z: Dd::from(v.z),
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
        let tiny = Dd::from_f64(2f64.powi(-70));
        let sum = Dd::ONE + tiny;
        assert_eq!(sum.hi(), 1.0);
        assert_eq!(sum.lo(), 2f64.powi(-70));
        let v = DdVec3::new(sum, Dd::ZERO, Dd::ZERO);
        assert_eq!(
            (v - DdVec3::new(Dd::ONE, Dd::ZERO, Dd::ZERO)).x.to_f64(),
            2f64.powi(-70)
        );
    }

    #[test]
    fn double_double_orders_and_computes_infinities_as_f64_does() {
        let (inf, three) = (Dd::INFINITY, Dd::from_f64(3.0));
        assert!(three > -inf && three < inf && -inf < inf);
        assert_eq!((inf * Dd::TWO).to_f64(), f64::INFINITY);
        assert_eq!((-inf * Dd::TWO).to_f64(), f64::NEG_INFINITY);
        assert!((Dd::ZERO * inf).is_nan());
        assert_eq!((Dd::ONE / Dd::ZERO).to_f64(), f64::INFINITY);
        assert_eq!((Dd::ONE / -Dd::ZERO).to_f64(), f64::NEG_INFINITY);
        assert!((-Dd::ZERO).is_sign_negative());
        assert_eq!((inf - three).to_f64(), f64::INFINITY);
    }

    #[test]
    fn double_double_division_is_accurate_to_its_precision() {
        // The residual a − q·b of a quotient q, in double-double (its products exact by
        // FMA): within 2⁻¹⁰⁰|a| for ours, over numbers of every size and with low words.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..10_000 {
            let a = Dd::from_f64((next() - 0.5) * 10f64.powf(next() * 40.0 - 20.0))
                + Dd::from_f64(next() * 1e-20);
            let b = Dd::from_f64((next() + 0.01) * 10f64.powf(next() * 40.0 - 20.0))
                + Dd::from_f64(next() * 1e-25);
            let q = a / b;
            let r = (a - q * b).to_f64().abs();
            assert!(
                r <= 2f64.powi(-100) * a.to_f64().abs(),
                "{a:?} / {b:?}: {r:e}"
            );
        }
        // twofloat's own TwoFloat / TwoFloat is an f64 quotient: 1/3 with no low word.
        let third = Dd::ONE / Dd::from_f64(3.0);
        assert!(third.lo() != 0.0);
        let theirs = TwoFloat::from_f64(1.0) / TwoFloat::from_f64(3.0);
        let r_theirs = (Dd::ONE - Dd(theirs) * Dd::from_f64(3.0)).to_f64().abs();
        let r_ours = (Dd::ONE - third * Dd::from_f64(3.0)).to_f64().abs();
        assert!(
            r_theirs > 1e-17 && r_ours < 1e-31,
            "{r_theirs:e} {r_ours:e}"
        );
    }

    #[test]
    fn gamma_n_is_the_standard_bound() {
        let g3 = f32::gamma_n(3);
        let expected = 3.0 * 2f64.powi(-24) / (1.0 - 3.0 * 2f64.powi(-24));
        assert_eq!(g3, expected as f32);
    }
}
