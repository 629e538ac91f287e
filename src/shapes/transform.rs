//! Objects under an affine transform: the ray is taken into the object's own space, where
//! the object is the unit shape the lecture already intersects.
//!
//! An object placed by `M` (a 4 × 4 affine map, `p = A·p′ + c` with `A` its linear part and
//! `c` its translation) is hit by the world ray `e + t·D` where the object-space ray
//!
//! ```text
//! e′ = M⁻¹e = A⁻¹(e − c),     D′ = A⁻¹D     (D′ not normalised)
//! ```
//!
//! hits the unit shape, at the *same* `t`: `M(e′ + t·D′) = e + t·D`. So the nearest hit
//! over several objects can still be the smallest `t`, whatever each object's transform.
//! The normal is not `A·n′` (that is a tangent's rule, and shears it off the surface):
//! the surface is `F(A⁻¹(p − c)) = 0`, whose gradient is `A⁻ᵀ∇F`, so `N = A⁻ᵀn′`,
//! normalised. It points outward for any invertible `A`, a reflection (`det A < 0`)
//! included, because it is the gradient of the same function that is positive outside.
//!
//! **Two forms.** [`Placement::to_object`] subtracts `c` first and then applies `A⁻¹`:
//! its error is relative to `|e − c|`, the eye's distance from the object. The lecture
//! writes the homogeneous product `M⁻¹·(e, 1)`, [`Placement::to_object_lecture`], which
//! computes `A⁻¹e` and adds `−A⁻¹c`: two large numbers that cancel when the object and the
//! eye are far from the origin, as `(e + t·D) − c` does for the sphere's normal.
//!
//! **Conditioning.** The map into object space multiplies rounding errors by the
//! condition number `κ(A) = ‖A‖∞·‖A⁻¹‖∞`. `e′` carries `γ₃‖A⁻¹‖|e − c|` (three products
//! and two sums a component, after the rounded difference), `D′` likewise; moved back by
//! `A`, a hit point computed from them lies within `κ·γ₃(|e − c| + t|D|)` of the true
//! surface, besides the unit shape's own rounding (a few tens of `ε`, times `‖A‖`). So the
//! relative error of `t` grows like `κε`: [`MAX_CONDITION`] bounds `κ` so that it stays a
//! small fraction of the numbers the run keeps.

#![allow(non_snake_case)] // A, D, M are the lecture's symbols.

use glam::{DMat3, DMat4, DVec3};

use crate::precision::{Real, Vector3};

/// Largest accepted condition number `κ(A) = ‖A‖∞·‖A⁻¹‖∞` of an object's transform: 10⁶.
///
/// Derivation: a transformed hit carries a relative error of about `κ·γ₃` in `t` (module
/// docs). In `f64` (`γ₃ ≈ 3.3·10⁻¹⁶`) `κ = 10⁶` leaves it at `3.3·10⁻¹⁰`, 31 bits of the 53;
/// in `f32` (`γ₃ ≈ 1.8·10⁻⁷`) it is `0.18`, which is why `--precision auto` multiplies
/// each placed object's `f32` error bound by `κ` ([`crate::precision::Precision::choose`])
/// and chooses `f64` where that passes a fraction of the pixel pitch. Beyond
/// `10⁶` not even `f64` keeps half its digits, and the map is as good as singular: a
/// scale of 0 on one axis (`κ = ∞`), or of 10⁻⁶ beside 1. Flat ellipsoids (10⁻³ on one
/// axis, `κ = 10³`) and long thin boxes (1000 : 1) are well inside.
pub const MAX_CONDITION: f64 = 1e6;

/// `κ(A) = ‖A‖∞·‖A⁻¹‖∞` (maximum absolute row sums), `∞` when `A` is singular. Within a
/// factor 3 of the 2-norm condition number in 3D, and cheap.
pub fn condition(A: DMat3) -> f64 {
    let det = A.determinant();
    if det == 0.0 || !det.is_finite() {
        return f64::INFINITY;
    }
    let inv = A.inverse();
    let norm = |m: DMat3| {
        let t = m.transpose(); // rows of m as columns
        [t.x_axis, t.y_axis, t.z_axis]
            .iter()
            .map(|r| r.abs().element_sum())
            .fold(0.0, f64::max)
    };
    let k = norm(A) * norm(inv);
    if k.is_finite() { k } else { f64::INFINITY }
}

