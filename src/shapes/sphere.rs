//! The ray and the sphere: the lecture's quadratic and its discriminant cases, beside the
//! numerically stable form the renderer uses, and the forms between them that `tracer
//! report` measures (the stage `sphere` shows them, `docs/sphere.md` explains them).
//!
//! Put the ray `p(t) = e + t·D` into the sphere `|p − c|² = R²`:
//!
//! ```text
//! (D·D)·t² + 2·D·(e−c)·t + (e−c)·(e−c) − R² = 0      i.e.  a·t² + b·t + c' = 0
//! disc = b² − 4·a·c'       disc < 0: miss    disc = 0: graze    disc > 0: two roots
//! t = (−b ± √disc) / 2a
//! ```
//!
//! [`sphere_lecture`] computes exactly that. [`sphere_stable`] computes the same
//! quantities the way pbrt-v4 does, because the lecture form fails in floating point on
//! far, tiny and huge spheres. [`sphere_hit`] is the one sphere intersection of the
//! project: the stage, the `--pixel` trace and the renderer all call it (an ellipsoid's
//! too, in its own space, `super::placed`).
#![allow(non_snake_case)] // D, R are the lecture's symbols.

use serde::Serialize;

use crate::precision::{Real, Vector3, widen};
use crate::scene::Sphere;

/// `t_min` for primary rays: 0.
///
/// A primary ray starts at the eye, and the eye is not on a surface, so there is no
/// self-intersection to step over: every root with `t > 0` lies in front of the eye and is
/// a real hit, every root `t ≤ 0` lies behind it (or at it). A ray leaving a surface (a
/// shadow or reflection ray, which the lecture does not have) would need a `t_min`
/// derived from the error bound of its origin; a fixed `0.001` would be wrong for both.
pub const T_MIN_PRIMARY: f64 = 0.0;

/// The lecture's discriminant cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SphereCase {
    /// `disc < 0` (beyond its rounding bound): the line misses the sphere.
    Miss,
    /// `disc > 0` (beyond its rounding bound): the line enters and leaves.
    Two,
    /// `|disc|` within its rounding bound of zero: as far as the arithmetic can tell, the
    /// line touches the sphere. The sign of the computed `disc` decides hit (roots from
    /// `√disc`, a single `−b/2a` when it is 0) or miss.
    Graze,
}

impl std::fmt::Display for SphereCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SphereCase::Miss => "miss",
            SphereCase::Two => "two",
            SphereCase::Graze => "graze",
        })
    }
}

/// Everything one ray–sphere solve computed, in the lecture's symbols.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereSolve<T: Real> {
    /// `a = D·D`.
    pub a: T,
    /// `b = 2·D·(e−c)`.
    pub b: T,
    /// `c' = (e−c)·(e−c) − R²` (negative when the eye is inside).
    pub c: T,
    /// The discriminant `b² − 4ac'` as this form computes it.
    pub disc: T,
    /// The rounding bound of `disc`: `|disc|` at or below it is [`SphereCase::Graze`].
    pub disc_bound: T,
    /// Which case the discriminant gives.
    pub case: SphereCase,
    /// Both roots `t0 ≤ t1` (equal for a graze), `None` for a miss.
    pub roots: Option<[T; 2]>,
    /// The root kept: the smallest `t > t_min`, `None` when there is none.
    pub t: Option<T>,
}

impl<T: Real> SphereSolve<T> {
    /// The eye is inside the sphere (`c' < 0`): the kept root, if any, is the exit.
    pub fn eye_inside(&self) -> bool {
        self.c < T::ZERO
    }
}

/// Pick the smallest root above `t_min` (the exit root when the eye is inside; none when
/// both are behind the eye).
fn nearest_root<T: Real>(roots: Option<[T; 2]>, t_min: T) -> Option<T> {
    let [t0, t1] = roots?;
    if t0 > t_min {
        Some(t0)
    } else if t1 > t_min {
        Some(t1)
    } else {
        None
    }
}

