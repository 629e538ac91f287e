//! The families of `tracer report` for objects under a transform: flat ellipsoids, long
//! thin boxes, far transformed objects and rotations by tiny angles, each measured in
//! `f32` and `f64` against the robust form one precision higher from the same rounded
//! inputs (as the sphere and slab families are). The forms: the lecture's (the ray into
//! object space by the homogeneous `M⁻¹`, then the unit shape's lecture form), the robust
//! one the renderer uses (`A⁻¹(e − c)`, then the stable sphere or robust slab test) and,
//! for an ellipsoid, its world-space quadric `(p − c)ᵀQ(p − c) = 1`.

#![allow(non_snake_case)] // D, M, Q are the lecture's symbols.

use glam::{DMat4, DVec3};
use serde_json::json;

use super::suites::{Rng, SEED, Suite};
use super::{Accuracy, FormName, Row, Timing, selected, speed};
use crate::measure::{ErrorStats, Judged, Tally};
use crate::precision::{Real, Vector3, widen};
use crate::scene::{Placed, Shape};
use crate::shapes::placed::{
    PlacedAt, ellipsoid_quadric, in_band, placed_hit, placed_lecture, placed_normal, quadric_rows,
    surface_distance,
};

/// A ray `e + t·D` against one placed object.
#[derive(Clone, Copy, Debug)]
pub struct PlacedCase {
    /// Origin.
    pub e: DVec3,
    /// Direction.
    pub D: DVec3,
    /// The object.
    pub object: Placed,
}

/// `M = T(c)·R(axis, angle)·S(scale)`.
fn placement(c: DVec3, axis: DVec3, angle: f64, scale: DVec3) -> DMat4 {
    DMat4::from_translation(c) * DMat4::from_axis_angle(axis, angle) * DMat4::from_scale(scale)
}

/// The unit shape scaled by `s`, turned about a random axis by a random angle, and
/// placed within 1 of the origin (drawn in that order from `rng`).
fn turned_near_origin(rng: &mut Rng, s: DVec3) -> DMat4 {
    placement(
        rng.in_ball(DVec3::ZERO, 1.0),
        rng.unit(),
        rng.uniform(-3.1, 3.1),
        s,
    )
}

/// A ray from `e` aimed at a random point within 1.5 of the unit shape's size around its
/// centre, taken to world space: hits, misses and grazes.
fn aimed(rng: &mut Rng, e: DVec3, shape: Shape, M: DMat4) -> PlacedCase {
    let aim = M.transform_point3(rng.in_ball(DVec3::ZERO, 1.5));
    PlacedCase {
        e,
        D: aim - e,
        object: Placed {
            shape,
            matrix: M,
            color: DVec3::ONE,
            material: Default::default(),
        },
    }
}

/// The transform families, `n` cases each.
pub fn placed_suites(n: usize) -> Vec<Suite<PlacedCase>> {
    let shape = |rng: &mut Rng| {
        if rng.below(2) == 0 {
            Shape::Sphere
        } else {
            Shape::Cube
        }
    };
    let family = |k: u64, f: &dyn Fn(&mut Rng) -> PlacedCase| {
        let mut rng = Rng::new(k);
        (0..n).map(|_| f(&mut rng)).collect::<Vec<_>>()
    };
    vec![
        Suite {
            name: "flat ellipsoids",
            description: "the unit sphere scaled by 10^-3 on one axis (κ = 10³), turned at random, seen from 2 to 20",
            params: json!({ "seed": SEED, "family": 21, "scale": "1, 1, 1e-3 (axis at random)", "distance": "U[2, 20]" }),
            cases: family(21, &|rng| {
                let mut s = DVec3::ONE;
                s[rng.below(3) as usize] = 1e-3;
                let M = turned_near_origin(rng, s);
                let e = M.w_axis.truncate() + rng.unit() * rng.uniform(2.0, 20.0);
                aimed(rng, e, Shape::Sphere, M)
            }),
        },
        Suite {
            name: "long thin boxes",
            description: "the unit cube stretched 1000 : 1 along one axis (rods of 20 × 0.02), turned at random, seen from 5 to 50",
            params: json!({ "seed": SEED, "family": 22, "scale": "10, 0.01, 0.01 (long axis at random)", "distance": "U[5, 50]" }),
            cases: family(22, &|rng| {
                let mut s = DVec3::splat(0.01);
                s[rng.below(3) as usize] = 10.0;
                let M = turned_near_origin(rng, s);
                let e = M.w_axis.truncate() + rng.unit() * rng.uniform(5.0, 50.0);
                aimed(rng, e, Shape::Cube, M)
            }),
        },
        Suite {
            name: "far transformed objects",
            description: "ellipsoids and oriented boxes (scales 0.5–2) 10^3 to 10^5 from the origin, the eye 5 to 50 from them (the lecture's M⁻¹·(e, 1) cancels)",
            params: json!({ "seed": SEED, "family": 23, "origin_distance": "10^U[3, 5]", "eye_distance": "U[5, 50]" }),
            cases: family(23, &|rng| {
                let s = DVec3::new(
                    rng.uniform(0.5, 2.0),
                    rng.uniform(0.5, 2.0),
                    rng.uniform(0.5, 2.0),
                );
                let c = rng.unit() * rng.pow10(3.0, 5.0);
                let M = placement(c, rng.unit(), rng.uniform(-3.1, 3.1), s);
                let e = c + rng.unit() * rng.uniform(5.0, 50.0);
                let sh = shape(rng);
                aimed(rng, e, sh, M)
            }),
        },
        Suite {
            name: "tiny rotations",
            description: "ellipsoids and boxes turned by 10^-7 to 10^-3 rad, rays aimed near their edges and silhouettes",
            params: json!({ "seed": SEED, "family": 24, "angle": "10^U[-7, -3] rad", "distance": "U[3, 30]" }),
            cases: family(24, &|rng| {
                let s = DVec3::new(
                    rng.uniform(0.5, 2.0),
                    rng.uniform(0.5, 2.0),
                    rng.uniform(0.5, 2.0),
                );
                let M = placement(
                    rng.in_ball(DVec3::ZERO, 1.0),
                    rng.unit(),
                    rng.pow10(-7.0, -3.0),
                    s,
                );
                let e = M.w_axis.truncate() + rng.unit() * rng.uniform(3.0, 30.0);
                let sh = shape(rng);
                // Near the unit shape's boundary: within 1 ± 0.01 of its size.
                let dir = rng.unit();
                let edge = match sh {
                    Shape::Cube => dir / dir.abs().max_element(),
                    _ => dir,
                } * rng.uniform(0.99, 1.01);
                let aim = M.transform_point3(edge);
                PlacedCase {
                    e,
                    D: aim - e,
                    object: Placed {
                        shape: sh,
                        matrix: M,
                        color: DVec3::ONE,
                        material: Default::default(),
                    },
                }
            }),
        },
    ]
}