/// Why a transform cannot place an object: it flattens space, or nearly.
///
/// `M` is the whole map from the unit shape: the object's own sizes (radius, height,
/// corners) times its transform, so the messages name both.
pub fn check(M: &DMat4) -> Result<f64, String> {
    affine(M)?;
    let A = DMat3::from_mat4(*M);
    let kappa = condition(A);
    if !kappa.is_finite() {
        return Err("its sizes and transform are singular (they flatten the object: a scale or size of 0, or a matrix of rank below 3)".to_string());
    }
    if kappa > MAX_CONDITION {
        return Err(format!(
            "its sizes and transform are nearly singular: condition number {kappa:.3e} is over {MAX_CONDITION:e} (its scales differ by more than a million to one, so not even f64 keeps half its digits in object space)"
        ));
    }
    Ok(kappa)
}

/// Why a matrix is not affine (its last row is not `0 0 0 1`): a projective matrix has no
/// object space of this kind, and the tracer would silently drop its last row.
pub fn affine(M: &DMat4) -> Result<(), String> {
    let row = M.row(3);
    if row != glam::DVec4::new(0.0, 0.0, 0.0, 1.0) {
        return Err(format!(
            "its transform is not affine: the last row must be 0 0 0 1, found {} {} {} {}",
            row.x, row.y, row.z, row.w
        ));
    }
    Ok(())
}

/// An object's placement at precision `T`: the rows of `A⁻¹`, `c`, and `−A⁻¹c` for the
/// lecture's homogeneous form. `A⁻¹` is computed in `f64` from the scene's `M` and rounded
/// once per entry.
#[derive(Clone, Copy, Debug)]
pub struct Placement<T: Real> {
    /// The object's origin `c` in world space (`M`'s translation).
    pub c: T::V3,
    /// Row `i` of `A⁻¹`.
    pub inv: [T::V3; 3],
    /// `−A⁻¹c`, the translation of `M⁻¹` (the lecture form's).
    pub inv_c: T::V3,
    /// Row `i` of `A⁻ᵀ` (column `i` of `A⁻¹`), for normals.
    pub normal: [T::V3; 3],
    /// Row `i` of `A`, for taking points back to world space.
    pub A: [T::V3; 3],
    /// `κ(A)` ([`condition`]), in `f64`: how much the map into object space magnifies
    /// rounding errors.
    pub kappa: f64,
}

impl<T: Real> Placement<T> {
    /// The placement `M`, rounded to `T` (`M` checked by [`check`]).
    pub fn new(M: &DMat4) -> Self {
        let A = DMat3::from_mat4(*M);
        let c = M.w_axis.truncate();
        let inv = A.inverse();
        let rows = |m: DMat3| {
            let t = m.transpose();
            [t.x_axis, t.y_axis, t.z_axis].map(T::V3::from_dvec3)
        };
        let cols = |m: DMat3| [m.x_axis, m.y_axis, m.z_axis].map(T::V3::from_dvec3);
        Placement {
            c: T::V3::from_dvec3(c),
            inv: rows(inv),
            inv_c: T::V3::from_dvec3(-(inv * c)),
            normal: cols(inv),
            A: rows(A),
            kappa: condition(A),
        }
    }

    /// The same placement in the reference precision, widened exactly.
    pub fn widen(&self) -> Placement<T::Reference> {
        let w = crate::precision::widen::<T>;
        Placement {
            c: w(self.c),
            inv: self.inv.map(w),
            inv_c: w(self.inv_c),
            normal: self.normal.map(w),
            A: self.A.map(w),
            kappa: self.kappa,
        }
    }