/// The case of a discriminant (or of `h = disc/4a`) given its rounding bound.
fn classify<T: Real>(value: T, bound: T) -> SphereCase {
    if value > bound {
        SphereCase::Two
    } else if value < -bound {
        SphereCase::Miss
    } else {
        SphereCase::Graze
    }
}

/// The lecture form: `a, b, c'` from the ray, `disc = b² − 4ac'`, roots
/// `(−b ± √disc)/2a`.
///
/// Rounding bound of `disc` (first order, γₙ = nε/(1−nε)): `a` is within `γ₃·a`, `b`
/// within `γ₅·2|D||f|` (the rounding of `f = e − c` included), `c'` within
/// `γ₆(|f|² + R²)`; propagating through `b²`, `4ac'` and their difference gives
/// `|δdisc| ≤ γ₁₂·(b² + 4a(|f|² + R²))`. When the eye is far from the sphere this bound
/// is far larger than the `4aR²` a hit can produce: the lecture form cannot tell hit from
/// miss there, and says so by calling most of the neighbourhood a graze.
pub fn sphere_lecture<T: Real>(
    e: T::V3,
    D: T::V3,
    center: T::V3,
    R: T,
    t_min: T,
) -> SphereSolve<T> {
    let f = e - center;
    let a = D.dot(D);
    let b = T::TWO * D.dot(f);
    let ff = f.dot(f);
    let c = ff - R * R;
    let four = T::TWO * T::TWO;
    let disc = b * b - four * a * c;
    let disc_bound = T::gamma_n(12) * (b * b + four * a * (ff + R * R));
    let case = classify(disc, disc_bound);
    let roots = lecture_roots(case, disc, a, b);
    SphereSolve {
        a,
        b,
        c,
        disc,
        disc_bound,
        case,
        roots,
        t: nearest_root(roots, t_min),
    }
}

/// The lecture's roots `(−b ± √disc)/2a`, or none on a miss. In the graze band the sign
/// of the computed `disc` decides (see [`sphere_stable`]).
fn lecture_roots<T: Real>(case: SphereCase, disc: T, a: T, b: T) -> Option<[T; 2]> {
    if case == SphereCase::Miss || disc < T::ZERO {
        None
    } else {
        let root = disc.sqrt();
        let two_a = T::TWO * a;
        Some([(-b - root) / two_a, (-b + root) / two_a])
    }
}

/// The stable form (pbrt-v4, *Ray Tracing Gems* ch. 7).
///
/// *Discriminant from the closest approach.* `b² − 4ac'` subtracts two numbers of size
/// `4a|f|²` to find one of size `4aR²`; far from the sphere everything that matters is
/// rounded away. Instead take `l = f − (f·D̂)D̂`, the vector from the centre to the point
/// of the line nearest to it (`f = e − c`). Then `disc = 4a(R² − |l|²)`, evaluated as
/// `4a(R − |l|)(R + |l|)`: only quantities of the size of the sphere are subtracted.
///
/// *Roots without cancellation.* `(−b ± √disc)/2a` subtracts nearly equal numbers for
/// the root nearer zero when `b² ≫ 4ac'` (a small or distant sphere). With
/// `q = −½(b + sign(b)·√disc)` — a sum of two numbers of the same sign — the roots are
/// `c'/q` and `q/a` (Vieta: their product is `c'/a`).
///
/// *Graze band.* `h = (R − |l|)(R + |l|)` is within `δh = γ₁₆·(R + |l|)·(|f| + R + |l|)`
/// of its exact value. `l` carries an absolute error of at most about `14ε|f|`: `ε|f|`
/// from rounding `f = e − c`, `7ε|f|` from the length of `D̂` (off by up to `3.5ε`, and
/// it enters `(f·D̂)D̂` twice), `γ₃|f|` from the dot product and `3ε|f|` from the last
/// product and difference; that moves `R − |l|`, hence `h`, by `(R + |l|)·14ε|f|`. The
/// square root and the products add `γ`-multiples of `(R + |l|)²`. `γ₁₆` covers both. A
/// ray with `|h| ≤ δh` is a graze. Measured: the worst of 2·10⁶ random rays (radii
/// 1e-3 … 1e3, distances 0.1 … 1e5) reached 5.5 of the 16; the property test in
/// `tests/sphere.rs` checks the bound on every case it draws. The bound is first order:
/// for a sphere smaller than the error of `l` itself (`R < 14ε|f|`, in `f32` a sphere of
/// radius under 0.008 seen from 10⁴ away) the second-order `(14ε|f|)²` is not covered,
/// and a review measured `|h|` up to 2.6 `δh` off there (300 000 cases, `f32`, `|f|` 1e3 …
/// 1e5, `R/|f|` 1e-9 … 1e-7): the band is too narrow for such spheres. Hits do not depend
/// on it (a root needs the computed `h ≥ 0`), only the case labels and the band counts.
pub fn sphere_stable<T: Real>(e: T::V3, D: T::V3, center: T::V3, R: T, t_min: T) -> SphereSolve<T> {
    sphere_stable_ray(&SphereRay::new(e, D), center, R, t_min)
}

