//! The slab method: one slab's `t` interval, the combination of several into `tnear` and
//! `tfar`, the lecture's loop in any dimension, and the robust 3D box test the renderer
//! uses (the stages `slab2d` and `slab3d` show them; `docs/slab2d.md` and
//! `docs/slab3d.md` explain them). The cube of an oriented box, and the caps of a cylinder
//! and a cone, are slabs too (`super::placed`, `super::cylinder`, `super::cone`).
#![allow(non_snake_case)] // D is the lecture's symbol.

use glam::DVec3;
use serde::Serialize;

use crate::precision::{Real, Vector3};
use crate::scene::AxisBox;

/// Axis names for messages and labels.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// The `t` interval in which a ray is inside one slab: `t1 ≤ t2`, or empty (`t1 > t2`)
/// when the ray runs parallel to the slab outside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval<T> {
    /// Entry into the slab (`tmin`), `−∞` when the ray runs inside it.
    pub t1: T,
    /// Exit from the slab (`tmax`), `+∞` when the ray runs inside it.
    pub t2: T,
}

/// One slab by the lecture: divide, swap if `D < 0`, special-case `D = 0`.
pub fn slab_interval_lecture<T: Real>(o: T, D: T, lo: T, hi: T) -> Interval<T> {
    if D == T::ZERO {
        // Parallel to the slab: inside it for all t, or never.
        return if lo <= o && o <= hi {
            Interval {
                t1: -T::INFINITY,
                t2: T::INFINITY,
            }
        } else {
            Interval {
                t1: T::INFINITY,
                t2: -T::INFINITY,
            }
        };
    }
    let t1 = (lo - o) / D;
    let t2 = (hi - o) / D;
    if t1 > t2 {
        Interval { t1: t2, t2: t1 }
    } else {
        Interval { t1, t2 }
    }
}

/// Why a ray hits or misses, in the lecture's terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum SlabVerdict {
    /// The intervals overlap in front of the origin: hit at `tnear`.
    Hit,
    /// The origin is inside the box (`tnear < 0 ≤ tfar`): hit at the exit `tfar`.
    Inside,
    /// `D` along `axis` is zero and the origin is outside that slab.
    ParallelOutside {
        /// The axis (0 = x).
        axis: usize,
    },
    /// `tnear > tfar`: the slab entered last (`near_axis`) is entered after the slab
    /// left first (`far_axis`) is left — the intervals do not overlap.
    Gap {
        /// The axis that gave `tnear`.
        near_axis: usize,
        /// The axis that gave `tfar`.
        far_axis: usize,
    },
    /// `tfar < 0`: the box is behind the origin.
    Behind,
}

impl SlabVerdict {
    /// Does the ray hit?
    pub fn is_hit(self) -> bool {
        matches!(self, SlabVerdict::Hit | SlabVerdict::Inside)
    }

    /// A sentence for diagrams and the trace.
    pub fn describe(self) -> String {
        match self {
            SlabVerdict::Hit => "hit at tnear".to_string(),
            SlabVerdict::Inside => "hit: origin inside, exit at tfar".to_string(),
            SlabVerdict::ParallelOutside { axis } => {
                let a = AXES[axis];
                format!("miss: D{a} = 0 and the origin is outside the {a}-slab")
            }
            SlabVerdict::Gap {
                near_axis,
                far_axis,
            } => {
                format!(
                    "miss: t{}min > t{}max (no overlap)",
                    AXES[near_axis], AXES[far_axis]
                )
            }
            SlabVerdict::Behind => "miss: tfar < 0, the overlap is behind the origin".to_string(),
        }
    }
}

/// The slab test of one ray against one box in `N` dimensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slabs<T, const N: usize> {
    /// The interval of each slab.
    pub intervals: [Interval<T>; N],
    /// `tnear = max` of the entries.
    pub tnear: T,
    /// `tfar = min` of the exits (as computed, before any enlargement).
    pub tfar: T,
    /// The axis whose entry is `tnear` (`None` when every slab is parallel and inside).
    pub near_axis: Option<usize>,
    /// The axis whose exit is `tfar`.
    pub far_axis: Option<usize>,
    /// Hit or why not.
    pub verdict: SlabVerdict,
    /// The hit distance: `tnear`, or `tfar` from inside; `None` on a miss.
    pub t: Option<T>,
}