/// A case at precision `T`: the ray, the object, and its quadric's rows.
type PlacedInput<T> = (
    <T as Real>::V3,
    <T as Real>::V3,
    PlacedAt<T>,
    [<T as Real>::V3; 3],
);

/// The forms of this stage, in the order of the lecture's fixes.
const FORMS: [&str; 3] = ["lecture", "quadric", "robust"];

/// The transform forms at precision `T` on one family.
pub fn placed_rows<T: Real>(cases: &[PlacedCase], timing: Timing, forms: &[FormName]) -> Vec<Row> {
    let rounded: Vec<PlacedInput<T>> = cases
        .iter()
        .map(|c| {
            let q = quadric_rows(&c.object.matrix).map(T::V3::from_dvec3);
            (
                T::V3::from_dvec3(c.e),
                T::V3::from_dvec3(c.D),
                PlacedAt::new(&c.object),
                q,
            )
        })
        .collect();
    let t_min = T::ZERO;
    // Each form's normal where it hits at `t`: the unit shape's, back by `A⁻ᵀ`; the
    // quadric's gradient `Q(p − c)`.
    let normal = |form: &str, (e, D, o, q): &PlacedInput<T>, t: T| -> DVec3 {
        if form == "quadric" {
            let f = *e + *D * t - o.placement.c;
            DVec3::new(
                q[0].dot(f).to_f64(),
                q[1].dot(f).to_f64(),
                q[2].dot(f).to_f64(),
            )
            .normalize()
        } else {
            placed_normal(o, *e, *D, t).to_dvec3()
        }
    };
    let run = |form: &str, (e, D, o, q): &PlacedInput<T>| -> Option<T> {
        match form {
            "lecture" => placed_lecture(o, *e, *D, t_min),
            "quadric" => ellipsoid_quadric(q, o.placement.c, *e, *D, t_min),
            _ => placed_hit(o, *e, *D, t_min),
        }
    };
    let has_quadric = cases.iter().all(|c| c.object.shape == Shape::Sphere);
    let mut out = Vec::new();
    for form in FORMS {
        let id = format!("transform.{form}");
        if (form == "quadric" && !has_quadric) || !selected(forms, &id) {
            continue;
        }
        let mut tally = Tally::default();
        let mut normals = Vec::new();
        for x in &rounded {
            let (e, D, o, _) = x;
            let reference = o.widen();
            let (e_ref, D_ref) = (widen::<T>(*e), widen::<T>(*D));
            let t_ref = placed_hit(&reference, e_ref, D_ref, <T::Reference as Real>::ZERO);
            let t = run(form, x);
            let band = in_band(o, &reference, *e, *D, e_ref, D_ref);
            let surface = t.map(|t| surface_distance::<T>(*e + *D * t, &reference));
            if let (Some(t), Some(t_ref), false) = (t, t_ref, band) {
                let n_ref = placed_normal(&reference, e_ref, D_ref, t_ref).to_dvec3();
                normals.push(crate::stages::transform::angle_degrees(
                    normal(form, x, t),
                    n_ref,
                ));
            }
            tally.add(&Judged::of::<T>(
                t.map(T::to_f64),
                t_ref.map(|t| t.to_f64()),
                band,
                surface,
            ));
        }
        let seconds = timing.time(|| {
            rounded
                .iter()
                .map(|x| run(form, x).map_or(0.0, T::to_f64))
                .sum()
        });
        out.push(Row {
            id,
            form: form.to_string(),
            precision: T::NAME,
            accuracy: Accuracy::Hits(tally.report()),
            speed: speed(cases.len() as u64, seconds, 1),
            ops_per_test: None,
            tests_per_ray: None,
            identical_to_teaching_loop: None,
            bound_ratio: None,
            normal_degrees: Some(ErrorStats::of(&normals)),
        });
    }
    out
}