/// A ray prepared for sphere tests: what does not depend on the sphere (`a = D·D` and
/// `D̂`) computed once, so a loop over many spheres does not redo it.
#[derive(Clone, Copy, Debug)]
pub struct SphereRay<T: Real> {
    /// Origin `e`.
    pub e: T::V3,
    /// Direction `D`.
    pub D: T::V3,
    /// `a = D·D`.
    pub a: T,
    /// `D̂ = D / |D|`.
    pub D_hat: T::V3,
}

impl<T: Real> SphereRay<T> {
    /// Prepare `e + t·D`.
    #[inline]
    pub fn new(e: T::V3, D: T::V3) -> Self {
        let a = D.dot(D);
        SphereRay {
            e,
            D,
            a,
            D_hat: D * (T::ONE / a.sqrt()),
        }
    }
}

/// [`sphere_stable`] on a prepared ray (the implementation; the renderer calls this).
#[inline]
pub fn sphere_stable_ray<T: Real>(
    ray: &SphereRay<T>,
    center: T::V3,
    R: T,
    t_min: T,
) -> SphereSolve<T> {
    let SphereRay { e, D, a, D_hat } = *ray;
    // Compute sphere quadratic coefficients.
    let f = e - center;
    let b = T::TWO * D.dot(f);
    let c = f.dot(f) - R * R;

    // Discriminant from the closest-approach vector l.
    let l = f - D_hat * f.dot(D_hat);
    let len_l = l.length();
    let h = (R - len_l) * (R + len_l);
    let h_bound = T::gamma_n(16) * (R + len_l) * (f.length() + R + len_l);
    let four_a = T::TWO * T::TWO * a;
    let disc = four_a * h;
    let disc_bound = four_a * h_bound;

    let case = classify(h, h_bound);
    // Inside the graze band the arithmetic cannot tell touching from missing or crossing;
    // the sign of the computed disc, its best estimate, decides. Counting the whole band
    // as a hit instead would grow every silhouette by up to δh/2R.
    let roots = if case == SphereCase::Miss || disc < T::ZERO {
        None
    } else if disc == T::ZERO {
        // The touching point: the closest approach, t = −(f·D)/a = −b/2a.
        let t = -b / (T::TWO * a);
        Some([t, t])
    } else {
        // q = −½(b + sign(b)·√disc), a sum of two numbers of the same sign;
        // sign(±0) = ±1, so q ≠ 0 here.
        let root = disc.sqrt();
        let q = if b.is_sign_negative() {
            (root - b) * T::HALF
        } else {
            -(b + root) * T::HALF
        };
        let (t0, t1) = (c / q, q / a);
        Some(if t0 <= t1 { [t0, t1] } else { [t1, t0] })
    };
    SphereSolve {
        a,
        b,
        c,
        disc,
        disc_bound,
        case,
        roots,
        t: nearest_root(roots, t_min),
    }
}

