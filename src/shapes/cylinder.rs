//! The ray and Inventor's `Cylinder`, in the cylinder's own space: radius 1, height 2,
//! along `y`, centred at the origin (`x² + z² ≤ 1`, `−1 ≤ y ≤ 1`). A scene's radius,
//! height and placement are its transform ([`super::transform`]).
//!
//! **Lecture form** ([`cylinder_lecture`]), as a student writes it after the sphere: the
//! side is the quadratic `a t² + b t + c = 0` with `a = Dx² + Dz²`, `b = 2(ex Dx + ez Dz)`,
//! `c = ex² + ez² − 1`, each root kept if its `y` is within the height; each cap is the
//! plane `y = ±1`, hit at `t = (±1 − ey)/Dy` if that point is inside the unit disc; the
//! smallest `t > 0` of the four wins. It fails where the sphere's lecture form fails (the
//! discriminant cancels far away and at a graze), and at the rim: the side root's `|y| ≤ 1`
//! and the cap's `x² + z² ≤ 1` are two different roundings of one circle, so a ray through
//! the rim can fail both and pass through the solid — a pinhole.
//!
//! **Robust form** ([`cylinder_robust`]), the lecture's slab idea applied to the solid:
//!
//! 1. the line is inside the infinite side for `t ∈ [t0, t1]`: the sphere's stable form
//!    ([`crate::shapes::sphere::sphere_stable`]) on the ray's `xz` shadow `(ex, 0, ez) +
//!    t(Dx, 0, Dz)` against the unit circle — the same function, the same graze band; a
//!    line along the axis (`Dx = Dz = 0`) is inside it for every `t` or none;
//! 2. it is between the caps for `t ∈ [ty1, ty2]`: one slab, [`slab_interval_robust`];
//! 3. the solid is convex, so the line is inside it for `[tnear, tfar]`, `tnear` the later
//!    entry and `tfar` the earlier exit, and each end is on the surface that set it. A hit
//!    needs `tnear ≤ tfar·(1 + 2γ₃)` (as the box's slab test, `tfar` widened by the rounding
//!    of a slab's `t`) and `tfar ≥ 0`.
//!
//! There is no rim pinhole: side and cap are compared as numbers, one of them always sets
//! the entry. Inventor's `parts` keep some surfaces only; since every crossing of a convex
//! solid's surface is at `tnear` or `tfar`, the hit is the first of those two in front of the
//! eye whose surface is drawn — an open tube seen from above shows its inside wall.

#![allow(non_snake_case)] // D is the lecture's symbol.

use super::{Part, Parts, crosses, first_drawn, solid_interval};
use crate::precision::{Real, Vector3};
use crate::shapes::slab::Interval;
use crate::shapes::slab::slab_interval_robust;
use crate::shapes::sphere::{SphereSolve, sphere_normal, sphere_stable};

/// Everything one robust ray–cylinder solve computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderSolve<T: Real> {
    /// The side: the stable sphere solve of the `xz` shadow, `None` for a line along the
    /// axis (then [`CylinderSolve::side`] is all or nothing).
    pub circle: Option<SphereSolve<T>>,
    /// Where the line is inside the infinite side, `None` when it never is.
    pub side: Option<[T; 2]>,
    /// Where it is between the caps (empty when `t1 > t2`).
    pub caps: Interval<T>,
    /// The later entry, and the surface it is on.
    pub tnear: (T, Part),
    /// The earlier exit, and its surface.
    pub tfar: (T, Part),
    /// The hit kept: the first of `tnear`, `tfar` in front of the eye whose part is drawn.
    pub hit: Option<(T, Part)>,
}