impl<T: Real, const N: usize> Slabs<T, N> {
    /// Combine per-axis intervals: `tnear = max t1`, `tfar = min t2`, and the verdict.
    /// The hit test compares `tnear` with `tfar · widen_far`: 1 for the lecture form,
    /// `1 + 2γ₃` for the robust form. `parallel_outside` names an axis whose `D` is zero
    /// with the origin outside that slab.
    pub fn combine(
        intervals: [Interval<T>; N],
        parallel_outside: Option<usize>,
        widen_far: T,
    ) -> Self {
        let (mut tnear, mut tfar) = (-T::INFINITY, T::INFINITY);
        let (mut near_axis, mut far_axis) = (None, None);
        for (k, iv) in intervals.iter().enumerate() {
            // Written as "if larger, take it", so a NaN (which the robust form never
            // passes in) could not replace a number.
            if iv.t1 > tnear {
                tnear = iv.t1;
                near_axis = Some(k);
            }
            if iv.t2 < tfar {
                tfar = iv.t2;
                far_axis = Some(k);
            }
        }
        let test_far = tfar * widen_far;
        let verdict = if let Some(axis) = parallel_outside {
            SlabVerdict::ParallelOutside { axis }
        } else if tnear > test_far {
            SlabVerdict::Gap {
                near_axis: near_axis.unwrap_or(0),
                far_axis: far_axis.unwrap_or(0),
            }
        } else if test_far < T::ZERO {
            SlabVerdict::Behind
        } else if tnear < T::ZERO {
            SlabVerdict::Inside
        } else {
            SlabVerdict::Hit
        };
        // `+ 0` turns a −0 (an origin on the surface, leaving) into +0.
        let t = match verdict {
            SlabVerdict::Hit => Some(tnear + T::ZERO),
            SlabVerdict::Inside => Some(tfar + T::ZERO),
            _ => None,
        };
        Slabs {
            intervals,
            tnear,
            tfar,
            near_axis,
            far_axis,
            verdict,
            t,
        }
    }
}

/// The lecture's slab loop in `N` dimensions: [`slab_interval_lecture`] per axis, then
/// `tnear ≤ tfar` and `tfar ≥ 0`, compared exactly as written.
pub fn slabs_lecture<T: Real, const N: usize>(
    o: [T; N],
    D: [T; N],
    lo: [T; N],
    hi: [T; N],
) -> Slabs<T, N> {
    let intervals: [Interval<T>; N] =
        std::array::from_fn(|k| slab_interval_lecture(o[k], D[k], lo[k], hi[k]));
    let parallel_outside = (0..N).find(|&k| D[k] == T::ZERO && !(lo[k] <= o[k] && o[k] <= hi[k]));
    Slabs::combine(intervals, parallel_outside, T::ONE)
}

/// A ray prepared for slab tests: origin and inverse direction `1/D` (±∞ for ±0).
#[derive(Clone, Copy, Debug)]
pub struct SlabRay<T: Real> {
    /// Origin `e`.
    pub o: [T; 3],
    /// `1/D` per axis.
    pub inv: [T; 3],
}

impl<T: Real> SlabRay<T> {
    /// Prepare `e + t·D`.
    #[inline]
    pub fn new(o: T::V3, D: T::V3) -> Self {
        let d = D.to_array();
        SlabRay {
            o: o.to_array(),
            inv: d.map(|x| T::ONE / x),
        }
    }
}

/// One slab, robustly: near and far planes by the sign of `1/D`, NaN (origin on a
/// plane, `D = ±0`) replaced by "no constraint".
#[inline]
pub fn slab_interval_robust<T: Real>(o: T, inv: T, lo: T, hi: T) -> Interval<T> {
    let (near, far) = if inv.is_sign_negative() {
        (hi, lo)
    } else {
        (lo, hi)
    };
    let t1 = (near - o) * inv;
    let t2 = (far - o) * inv;
    Interval {
        t1: if t1.is_nan() { -T::INFINITY } else { t1 },
        t2: if t2.is_nan() { T::INFINITY } else { t2 },
    }
}

