//! The ray and Inventor's `Cone`, in the cone's own space: bottom radius 1, height 2,
//! along `y`, the apex at `y = +1` and the base at `y = −1`. Its side is the quadric
//! `G = x² + z² − w² = 0` with `w = (1 − y)/2` (the radius at height `y`), inside where
//! `G ≤ 0`; a scene's sizes and placement are its transform ([`super::transform`]).
//!
//! **Lecture form** ([`cone_lecture`]), as a student writes it: along `e + t·D`,
//! `a = Dx² + Dz² − Dw²`, `b = 2(ex Dx + ez Dz − w₀Dw)`, `c = ex² + ez² − w₀²` (with
//! `w₀ = (1 − ey)/2`, `Dw = −Dy/2`), `disc = b² − 4ac`, roots `(−b ± √disc)/2a` kept where
//! `−1 ≤ y ≤ 1`, and the base plane `y = −1` kept inside the unit disc. It fails as the
//! sphere's lecture form does, and worse: `c` is a difference of squares of the eye's
//! distance, so far away `disc` is all rounding; near the rim the side and the base test
//! the same circle in two roundings (a pinhole), and near the apex `a` cancels.
//!
//! **Robust form** ([`cone_robust`]), with the sphere's care:
//!
//! 1. **Near the cone.** The ray is first moved along itself to `p = e + t_c·D`, its point
//!    nearest the origin (`t_c = −e·D/D·D`), and the quadratic is solved in `s = t − t_c`:
//!    its coefficients `A = D̃·D̃`, `B′ = p̃·D̃`, `C = p̃·p̃` (in the Lorentz form
//!    `ũ·ṽ = ux vx + uz vz − uw vw`) are then of the cone's own size, not of the eye's
//!    distance squared — the closest-approach idea of the sphere's stable form.
//! 2. **No cancellation in `disc′ = B′² − AC`.** Kahan's algorithm: where the two products
//!    are close, their rounding errors are recovered with fused multiply-adds, so `disc′`
//!    is correct to a few units of its own size (W. Kahan, *On the Cost of Floating-Point
//!    Computation Without Extra-Precise Arithmetic*, 2004). The roots are `q/A` and `C/q`
//!    with `q = −(B′ + sign(B′)√disc′)`, a sum of two numbers of one sign.
//! 3. **A graze band** ([`cone_robust`]'s `disc_bound`), derived below, where the sign of
//!    `disc′` cannot be trusted; the computed sign decides, as for the sphere.
//! 4. **The solid's interval**, as the cylinder's: the inside of the double cone along the
//!    line (between the roots when `A > 0`, outside them when `A < 0`, a half-line when
//!    `A = 0`) meets the slab `−1 ≤ y ≤ 1` in one interval, because within the slab only
//!    the lower nappe is inside and the finite cone is convex; `tnear` and `tfar` are its
//!    ends, each on the surface that set it.
//!
//! **Graze bound.** `A`, `B′`, `C` are sums of three products of numbers computed with at
//! most two roundings, so they are within `γ₅` of `|D̃|²`, `|p̃||D̃|`-like sums of absolute
//! terms `A_abs`, `B_abs`, `C_abs`; propagated, `|δdisc′| ≤ 2B_abs·γ₅B_abs + A_abs·γ₅C_abs +
//! C_abs·γ₅A_abs` plus Kahan's own `2ε|disc′|`: at most `γ₁₂(B_abs² + A_abs·C_abs)`. The
//! point `p` itself is off by `δp ≤ γ₄(|e| + |t_c||D|) ≤ 2γ₄|e|`, which moves `disc′` by at
//! most `4δp·√C_abs·A_abs` (its derivative in `p`, `2B′·D̃ − A·2p̃`, bounded with
//! `|B′| ≤ √(A_abs C_abs)`). Their sum is `disc_bound`. `tests` and `tests/kernels.rs`
//! check the hits; the band only labels cases.

#![allow(non_snake_case)] // A, B, C, D are the lecture's symbols.

use super::{End, Part, Parts, crosses, first_drawn, solid_interval};
use crate::precision::{Real, Vector3};
use crate::shapes::slab::Interval;
use crate::shapes::slab::slab_interval_robust;

/// Everything one robust ray–cone solve computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeSolve<T: Real> {
    /// `t_c`: the ray's point nearest the cone's centre, where `s = 0`.
    pub t_c: T,
    /// `A = Dx² + Dz² − Dw²` (zero when the ray runs along a generator).
    pub A: T,
    /// `B′ = px Dx + pz Dz − pw Dw`.
    pub B: T,
    /// `C = px² + pz² − pw²` (negative when `p` is inside the double cone).
    pub C: T,
    /// `disc′ = B′² − AC`, by Kahan's algorithm.
    pub disc: T,
    /// Its rounding bound (module docs).
    pub disc_bound: T,
    /// Where the line is inside the solid cone, `[tnear, tfar]` with their surfaces, or
    /// `None` when it misses it.
    pub crossing: Option<((T, Part), (T, Part))>,
    /// The hit kept: the first end in front of the eye whose part is drawn.
    pub hit: Option<(T, Part)>,
}