/// Hearn and Baker's discriminant with the lecture's roots (*Ray Tracing Gems* ch. 7): the
/// first half of the stable form alone. `disc = 4a(R² − |l|²)` with the closest-approach
/// vector `l = f − (f·D̂)D̂`, evaluated as written (not factored); roots `(−b ± √disc)/2a`.
/// It cures the far-sphere failure of the discriminant, not the cancellation of the near
/// root. Its graze band is the stable form's (the same `l`, one more rounding in `R²`).
pub fn sphere_hearn_baker<T: Real>(
    e: T::V3,
    D: T::V3,
    center: T::V3,
    R: T,
    t_min: T,
) -> SphereSolve<T> {
    let ray = SphereRay::new(e, D);
    let f = e - center;
    let a = ray.a;
    let b = T::TWO * D.dot(f);
    let c = f.dot(f) - R * R;
    let l = f - ray.D_hat * f.dot(ray.D_hat);
    let len_l = l.length();
    let h = R * R - l.dot(l);
    let h_bound = T::gamma_n(16) * (R + len_l) * (f.length() + R + len_l);
    let four_a = T::TWO * T::TWO * a;
    let (disc, disc_bound) = (four_a * h, four_a * h_bound);
    let case = classify(h, h_bound);
    let roots = lecture_roots(case, disc, a, b);
    SphereSolve {
        a,
        b,
        c,
        disc,
        disc_bound,
        case,
        roots,
        t: nearest_root(roots, t_min),
    }
}

/// The lecture's discriminant with Press et al.'s roots (*Numerical Recipes* §5.6, *Ray
/// Tracing Gems* ch. 7): the second half of the stable form alone. `disc = b² − 4ac'` as
/// the lecture computes it (and its band), roots `q = −½(b + sign(b)·√disc)`, `c'/q`,
/// `q/a`, which do not cancel. It cures the near root, not the far-sphere discriminant.
pub fn sphere_press<T: Real>(e: T::V3, D: T::V3, center: T::V3, R: T, t_min: T) -> SphereSolve<T> {
    let lecture = sphere_lecture(e, D, center, R, t_min);
    let SphereSolve { a, b, c, disc, .. } = lecture;
    let roots = lecture.roots.map(|_| {
        if disc == T::ZERO {
            let t = -b / (T::TWO * a);
            [t, t]
        } else {
            let root = disc.sqrt();
            let q = if b.is_sign_negative() {
                (root - b) * T::HALF
            } else {
                -(b + root) * T::HALF
            };
            let (t0, t1) = (c / q, q / a);
            if t0 <= t1 { [t0, t1] } else { [t1, t0] }
        }
    });
    SphereSolve {
        roots,
        t: nearest_root(roots, t_min),
        ..lecture
    }
}

/// The sphere forms the tracer keeps side by side, in the order of the lecture's fixes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SphereForm {
    /// [`sphere_lecture`]: the lecture's discriminant and roots.
    Lecture,
    /// [`sphere_hearn_baker`]: the closest-approach discriminant, the lecture's roots.
    HearnBaker,
    /// [`sphere_press`]: the lecture's discriminant, cancellation-free roots.
    Press,
    /// [`sphere_stable`]: both fixes — the form the renderer uses.
    Stable,
}

impl SphereForm {
    /// Every form, in the order above.
    pub const ALL: [SphereForm; 4] = [
        SphereForm::Lecture,
        SphereForm::HearnBaker,
        SphereForm::Press,
        SphereForm::Stable,
    ];

    /// `"lecture"`, `"hearn_baker"`, `"press"` or `"stable"`.
    pub fn name(self) -> &'static str {
        match self {
            SphereForm::Lecture => "lecture",
            SphereForm::HearnBaker => "hearn_baker",
            SphereForm::Press => "press",
            SphereForm::Stable => "stable",
        }
    }

    /// The form's solver.
    pub fn solver<T: Real>(self) -> SphereSolver<T> {
        match self {
            SphereForm::Lecture => sphere_lecture::<T>,
            SphereForm::HearnBaker => sphere_hearn_baker::<T>,
            SphereForm::Press => sphere_press::<T>,
            SphereForm::Stable => sphere_stable::<T>,
        }
    }
}