    /// The ray in object space, robust form: `e′ = A⁻¹(e − c)`, `D′ = A⁻¹D`.
    #[inline]
    pub fn to_object(&self, e: T::V3, D: T::V3) -> (T::V3, T::V3) {
        let f = e - self.c;
        let [r0, r1, r2] = self.inv;
        (
            T::V3::new(r0.dot(f), r1.dot(f), r2.dot(f)),
            T::V3::new(r0.dot(D), r1.dot(D), r2.dot(D)),
        )
    }

    /// The ray in object space as the lecture writes it: `e′ = M⁻¹(e, 1) = A⁻¹e + (−A⁻¹c)`.
    #[inline]
    pub fn to_object_lecture(&self, e: T::V3, D: T::V3) -> (T::V3, T::V3) {
        let [r0, r1, r2] = self.inv;
        (
            T::V3::new(r0.dot(e), r1.dot(e), r2.dot(e)) + self.inv_c,
            T::V3::new(r0.dot(D), r1.dot(D), r2.dot(D)),
        )
    }

    /// The world normal of the object-space normal `n′`: `A⁻ᵀn′`, normalised.
    #[inline]
    pub fn normal_to_world(&self, n: T::V3) -> T::V3 {
        let [r0, r1, r2] = self.normal;
        T::V3::new(r0.dot(n), r1.dot(n), r2.dot(n)).normalize()
    }

    /// The wrong normal, `A·n′` normalised: what transforming the normal like a point's
    /// offset gives (the transform stage draws it beside the right one).
    #[inline]
    pub fn normal_as_tangent(&self, n: T::V3) -> T::V3 {
        let [r0, r1, r2] = self.A;
        T::V3::new(r0.dot(n), r1.dot(n), r2.dot(n)).normalize()
    }
}

/// The world-space axis-aligned bound of a unit shape placed by `M`, as half-extents about
/// `c` = `M`'s translation: for the unit ball, `|row i of A|`; for a shape inside the unit
/// cube, `Σⱼ|A_ij|`; for a shape inside the unit cylinder (`x² + z² ≤ 1`, `|y| ≤ 1`),
/// `√(A_i0² + A_i2²) + |A_i1|`. Each is raised by `2⁻⁴⁸` relative, which covers its own
/// `f64` roundings (a few units of `2⁻⁵³`).
pub fn half_extents(M: &DMat4, bound: UnitBound) -> DVec3 {
    let A = DMat3::from_mat4(*M).transpose(); // columns are now A's rows
    DVec3::from_array(half_extents_of(&[A.x_axis, A.y_axis, A.z_axis], bound))
}

/// [`half_extents`] of the linear part given by its rows.
pub fn half_extents_of(rows: &[DVec3; 3], bound: UnitBound) -> [f64; 3] {
    let up = 1.0 + 2f64.powi(-48);
    let h = |r: DVec3| match bound {
        UnitBound::Ball => r.length(),
        UnitBound::Cube => r.abs().element_sum(),
        UnitBound::Cylinder => (r.x * r.x + r.z * r.z).sqrt() + r.y.abs(),
    };
    rows.map(|r| h(r) * up)
}