/// The robust ray–cylinder test of `e + t·D` (object space) for the drawn `parts`, hits at
/// `t > t_min` (module docs).
pub fn cylinder_robust<T: Real>(e: T::V3, D: T::V3, parts: Parts, t_min: T) -> CylinderSolve<T> {
    let [ex, ey, ez] = e.to_array();
    let [Dx, Dy, Dz] = D.to_array();
    let zero = T::ZERO;
    // 1. The side, on the ray's shadow in the xz-plane.
    let (e2, D2) = (T::V3::new(ex, zero, ez), T::V3::new(Dx, zero, Dz));
    let a = D2.dot(D2);
    let (circle, side) = if a == zero {
        let inside = e2.dot(e2) <= T::ONE;
        (None, inside.then_some([-T::INFINITY, T::INFINITY]))
    } else {
        let s = sphere_stable(e2, D2, T::V3::new(zero, zero, zero), T::ONE, -T::INFINITY);
        (Some(s), s.roots)
    };
    // 2. The caps: one slab in y. Going up (1/Dy ≥ +0) the line enters at the bottom.
    let inv = T::ONE / Dy;
    let caps = slab_interval_robust(ey, inv, -T::ONE, T::ONE);
    let (near_cap, far_cap) = if inv.is_sign_negative() {
        (Part::Top, Part::Bottom)
    } else {
        (Part::Bottom, Part::Top)
    };
    // 3. The solid's interval.
    let (tnear, tfar) = solid_interval(
        side.unwrap_or([T::INFINITY, -T::INFINITY]),
        caps,
        (near_cap, far_cap),
    );
    let hit = (side.is_some() && crosses(tnear.0, tfar.0))
        .then(|| first_drawn((tnear, tfar), parts, t_min))
        .flatten();
    CylinderSolve {
        circle,
        side,
        caps,
        tnear,
        tfar,
        hit,
    }
}

/// The lecture form (module docs): the side's quadratic with roots `(−b ± √disc)/2a` kept
/// where `−1 ≤ y ≤ 1`, the caps' planes kept inside the unit disc, the smallest `t > t_min`
/// of the drawn parts.
pub fn cylinder_lecture<T: Real>(e: T::V3, D: T::V3, parts: Parts, t_min: T) -> Option<(T, Part)> {
    let [ex, ey, ez] = e.to_array();
    let [Dx, Dy, Dz] = D.to_array();
    let two = T::TWO;
    let mut best: Option<(T, Part)> = None;
    let mut keep = |t: T, part: Part| {
        if t > t_min && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, part));
        }
    };
    if parts.side {
        let a = Dx * Dx + Dz * Dz;
        let b = two * (ex * Dx + ez * Dz);
        let c = ex * ex + ez * ez - T::ONE;
        let disc = b * b - two * two * a * c;
        if disc >= T::ZERO {
            let root = disc.sqrt();
            for t in [(-b - root) / (two * a), (-b + root) / (two * a)] {
                let y = ey + t * Dy;
                if -T::ONE <= y && y <= T::ONE {
                    keep(t, Part::Side);
                }
            }
        }
    }
    for (y, part) in [(T::ONE, Part::Top), (-T::ONE, Part::Bottom)] {
        if parts.has(part) && Dy != T::ZERO {
            let t = (y - ey) / Dy;
            let (x, z) = (ex + t * Dx, ez + t * Dz);
            if x * x + z * z <= T::ONE {
                keep(t, part);
            }
        }
    }
    best
}