/// A sphere solver: [`sphere_lecture`] or [`sphere_stable`], arguments `(e, D, c, R, t_min)`.
pub type SphereSolver<T> =
    fn(<T as Real>::V3, <T as Real>::V3, <T as Real>::V3, T, T) -> SphereSolve<T>;

/// The sphere intersection of the project: the nearest root `t > t_min` of the stable
/// form, or `None`. The renderer calls this.
///
/// It returns exactly `sphere_stable_ray(ray, center, R, t_min).t`, with two shortcuts:
///
/// 1. **Leaving.** A ray from outside the sphere moving away from it — the computed
///    `c' = f·f − R² > 0` and `b = 2D·f > 0`, as the full solve computes them — has no
///    root `t > 0`: with `b > 0` the solve takes `q = −½(b + √disc) < 0` (`√disc ≥ 0`;
///    `+∞` or NaN stay non-positive or NaN), so `t₁ = q/a ≤ 0` and `t₀ = c'/q ≤ 0`
///    (and the touching root `−b/2a < 0`): every sign is exact in IEEE arithmetic, so the
///    full solve finds nothing above any `t_min ≥ 0`. This is a shadow ray leaving the
///    sphere it starts on, the test every such ray makes of its own surface.
/// 2. **Far miss.** For a line passing far from the sphere: when `|l|² > 4R²` and
///    `|l|² > (4γ₁₆)²·|f|²`, then `|l| − R > |l|/2 > 2γ₁₆(|f| + 1.5|l|)`, so
///    `h = (R − |l|)(R + |l|) < −2δh`: the full solve is certain to say "miss" (with a
///    factor 2 to spare for the rounding of these squares).
///
/// Either skips the square roots and divisions of the full solve. `tests/sphere.rs`
/// checks the equality on random rays, rays leaving the sphere from its surface among them.
#[inline]
pub fn sphere_hit<T: Real>(ray: &SphereRay<T>, center: T::V3, R: T, t_min: T) -> Option<T> {
    let f = ray.e - center;
    // The full solve's b and c', by its expressions.
    let (b, c) = (T::TWO * ray.D.dot(f), f.dot(f) - R * R);
    if b > T::ZERO && c > T::ZERO && t_min >= T::ZERO {
        return None;
    }
    let l = f - ray.D_hat * f.dot(ray.D_hat);
    let ll = l.dot(l);
    let g = T::TWO * T::TWO * T::gamma_n(16);
    if ll > T::TWO * T::TWO * R * R && ll > g * g * f.dot(f) {
        return None;
    }
    sphere_stable_ray(ray, center, R, t_min).t
}

/// The outward unit normal at the hit `e + t·D`: `(f + t·D)/|f + t·D|` with
/// `f = e − c`, which, unlike `(e + t·D) − c`, does not cancel when the scene is far
/// from the origin. (Seen from inside it still points outward.)
#[inline]
pub fn sphere_normal<T: Real>(e: T::V3, D: T::V3, center: T::V3, t: T) -> T::V3 {
    let n = (e - center) + D * t;
    let len = n.length();
    // |n| ≈ R ≥ MIN_LENGTH; the fallback (−D̂, as `SphereRay` computes it) only guards
    // against a hit exactly at the centre, which a sphere of radius > 0 cannot produce.
    if len > T::ZERO {
        n * (T::ONE / len)
    } else {
        -SphereRay::<T>::new(e, D).D_hat
    }
}

/// A scene sphere at precision `T`.
#[derive(Clone, Copy, Debug)]
pub struct SphereAt<T: Real> {
    /// Centre `c`.
    pub center: T::V3,
    /// Radius `R`.
    pub radius: T,
}

impl<T: Real> SphereAt<T> {
    /// The same sphere in the reference precision, widened exactly.
    pub fn widen(&self) -> SphereAt<T::Reference> {
        SphereAt {
            center: widen::<T>(self.center),
            radius: self.radius.to_reference(),
        }
    }

    /// Round a scene sphere to precision `T`.
    pub fn new(s: &Sphere) -> Self {
        SphereAt {
            center: T::V3::from_dvec3(s.center),
            radius: T::from_f64(s.radius),
        }
    }
}