/// The robust slab test (`docs/slab3d.md`) — the box intersection of the project (the stage,
/// the `--pixel` trace and the renderer call it).
#[inline]
pub fn box_robust<T: Real>(ray: &SlabRay<T>, min: [T; 3], max: [T; 3]) -> Slabs<T, 3> {
    let intervals: [Interval<T>; 3] =
        std::array::from_fn(|k| slab_interval_robust(ray.o[k], ray.inv[k], min[k], max[k]));
    // With 1/D = ±∞ the parallel-outside case needs no branch: its interval is empty
    // (both ends +∞, or both −∞). It is named only for the verdict.
    let parallel_outside = (0..3)
        .find(|&k| ray.inv[k].abs() == T::INFINITY && !(min[k] <= ray.o[k] && ray.o[k] <= max[k]));
    Slabs::combine(intervals, parallel_outside, T::ONE + T::TWO * T::gamma_n(3))
}

/// The lecture form in 3D, for comparison.
#[inline]
pub fn box_lecture<T: Real>(o: T::V3, D: T::V3, min: [T; 3], max: [T; 3]) -> Slabs<T, 3> {
    slabs_lecture(o.to_array(), D.to_array(), min, max)
}

/// The face a slab result hit: `0..6` = −X, +X, −Y, +Y, −Z, +Z — the face that gave
/// `tnear`, or for an origin inside the box the face of the exit `tfar`. `None` on a
/// miss (or if no slab constrained the ray, which a non-zero `D` rules out).
pub fn hit_face<T: Real>(s: &Slabs<T, 3>, D: [T; 3]) -> Option<usize> {
    let (axis, entering) = match s.verdict {
        SlabVerdict::Hit => (s.near_axis?, true),
        SlabVerdict::Inside => (s.far_axis?, false),
        _ => return None,
    };
    // Entering through the min plane means moving towards +axis; leaving through the
    // max plane likewise. −0 counts as negative, as in the interval.
    let positive = !D[axis].is_sign_negative();
    let max_plane = positive != entering;
    Some(2 * axis + usize::from(max_plane))
}

/// The outward unit normal of face `0..6`.
pub fn face_normal(face: usize) -> DVec3 {
    let mut n = DVec3::ZERO;
    n[face / 2] = if face.is_multiple_of(2) { -1.0 } else { 1.0 };
    n
}

/// Face names in `face` order.
pub const FACE_NAMES: [&str; 6] = ["−X", "+X", "−Y", "+Y", "−Z", "+Z"];

/// A scene box at precision `T`.
#[derive(Clone, Copy, Debug)]
pub struct BoxAt<T: Real> {
    /// `(x1, y1, z1)`.
    pub min: [T; 3],
    /// `(x2, y2, z2)`.
    pub max: [T; 3],
}

impl<T: Real> BoxAt<T> {
    /// Round a scene box to precision `T`.
    pub fn new(b: &AxisBox) -> Self {
        BoxAt {
            min: b.min.to_array().map(T::from_f64),
            max: b.max.to_array().map(T::from_f64),
        }
    }

    /// The same box in the reference precision, widened exactly.
    pub fn widen(&self) -> BoxAt<T::Reference> {
        BoxAt {
            min: self.min.map(T::to_reference),
            max: self.max.map(T::to_reference),
        }
    }
}

/// The box forms the tracer keeps side by side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxForm {
    /// [`box_lecture`]: divide, swap, special-case `D = 0`, compare as written.
    Lecture,
    /// [`box_robust`]: `1/D` with IEEE infinities, no NaN, `tfar·(1 + 2γ₃)`.
    Robust,
}

impl BoxForm {
    /// Both forms.
    pub const ALL: [BoxForm; 2] = [BoxForm::Lecture, BoxForm::Robust];

    /// `"lecture"` or `"robust"`.
    pub fn name(self) -> &'static str {
        match self {
            BoxForm::Lecture => "lecture",
            BoxForm::Robust => "robust",
        }
    }

    /// The slab test of this form along `e + t·D`.
    pub fn test<T: Real>(self, e: T::V3, D: T::V3, b: &BoxAt<T>) -> Slabs<T, 3> {
        match self {
            BoxForm::Lecture => box_lecture(e, D, b.min, b.max),
            BoxForm::Robust => box_robust(&SlabRay::new(e, D), b.min, b.max),
        }
    }
}