/// The outward unit normal (object space) of `part` where `e + t·D` meets it: the side's
/// `(x, 0, z)` of the hit point, normalised as the sphere's normal is; `±y` on a cap.
pub fn cylinder_normal<T: Real>(e: T::V3, D: T::V3, t: T, part: Part) -> T::V3 {
    let zero = T::ZERO;
    match part {
        Part::Side => {
            let [ex, _, ez] = e.to_array();
            let [Dx, _, Dz] = D.to_array();
            sphere_normal(
                T::V3::new(ex, zero, ez),
                T::V3::new(Dx, zero, Dz),
                T::V3::new(zero, zero, zero),
                t,
            )
        }
        Part::Top => T::V3::new(zero, T::ONE, zero),
        Part::Bottom => T::V3::new(zero, -T::ONE, zero),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn robust(e: [f64; 3], D: [f64; 3]) -> Option<(f64, Part)> {
        cylinder_robust(DVec3::from(e), DVec3::from(D), Parts::ALL, 0.0).hit
    }

    #[test]
    fn side_caps_inside_and_along_the_axis() {
        // Straight at the side from +z: enters at z = 1, t = 4.
        assert_eq!(
            robust([0.0, 0.0, 5.0], [0.0, 0.0, -1.0]),
            Some((4.0, Part::Side))
        );
        // Down the axis from above: the top cap at t = 2.
        assert_eq!(
            robust([0.0, 3.0, 0.0], [0.0, -1.0, 0.0]),
            Some((2.0, Part::Top))
        );
        // Up the axis from below: the bottom cap.
        assert_eq!(
            robust([0.0, -3.0, 0.0], [0.0, 1.0, 0.0]),
            Some((2.0, Part::Bottom))
        );
        // Along the axis but outside the radius: nothing, for any t.
        assert_eq!(robust([2.0, 3.0, 0.0], [0.0, -1.0, 0.0]), None);
        // From inside: the exit.
        assert_eq!(
            robust([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            Some((1.0, Part::Side))
        );
        assert_eq!(
            robust([0.0, 0.0, 0.0], [0.0, 0.5, 0.0]),
            Some((2.0, Part::Top))
        );
        // Behind the eye: nothing.
        assert_eq!(robust([0.0, 0.0, 5.0], [0.0, 0.0, 1.0]), None);
        // Above the top, parallel to the caps: nothing.
        assert_eq!(robust([0.0, 1.5, 5.0], [0.0, 0.0, -1.0]), None);
    }

    #[test]
    fn the_rim_has_no_pinhole_where_the_lecture_form_has() {
        // Rays from above and outside aimed exactly at points of the top rim, going on into
        // the solid: in exact arithmetic each enters at the rim, at t = 1. The robust form
        // enters there every time; the lecture form's two separate tests (the side root's
        // |y| ≤ 1, the cap point's x² + z² ≤ 1) both fail for some of them in f32, and the
        // ray sees through the rim to the far wall: a pinhole.
        let (mut robust_off, mut pinholes) = (0, 0);
        for k in 0..20_000 {
            let a = k as f64 * 0.618_033_988_75 * std::f64::consts::TAU;
            let rim = DVec3::new(a.cos(), 1.0, a.sin());
            let e = DVec3::new(3.0 * a.cos() + 0.3, 4.0, 3.0 * a.sin() - 0.2);
            let (e, D) = (e.as_vec3(), (rim - e).as_vec3());
            let entry = |t: Option<f32>| t.is_some_and(|t| (t - 1.0).abs() < 1e-4);
            if !entry(cylinder_robust(e, D, Parts::ALL, 0.0f32).hit.map(|h| h.0)) {
                robust_off += 1;
            }
            if !entry(cylinder_lecture(e, D, Parts::ALL, 0.0f32).map(|h| h.0)) {
                pinholes += 1;
            }
        }
        eprintln!("rim: the lecture form missed the entry on {pinholes} of 20 000 rays");
        assert_eq!(robust_off, 0);
        assert!(pinholes > 0, "the lecture form had no pinhole");
    }

    #[test]
    fn parts_keep_only_their_surfaces() {
        let tube = Parts {
            side: true,
            top: false,
            bottom: false,
        };
        let e = DVec3::new(0.0, 3.0, 0.0);
        // Straight down an open tube: nothing to see.
        assert_eq!(
            cylinder_robust(e, DVec3::new(0.0, -1.0, 0.0), tube, 0.0).hit,
            None
        );
        // At a slant through the open top: the inside wall, where the ray leaves.
        let D = DVec3::new(0.5, -1.0, 0.0);
        let (t, part) = cylinder_robust(e, D, tube, 0.0).hit.unwrap();
        assert_eq!(part, Part::Side);
        assert!(((e + D * t).x - 1.0).abs() < 1e-15);
        assert_eq!(
            cylinder_lecture(e, D, tube, 0.0).map(|h| h.1),
            Some(Part::Side)
        );
    }

    #[test]
    fn a_grazing_ray_is_decided_by_the_spheres_band() {
        // Tangent to the side at x = 1: the circle solve says graze.
        let s = cylinder_robust(
            DVec3::new(1.0, 0.0, 5.0),
            DVec3::new(0.0, 0.0, -1.0),
            Parts::ALL,
            0.0,
        );
        assert_eq!(
            s.circle.unwrap().case,
            crate::shapes::sphere::SphereCase::Graze
        );
    }

    #[test]
    fn the_eye_on_the_surface_sees_the_far_side() {
        // On the side at z = 1, looking in: the exit at z = −1, t = 2.
        assert_eq!(
            robust([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]),
            Some((2.0, Part::Side))
        );
        // On the top cap, looking down: the bottom at t = 2.
        assert_eq!(
            robust([0.0, 1.0, 0.0], [0.0, -1.0, 0.0]),
            Some((2.0, Part::Bottom))
        );
    }

    #[test]
    fn normals_point_outward() {
        let e = DVec3::new(0.0, 0.0, 5.0);
        let D = DVec3::new(0.1, 0.0, -1.0);
        let (t, part) = cylinder_robust(e, D, Parts::ALL, 0.0).hit.unwrap();
        let n = cylinder_normal::<f64>(e, D, t, part);
        assert!(n.z > 0.9 && n.y == 0.0 && (n.length() - 1.0).abs() < 1e-15);
        assert_eq!(cylinder_normal::<f64>(e, D, 1.0, Part::Bottom), -DVec3::Y);
    }
}