/// `B² − AC` with the cancellation of the two products recovered by fused
/// multiply-adds (Kahan): exact but for a few roundings of the result.
#[inline]
pub fn kahan_discriminant<T: Real>(A: T, B: T, C: T) -> T {
    let p = B * B;
    let q = A * C;
    let d = p - q;
    let three = T::TWO + T::ONE;
    if three * d.abs() >= p + q.abs() {
        return d;
    }
    // The products' own rounding errors, exactly: B·B − p and A·C − q.
    let dp = B.mul_add(B, -p);
    let dq = A.mul_add(C, -q);
    (p - q) + (dp - dq)
}

/// The robust ray–cone test of `e + t·D` (object space) for the drawn `parts` (a cone's
/// are its side and bottom), hits at `t > t_min` (module docs).
pub fn cone_robust<T: Real>(e: T::V3, D: T::V3, parts: Parts, t_min: T) -> ConeSolve<T> {
    let (zero, one, two, half) = (T::ZERO, T::ONE, T::TWO, T::HALF);
    let inf = T::INFINITY;
    // 1. The point nearest the origin.
    let t_c = -(e.dot(D) / D.dot(D));
    let p = e + D * t_c;
    let [px, py, pz] = p.to_array();
    let [Dx, Dy, Dz] = D.to_array();
    let pw = (one - py) * half;
    let Dw = -(Dy * half);
    let A = Dx * Dx + Dz * Dz - Dw * Dw;
    let B = px * Dx + pz * Dz - pw * Dw;
    let C = px * px + pz * pz - pw * pw;
    // 2. and 3.
    let disc = kahan_discriminant(A, B, C);
    let A_abs = Dx * Dx + Dz * Dz + Dw * Dw;
    let B_abs = (px * Dx).abs() + (pz * Dz).abs() + (pw * Dw).abs();
    let C_abs = px * px + pz * pz + pw * pw;
    let delta_p = two * T::gamma_n(4) * e.length();
    let disc_bound = T::gamma_n(12) * (B_abs * B_abs + A_abs * C_abs)
        + (two + two) * delta_p * C_abs.sqrt() * A_abs;
    // The inside of the double cone along the line, in s, as up to two pieces.
    // No roots along a generator (A = 0, handled below), or for a negative disc′.
    let roots = if A == zero || disc < zero {
        None
    } else {
        let root = disc.sqrt();
        let q = if B.is_sign_negative() {
            root - B
        } else {
            -(B + root)
        };
        // q = 0 only when B = disc = 0: the line touches the apex along a generator.
        let (s0, s1) = if q == zero {
            (zero, zero)
        } else {
            (q / A, C / q)
        };
        Some(if s0 <= s1 { [s0, s1] } else { [s1, s0] })
    };
    let pieces: [(T, T); 2] = match (roots, A > zero) {
        (Some([s0, s1]), true) => [(s0, s1), (inf, -inf)],
        (None, true) => [(inf, -inf), (inf, -inf)],
        (Some([s0, s1]), false) if A < zero => [(-inf, s0), (s1, inf)],
        // No real root and A < 0: the whole line is inside (only by rounding, next to
        // the apex).
        (None, false) if A < zero => [(-inf, inf), (inf, -inf)],
        // A = 0: G = 2B′s + C, inside on one side of −C/2B′ (everywhere or nowhere if B′ = 0).
        _ => {
            if B == zero {
                if C <= zero {
                    [(-inf, inf), (inf, -inf)]
                } else {
                    [(inf, -inf), (inf, -inf)]
                }
            } else {
                let s = -(C / (two * B));
                if B > zero {
                    [(-inf, s), (inf, -inf)]
                } else {
                    [(s, inf), (inf, -inf)]
                }
            }
        }
    };
    // 4. Each piece (in t) against the slab −1 ≤ y ≤ 1; the apex plane y = 1 bounds only
    // the apex, so an end it sets is the side's.
    let inv = one / Dy;
    let caps: Interval<T> = slab_interval_robust(e.to_array()[1], inv, -one, one);
    let (near_cap, far_cap) = if inv.is_sign_negative() {
        (Part::Side, Part::Bottom)
    } else {
        (Part::Bottom, Part::Side)
    };
    let mut crossing: Option<(End<T>, End<T>)> = None;
    for (s_lo, s_hi) in pieces {
        if s_lo > s_hi {
            continue;
        }
        let (tnear, tfar) = solid_interval([t_c + s_lo, t_c + s_hi], caps, (near_cap, far_cap));
        if crosses(tnear.0, tfar.0) {
            // Both pieces can meet the slab only by rounding at the apex: keep the longer.
            let longer = crossing.is_none_or(|(n, f)| tfar.0 - tnear.0 > f.0 - n.0);
            if longer {
                crossing = Some((tnear, tfar));
            }
        }
    }
    let hit = crossing.and_then(|c| first_drawn(c, parts, t_min));
    ConeSolve {
        t_c,
        A,
        B,
        C,
        disc,
        disc_bound,
        crossing,
        hit,
    }
}