/// Which unit solid a shape lies in, for [`half_extents`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitBound {
    /// `|p′| ≤ 1`.
    Ball,
    /// `|p′ᵢ| ≤ 1` on every axis.
    Cube,
    /// `p′x² + p′z² ≤ 1`, `|p′y| ≤ 1`.
    Cylinder,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_object_ray_keeps_t_and_both_forms_agree_near_the_origin() {
        let M = DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0))
            * DMat4::from_axis_angle(DVec3::new(1.0, 1.0, 1.0).normalize(), 0.5)
            * DMat4::from_scale(DVec3::new(2.0, 0.5, 1.0));
        let p = Placement::<f64>::new(&M);
        let (e, D) = (DVec3::new(0.0, 0.0, 10.0), DVec3::new(0.1, 0.2, -1.0));
        let (e1, D1) = p.to_object(e, D);
        let (e2, D2) = p.to_object_lecture(e, D);
        let t = 3.7;
        let back = M.transform_point3(e1 + D1 * t);
        assert!((back - (e + D * t)).length() < 1e-12, "{back}");
        assert!((e1 - e2).length() < 1e-13 && (D1 - D2).length() == 0.0);
    }

    #[test]
    fn far_from_the_origin_the_lecture_form_cancels() {
        // An object and an eye 1e5 from the origin, 10 apart: in f32 the lecture form's
        // e′ loses the digits the robust form keeps.
        let c = DVec3::new(1e5, 1e5, 0.0);
        let M = DMat4::from_translation(c) * DMat4::from_scale(DVec3::new(1.0, 0.3, 1.0));
        let p = Placement::<f32>::new(&M);
        let e = (c + DVec3::new(0.0, 0.0, 10.0)).as_vec3();
        let D = glam::Vec3::new(0.0, 0.0, -1.0);
        let exact = DVec3::new(0.0, 0.0, 10.0);
        let robust = p.to_object(e, D).0.as_dvec3();
        let lecture = p.to_object_lecture(e, D).0.as_dvec3();
        assert!((robust - exact).length() < 1e-5, "{robust}");
        assert!((lecture - exact).length() > 1e-3, "{lecture}");
    }

    #[test]
    fn normals_use_the_inverse_transpose_and_point_outward_under_a_reflection() {
        // A sphere squashed along y: at p′ = (1, 1, 0)/√2 the world normal is along
        // A⁻ᵀn′ ∝ (1, 1/s, 0), not A·n′ ∝ (1, s, 0).
        let s = 0.25;
        let M = DMat4::from_scale(DVec3::new(1.0, s, 1.0));
        let p = Placement::<f64>::new(&M);
        let n1 = DVec3::new(1.0, 1.0, 0.0).normalize();
        let right = p.normal_to_world(n1);
        let wrong = p.normal_as_tangent(n1);
        assert!((right - DVec3::new(1.0, 1.0 / s, 0.0).normalize()).length() < 1e-15);
        assert!((wrong - DVec3::new(1.0, s, 0.0).normalize()).length() < 1e-15);
        // A mirror in x: the object point (1, 0, 0) lands at (−1, 0, 0); outward is −x.
        let mirror = Placement::<f64>::new(&DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)));
        assert_eq!(mirror.normal_to_world(DVec3::X), DVec3::new(-1.0, 0.0, 0.0));
    }

    #[test]
    fn singular_and_nearly_singular_transforms_are_refused() {
        let flat = DMat4::from_scale(DVec3::new(1.0, 1.0, 0.0));
        assert!(check(&flat).unwrap_err().contains("singular"));
        let thin = DMat4::from_scale(DVec3::new(1.0, 1e-7, 1.0));
        assert!(check(&thin).unwrap_err().contains("nearly singular"));
        let ok = DMat4::from_scale(DVec3::new(1.0, 1e-3, 1.0));
        assert!((check(&ok).unwrap() - 1e3).abs() < 1e-9);
    }

    #[test]
    fn bounds_hold_the_placed_shapes() {
        let M = DMat4::from_axis_angle(DVec3::new(0.3, 1.0, -0.2).normalize(), 0.9)
            * DMat4::from_scale(DVec3::new(3.0, 0.2, 1.0));
        for (bound, points) in [
            (UnitBound::Ball, 0),
            (UnitBound::Cube, 1),
            (UnitBound::Cylinder, 2),
        ] {
            let h = half_extents(&M, bound);
            for k in 0..2000 {
                let a = k as f64 * 0.7;
                let b = k as f64 * 1.3;
                let p = match points {
                    0 => DVec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos()),
                    1 => DVec3::new(a.sin().signum(), b.sin(), (a * b).cos()),
                    _ => DVec3::new(a.cos(), b.sin(), a.sin()),
                };
                let w = M.transform_point3(p);
                assert!(w.abs().cmple(h).all(), "{bound:?} {p} -> {w} outside {h}");
            }
        }
    }
}
