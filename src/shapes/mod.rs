//! Shape math that several stages and the renderer share: the ray into an object's own
//! space ([`transform`]) and the quadrics beyond the lecture's sphere ([`cylinder`],
//! [`cone`]).
//!
//! Each shape keeps the lecture's form (the quadratic and its discriminant as a student
//! writes it) beside a robust form (the one the renderer uses), in the same file. The
//! robust forms reuse the lecture's own intersections wherever the geometry is the same:
//! a cylinder's side is the sphere's quadratic in the `xz`-plane, its caps are one slab.

pub mod cone;
pub mod cylinder;
pub mod placed;
pub mod slab;
pub mod sphere;
pub mod transform;

/// A surface of a cylinder or cone, for its normal and for Inventor's `parts` field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// The curved side.
    Side,
    /// The cap at `y = +1` (a cylinder's).
    Top,
    /// The cap at `y = −1`.
    Bottom,
}

impl Part {
    /// Inventor's name of the part: `SIDES`, `TOP`, `BOTTOM`.
    pub fn inventor_name(self) -> &'static str {
        match self {
            Part::Side => "SIDES",
            Part::Top => "TOP",
            Part::Bottom => "BOTTOM",
        }
    }
}

/// Which parts of a cylinder or cone are drawn (Inventor's `parts`, default `ALL`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parts {
    /// The side.
    pub side: bool,
    /// The top cap (a cone has none).
    pub top: bool,
    /// The bottom cap.
    pub bottom: bool,
}

impl Parts {
    /// Every part.
    pub const ALL: Parts = Parts {
        side: true,
        top: true,
        bottom: true,
    };

    /// Whether `part` is drawn.
    #[inline]
    pub fn has(self, part: Part) -> bool {
        match part {
            Part::Side => self.side,
            Part::Top => self.top,
            Part::Bottom => self.bottom,
        }
    }
}

/// One end of the line's interval in a solid: its `t` and the surface it is on.
pub type End<T> = (T, Part);

/// The line inside a convex solid of revolution, the lecture's slab idea applied to it:
/// inside the side for `t ∈ [t0, t1]` and between the caps for `caps`, so inside the solid
/// from the later entry to the earlier exit, each on the surface that set it (`caps`'
/// entry on `near_cap`, its exit on `far_cap`; an end from the side on the side).
pub fn solid_interval<T: crate::precision::Real>(
    [t0, t1]: [T; 2],
    caps: slab::Interval<T>,
    (near_cap, far_cap): (Part, Part),
) -> (End<T>, End<T>) {
    let tnear = if caps.t1 > t0 {
        (caps.t1, near_cap)
    } else {
        (t0, Part::Side)
    };
    let tfar = if caps.t2 < t1 {
        (caps.t2, far_cap)
    } else {
        (t1, Part::Side)
    };
    (tnear, tfar)
}

/// Whether `[tnear, tfar]` is a crossing in front of the eye: `tnear ≤ tfar·(1 + 2γ₃)` and
/// `tfar·(1 + 2γ₃) ≥ 0`, `tfar` widened as the robust box test widens it (a cap's `t`
/// carries a slab's rounding; the side's its own graze band, which decided it already).
pub fn crosses<T: crate::precision::Real>(tnear: T, tfar: T) -> bool {
    let test_far = tfar * (T::ONE + T::TWO * T::gamma_n(3));
    tnear <= test_far && test_far >= T::ZERO
}

/// The hit of a crossing for the drawn `parts`: every crossing of a convex solid's
/// surface is at `tnear` or `tfar`, so the first of the two beyond `t_min` whose part is
/// drawn (an open tube seen from above shows its inside wall).
pub fn first_drawn<T: crate::precision::Real>(
    (tnear, tfar): (End<T>, End<T>),
    parts: Parts,
    t_min: T,
) -> Option<End<T>> {
    if tnear.0 > t_min && parts.has(tnear.1) {
        Some(tnear)
    } else if tfar.0 > t_min && parts.has(tfar.1) {
        Some(tfar)
    } else {
        None
    }
}