/// The lecture form (module docs): the side's quadratic with roots `(−b ± √disc)/2a`
/// kept where `−1 ≤ y ≤ 1`, the base plane kept inside the unit disc, the smallest
/// `t > t_min` of the drawn parts.
pub fn cone_lecture<T: Real>(e: T::V3, D: T::V3, parts: Parts, t_min: T) -> Option<(T, Part)> {
    let [ex, ey, ez] = e.to_array();
    let [Dx, Dy, Dz] = D.to_array();
    let (one, two, half) = (T::ONE, T::TWO, T::HALF);
    let w0 = (one - ey) * half;
    let Dw = -(Dy * half);
    let mut best: Option<(T, Part)> = None;
    let mut keep = |t: T, part: Part| {
        if t > t_min && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, part));
        }
    };
    if parts.side {
        let a = Dx * Dx + Dz * Dz - Dw * Dw;
        let b = two * (ex * Dx + ez * Dz - w0 * Dw);
        let c = ex * ex + ez * ez - w0 * w0;
        let disc = b * b - two * two * a * c;
        if disc >= T::ZERO {
            let root = disc.sqrt();
            for t in [(-b - root) / (two * a), (-b + root) / (two * a)] {
                let y = ey + t * Dy;
                if -one <= y && y <= one {
                    keep(t, Part::Side);
                }
            }
        }
    }
    if parts.bottom && Dy != T::ZERO {
        let t = (-one - ey) / Dy;
        let (x, z) = (ex + t * Dx, ez + t * Dz);
        if x * x + z * z <= one {
            keep(t, Part::Bottom);
        }
    }
    best
}

