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