/// The outward unit normal (object space) of `part` where `e + t·D` meets it: on the side
/// the gradient of `G`, `(2x, w, 2z)` normalised (`+y` at the apex, where it has none); `−y`
/// on the base.
pub fn cone_normal<T: Real>(e: T::V3, D: T::V3, t: T, part: Part) -> T::V3 {
    let (zero, one, two) = (T::ZERO, T::ONE, T::TWO);
    match part {
        Part::Side => {
            let [x, y, z] = (e + D * t).to_array();
            let n = T::V3::new(two * x, (one - y) * T::HALF, two * z);
            if n.dot(n) > zero {
                n.normalize()
            } else {
                T::V3::new(zero, one, zero)
            }
        }
        Part::Top | Part::Bottom => T::V3::new(zero, -one, zero),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};

    const BOTH: Parts = Parts {
        side: true,
        top: false,
        bottom: true,
    };

    fn robust(e: [f64; 3], D: [f64; 3]) -> Option<(f64, Part)> {
        cone_robust(DVec3::from(e), DVec3::from(D), BOTH, 0.0).hit
    }

    fn near(a: Option<(f64, Part)>, t: f64, part: Part) -> bool {
        a.is_some_and(|(x, p)| (x - t).abs() < 1e-12 && p == part)
    }

    #[test]
    fn side_base_axis_and_apex() {
        // At the middle height y = 0 the radius is ½: from +z, the side at z = ½.
        assert!(near(
            robust([0.0, 0.0, 5.0], [0.0, 0.0, -1.0]),
            4.5,
            Part::Side
        ));
        // Up the axis from below: the base at t = 2.
        assert!(near(
            robust([0.0, -3.0, 0.0], [0.0, 1.0, 0.0]),
            2.0,
            Part::Bottom
        ));
        // Down the axis from above: the apex at t = 2.
        assert!(near(
            robust([0.0, 3.0, 0.0], [0.0, -1.0, 0.0]),
            2.0,
            Part::Side
        ));
        // Above the apex, across: nothing (the upper nappe is not the cone).
        assert_eq!(robust([0.0, 1.5, 5.0], [0.0, 0.0, -1.0]), None);
        // Below the base, across: nothing.
        assert_eq!(robust([0.0, -1.5, 5.0], [0.0, 0.0, -1.0]), None);
        // From inside: the exit through the side.
        assert!(near(
            robust([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            0.5,
            Part::Side
        ));
        // Parallel to a generator (A = 0), inside it, from below: enters the base at t = 0.2
        // (x = 0.8 there).
        let g = robust([0.9, -1.2, 0.0], [-0.5, 1.0, 0.0]);
        assert!(near(g, 0.2, Part::Bottom), "{g:?}");
    }

    #[test]
    fn a_far_cone_keeps_its_hits_where_the_lecture_form_loses_them() {
        // A cone 12 345.678 away in f32, rays across it at y = 0.1, where its radius is
        // 0.45. The lecture's c = ex² + ez² − w₀² rounds to ez² and its discriminant to 0:
        // every ray "touches" it, inside the radius or not. The robust form hits exactly
        // the rays within the radius (those clearly inside or outside, |x| < 0.4 or > 0.5).
        let (mut robust_wrong, mut lecture_wrong) = (0, 0);
        for k in 0..200 {
            let x = -1.0 + 2.0 * k as f32 / 199.0;
            let inside = x.abs() < 0.4;
            if !inside && x.abs() < 0.5 {
                continue;
            }
            let e = Vec3::new(x, 0.1, 12_345.678);
            let D = Vec3::new(0.0, 0.0, -1.0);
            if cone_robust(e, D, BOTH, 0.0f32).hit.is_some() != inside {
                robust_wrong += 1;
            }
            if cone_lecture(e, D, BOTH, 0.0f32).is_some() != inside {
                lecture_wrong += 1;
            }
        }
        eprintln!("far cone: the lecture form was wrong on {lecture_wrong} rays");
        assert_eq!(robust_wrong, 0);
        assert!(
            lecture_wrong > 50,
            "the lecture form was wrong {lecture_wrong} times"
        );
    }

    #[test]
    fn grazing_the_side_is_in_the_band() {
        // Tangent to the side along the generator's plane x = ½ at y = 0, from +z... the
        // line x = w(y) at y = 0 touches the cone in one point: disc′ = 0.
        let s = cone_robust(
            DVec3::new(0.5, 0.0, 5.0),
            DVec3::new(0.0, 0.0, -1.0),
            BOTH,
            0.0,
        );
        assert!(s.disc.abs() <= s.disc_bound, "{s:?}");
    }

    #[test]
    fn the_base_rim_has_no_pinhole() {
        // Rays from below and outside aimed at points of the base rim, going on into the
        // solid: the robust form enters at the rim, t = 1, every time.
        for k in 0..5000 {
            let a = k as f64 * 0.618_033_988_75 * std::f64::consts::TAU;
            let rim = DVec3::new(a.cos(), -1.0, a.sin());
            let e = DVec3::new(3.0 * a.cos() + 0.2, -4.0, 3.0 * a.sin() - 0.1);
            let (e, D) = (e.as_vec3(), (rim - e).as_vec3());
            let t = cone_robust(e, D, BOTH, 0.0f32).hit.map(|h| h.0);
            assert!(t.is_some_and(|t| (t - 1.0).abs() < 1e-4), "{k}: {t:?}");
        }
    }

    #[test]
    fn the_eye_on_the_surface_and_the_apex_normal() {
        // On the side at y = 0 (z = ½), looking in along −z: the far side at z = −½, t = 1.
        assert!(near(
            robust([0.0, 0.0, 0.5], [0.0, 0.0, -1.0]),
            1.0,
            Part::Side
        ));
        // On the base, looking up: the apex at t = 2.
        assert!(near(
            robust([0.0, -1.0, 0.0], [0.0, 1.0, 0.0]),
            2.0,
            Part::Side
        ));
        let n = cone_normal::<f64>(DVec3::ZERO, DVec3::Y, 1.0, Part::Side);
        assert_eq!(n, DVec3::Y);
        // The side's normal at (½, 0, 0) leans up, perpendicular to the generator
        // (−½, 1, 0): (1, ½, 0) normalised.
        let n = cone_normal::<f64>(DVec3::new(0.5, 0.0, 0.0), DVec3::X, 0.0, Part::Side);
        assert!((n - DVec3::new(1.0, 0.5, 0.0).normalize()).length() < 1e-15);
    }

    #[test]
    fn kahan_recovers_the_cancelled_discriminant() {
        // B² and AC equal to within a few ulps: the plain difference is rounding, Kahan's
        // is the exact value of these f32 inputs (computed in f64).
        let (A, B, C) = (1.000_000_1f32, 1.000_000_2f32, 1.000_000_3f32);
        let exact = f64::from(B) * f64::from(B) - f64::from(A) * f64::from(C);
        let k = kahan_discriminant(A, B, C);
        assert!(
            (f64::from(k) - exact).abs() <= 1e-3 * exact.abs(),
            "{k} vs {exact}"
        );
    }
}
