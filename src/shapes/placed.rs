//! One object placed by a transform — an ellipsoid, an oriented box, a cylinder — and its
//! intersection: the ray into object space ([`Placement::to_object`]), then the unit shape's
//! own function: the sphere's stable form for a unit sphere, the robust slab test for the
//! cube `[−1, 1]³`, [`cylinder_robust`] for the unit cylinder. There is no second copy of
//! any of them; the `t` they return is the world ray's `t`.

#![allow(non_snake_case)] // D is the lecture's symbol.

use super::Part;
use super::cone::{cone_lecture, cone_normal, cone_robust};
use super::cylinder::{cylinder_lecture, cylinder_normal, cylinder_robust};
use super::transform::{Placement, UnitBound};
use crate::precision::{Real, Vector3, widen};
use crate::scene::{Placed, Shape};
use crate::shapes::slab::{SlabRay, box_lecture, box_robust, face_normal, hit_face};
use crate::shapes::sphere::{SphereRay, sphere_hit, sphere_lecture, sphere_normal};

/// A placed object at precision `T`: its unit shape and its placement.
#[derive(Clone, Copy, Debug)]
pub struct PlacedAt<T: Real> {
    /// The unit shape.
    pub shape: Shape,
    /// `M`, as the intersection needs it.
    pub placement: Placement<T>,
}

/// Which surface of a placed object a ray hit, for its normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// The unit sphere.
    Sphere,
    /// Face `0..6` of the cube (−X, +X, −Y, +Y, −Z, +Z).
    Face(usize),
    /// A part of a cylinder.
    Part(Part),
}

impl<T: Real> PlacedAt<T> {
    /// Round a scene object to precision `T`.
    pub fn new(p: &Placed) -> Self {
        PlacedAt {
            shape: p.shape,
            placement: Placement::new(&p.matrix),
        }
    }

    /// The same object in the reference precision, widened exactly.
    pub fn widen(&self) -> PlacedAt<T::Reference> {
        PlacedAt {
            shape: self.shape,
            placement: self.placement.widen(),
        }
    }
}

impl Shape {
    /// The unit solid the shape lies in, for its world bound.
    pub fn bound(self) -> UnitBound {
        match self {
            Shape::Sphere => UnitBound::Ball,
            Shape::Cube => UnitBound::Cube,
            Shape::Cylinder(_) | Shape::Cone(_) => UnitBound::Cylinder,
        }
    }
}

/// The cube `[−1, 1]³`.
fn unit_cube<T: Real>() -> ([T; 3], [T; 3]) {
    ([-T::ONE; 3], [T::ONE; 3])
}

/// The robust hit of `e + t·D` (world space) with `o` at `t > t_min`, and the surface.
#[inline]
pub fn placed_hit_surface<T: Real>(
    o: &PlacedAt<T>,
    e: T::V3,
    D: T::V3,
    t_min: T,
) -> Option<(T, Surface)> {
    let (e1, D1) = o.placement.to_object(e, D);
    let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
    match o.shape {
        Shape::Sphere => {
            sphere_hit(&SphereRay::new(e1, D1), zero, T::ONE, t_min).map(|t| (t, Surface::Sphere))
        }
        Shape::Cube => {
            let (lo, hi) = unit_cube::<T>();
            let slabs = box_robust(&SlabRay::new(e1, D1), lo, hi);
            // As a plain box: the boundary counts as inside (an eye on a face sees it at
            // t = 0; `t_min` is the spheres' convention).
            let t = slabs.t?;
            Some((
                t,
                Surface::Face(hit_face(&slabs, D1.to_array()).unwrap_or(0)),
            ))
        }
        Shape::Cylinder(parts) => cylinder_robust(e1, D1, parts, t_min)
            .hit
            .map(|(t, part)| (t, Surface::Part(part))),
        Shape::Cone(parts) => cone_robust(e1, D1, parts, t_min)
            .hit
            .map(|(t, part)| (t, Surface::Part(part))),
    }
}

/// The robust hit's `t` ([`placed_hit_surface`]).
#[inline]
pub fn placed_hit<T: Real>(o: &PlacedAt<T>, e: T::V3, D: T::V3, t_min: T) -> Option<T> {
    placed_hit_surface(o, e, D, t_min).map(|(t, _)| t)
}

/// The lecture's hit: the ray into object space by the homogeneous `M⁻¹`
/// ([`Placement::to_object_lecture`]), then the unit shape's lecture form.
#[inline]
pub fn placed_lecture<T: Real>(o: &PlacedAt<T>, e: T::V3, D: T::V3, t_min: T) -> Option<T> {
    let (e1, D1) = o.placement.to_object_lecture(e, D);
    let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
    match o.shape {
        Shape::Sphere => sphere_lecture(e1, D1, zero, T::ONE, t_min).t,
        Shape::Cube => {
            let (lo, hi) = unit_cube::<T>();
            box_lecture(e1, D1, lo, hi).t
        }
        Shape::Cylinder(parts) => cylinder_lecture(e1, D1, parts, t_min).map(|(t, _)| t),
        Shape::Cone(parts) => cone_lecture(e1, D1, parts, t_min).map(|(t, _)| t),
    }
}

/// The outward unit normal in world space where `e + t·D` hits `o`: the unit shape's normal
/// at the object-space hit ([`placed_object_normal`]), then `A⁻ᵀ`
/// ([`Placement::normal_to_world`]).
pub fn placed_normal<T: Real>(o: &PlacedAt<T>, e: T::V3, D: T::V3, t: T) -> T::V3 {
    o.placement
        .normal_to_world(placed_object_normal(o, e, D, t))
}

/// The unit shape's outward unit normal `n′` where `e + t·D` hits `o`, in object space: at
/// `e′ + t·D′`, of the surface the robust test puts there.
pub fn placed_object_normal<T: Real>(o: &PlacedAt<T>, e: T::V3, D: T::V3, t: T) -> T::V3 {
    let (e1, D1) = o.placement.to_object(e, D);
    let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
    match surface_at(o, e, D, t) {
        Surface::Sphere => sphere_normal(e1, D1, zero, t),
        Surface::Face(f) => T::V3::from_dvec3(face_normal(f)),
        Surface::Part(p) => match o.shape {
            Shape::Cone(_) => cone_normal(e1, D1, t, p),
            _ => cylinder_normal(e1, D1, t, p),
        },
    }
}

/// What the unit shape's robust test finds along the object-space line `e′ + t·D′`, for
/// the trace and the transform stage: the discriminant and its rounding bound where the
/// shape has a quadric (the sphere's stable form, the cylinder's circle, the cone's
/// `B′² − AC`), and the interval of `t` where the line is inside the unit solid (`None`
/// when it misses the solid).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitSolve<T: Real> {
    /// The discriminant, where there is one.
    pub disc: Option<T>,
    /// Its rounding bound: `|disc|` at or below it is a graze.
    pub disc_bound: Option<T>,
    /// `[tnear, tfar]` inside the unit solid.
    pub interval: Option<(T, T)>,
}

/// The unit `shape`'s robust test along `e′ + t·D′` ([`UnitSolve`]), every `t` (the
/// interval is the whole line's; `t_min` only picks roots, which this does not keep).
pub fn unit_solve<T: Real>(shape: Shape, e1: T::V3, D1: T::V3) -> UnitSolve<T> {
    use crate::shapes::sphere::sphere_stable;
    let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
    match shape {
        Shape::Sphere => {
            let s = sphere_stable(e1, D1, zero, T::ONE, -T::INFINITY);
            UnitSolve {
                disc: Some(s.disc),
                disc_bound: Some(s.disc_bound),
                interval: s.roots.map(|[a, b]| (a, b)),
            }
        }
        Shape::Cube => {
            let (lo, hi) = unit_cube::<T>();
            let s = box_robust(&SlabRay::new(e1, D1), lo, hi);
            UnitSolve {
                disc: None,
                disc_bound: None,
                interval: (s.tnear <= s.tfar).then_some((s.tnear, s.tfar)),
            }
        }
        Shape::Cylinder(parts) => {
            let s = cylinder_robust(e1, D1, parts, -T::INFINITY);
            let crosses = s.side.is_some() && s.tnear.0 <= s.tfar.0;
            UnitSolve {
                disc: s.circle.map(|c| c.disc),
                disc_bound: s.circle.map(|c| c.disc_bound),
                interval: crosses.then_some((s.tnear.0, s.tfar.0)),
            }
        }
        Shape::Cone(parts) => {
            let s = cone_robust(e1, D1, parts, -T::INFINITY);
            UnitSolve {
                disc: Some(s.disc),
                disc_bound: Some(s.disc_bound),
                interval: s.crossing.map(|(n, f)| (n.0, f.0)),
            }
        }
    }
}

/// The surface of `o` that the robust test puts at `t`: for a cube the face that set
/// `tnear` (or the exit face from inside), for a cylinder the part of `tnear` or `tfar`,
/// whichever `t` is nearer to.
fn surface_at<T: Real>(o: &PlacedAt<T>, e: T::V3, D: T::V3, t: T) -> Surface {
    let (e1, D1) = o.placement.to_object(e, D);
    match o.shape {
        Shape::Sphere => Surface::Sphere,
        Shape::Cube => {
            let (lo, hi) = unit_cube::<T>();
            let slabs = box_robust(&SlabRay::new(e1, D1), lo, hi);
            Surface::Face(hit_face(&slabs, D1.to_array()).unwrap_or(0))
        }
        Shape::Cylinder(parts) => {
            // Whichever end `t` is nearer to: a lecture form's `t` is not the robust
            // form's to the bit.
            let s = cylinder_robust(e1, D1, parts, -T::INFINITY);
            let near = (t - s.tnear.0).abs() <= (t - s.tfar.0).abs();
            Surface::Part(if near { s.tnear.1 } else { s.tfar.1 })
        }
        Shape::Cone(parts) => match cone_robust(e1, D1, parts, -T::INFINITY).crossing {
            Some((tnear, tfar)) => {
                let near = (t - tnear.0).abs() <= (t - tfar.0).abs();
                Surface::Part(if near { tnear.1 } else { tfar.1 })
            }
            None => Surface::Part(Part::Side),
        },
    }
}

/// How far the point `p` (world space, the run's precision) is from `o`'s surface,
/// relative to the unit shape: in object space (the reference precision), `|p′| − 1` for
/// the sphere, the cube's largest `|p′ᵢ| − 1`, the cylinder's larger of `√(x² + z²) − 1`
/// and `|y| − 1`, as an absolute value. It is the relative distance the stages report for
/// spheres and boxes, measured in the object's own units.
pub fn surface_distance<T: Real>(p: T::V3, o: &PlacedAt<T::Reference>) -> f64 {
    let p = widen::<T>(p);
    let zero = <T::Reference as Real>::V3::new(
        <T::Reference as Real>::ZERO,
        <T::Reference as Real>::ZERO,
        <T::Reference as Real>::ZERO,
    );
    let (q, _) = o.placement.to_object(p, zero);
    let q = q.to_dvec3();
    let d = match o.shape {
        Shape::Sphere => q.length() - 1.0,
        Shape::Cube => q.abs().max_element() - 1.0,
        Shape::Cylinder(_) => ((q.x * q.x + q.z * q.z).sqrt() - 1.0).max(q.y.abs() - 1.0),
        // The side's radius at height y is (1 − y)/2; the base is y = −1.
        Shape::Cone(_) => ((q.x * q.x + q.z * q.z).sqrt() - 0.5 * (1.0 - q.y)).max(-1.0 - q.y),
    };
    d.abs()
}

/// The band of `o` along `e + t·D` (world space, the run's precision; `e_ref`, `D_ref`
/// the same ray widened): where rounding at the run's precision may move its verdict
/// either way, so that a disagreement with the reference there is not an error.
///
/// It is the unit shape's own band, widened by what the map into object space adds. The
/// run's `e′ = A⁻¹(e − c)` and `D′ = A⁻¹D` carry `γ₃‖A⁻¹‖|e − c| ≤ κγ₃|e′|` and `κγ₃|D′|`
/// (κ the condition number, [`Placement::kappa`]), so the object-space line moves by at most
/// `δ = 3κγ₃|e′|` near the shape (its offset, plus its turn over the distance `|e′|`):
///
/// - *sphere:* the sphere stage's band ([`crate::stages::sphere::in_band`]) on the
///   object-space solves, `|h_ref| ≤ 2δh`, with `δh` grown by `2(1 + |l|)δ` (as `h = (1 −
///   |l|)(1 + |l|)` and `|l|` moves by `δ`);
/// - *cube:* the slab stage's edge band, `|tfar − tnear| ≤ 4γ₃·max(|tnear|, |tfar|)`,
///   with `4γ₃` grown to `4γ₃(1 + 3κ)`;
/// - *cylinder:* the circle's band as the sphere's, or the rim's as the cube's edges;
/// - *cone:* its own graze band (`|disc′_ref| ≤ 2·disc_bound`, the bound grown by the
///   object-space error as the sphere's), or the rim's as the cylinder's.
pub fn in_band<T: Real>(
    o: &PlacedAt<T>,
    reference: &PlacedAt<T::Reference>,
    e: T::V3,
    D: T::V3,
    e_ref: <T::Reference as Real>::V3,
    D_ref: <T::Reference as Real>::V3,
) -> bool {
    use crate::shapes::sphere::sphere_stable;
    let kappa = o.placement.kappa;
    let g3 = T::gamma_n(3).to_f64();
    let (e1, D1) = o.placement.to_object(e, D);
    let (r1, Dr1) = reference.placement.to_object(e_ref, D_ref);
    let delta = 3.0 * kappa * g3 * e1.to_dvec3().length();
    let edge = |tnear: f64, tfar: f64| {
        tnear.is_finite()
            && tfar.is_finite()
            && (tfar - tnear).abs() <= 4.0 * g3 * (1.0 + 3.0 * kappa) * tnear.abs().max(tfar.abs())
    };
    // The sphere band of a unit circle or sphere, grown by the object-space error.
    let round_band =
        |run: &crate::shapes::sphere::SphereSolve<T>,
         exact: &crate::shapes::sphere::SphereSolve<T::Reference>| {
            let a_run = run.a.to_f64();
            let a_ref = exact.a.to_f64();
            let h_ref = exact.disc.to_f64() / (4.0 * a_ref);
            let dh = run.disc_bound.to_f64() / (4.0 * a_run);
            // |l| ≤ 1 + √|h| near the band; 2(1 + |l|)δ ≤ 2(2 + √|h_ref|)δ.
            let grown = dh + 2.0 * (2.0 + h_ref.abs().sqrt()) * delta;
            h_ref.abs() <= 2.0 * grown
        };
    let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
    let zero_ref = <T::Reference as Real>::V3::new(
        <T::Reference as Real>::ZERO,
        <T::Reference as Real>::ZERO,
        <T::Reference as Real>::ZERO,
    );
    match o.shape {
        Shape::Sphere => {
            let run = sphere_stable(e1, D1, zero, T::ONE, T::ZERO);
            let exact = sphere_stable(
                r1,
                Dr1,
                zero_ref,
                <T::Reference as Real>::ONE,
                <T::Reference as Real>::ZERO,
            );
            round_band(&run, &exact)
        }
        Shape::Cube => {
            let one = <T::Reference as Real>::ONE;
            let s = box_robust(&SlabRay::new(r1, Dr1), [-one; 3], [one; 3]);
            let iv = s.intervals.map(|i| (i.t1.to_f64(), i.t2.to_f64()));
            // The closest entry–exit pair of two different slabs, as the slab stage's band.
            (0..3).any(|a| (0..3).any(|b| a != b && edge(iv[a].0, iv[b].1)))
        }
        Shape::Cylinder(parts) => {
            let run = cylinder_robust(e1, D1, parts, T::ZERO);
            let exact = cylinder_robust(r1, Dr1, parts, <T::Reference as Real>::ZERO);
            let circle = match (run.circle, exact.circle) {
                (Some(r), Some(x)) => round_band(&r, &x),
                _ => false,
            };
            circle || edge(exact.tnear.0.to_f64(), exact.tfar.0.to_f64())
        }
        Shape::Cone(parts) => {
            let run = cone_robust(e1, D1, parts, T::ZERO);
            let exact = cone_robust(r1, Dr1, parts, <T::Reference as Real>::ZERO);
            // disc′ scales as A·h (h a squared distance, as the sphere's): the object-space
            // error δ grows it by 2(2 + √|h|)δ·A_abs.
            let a = run.A.to_f64().abs().max(f64::MIN_POSITIVE);
            let h = exact.disc.to_f64() / a;
            let grown = run.disc_bound.to_f64() / a + 2.0 * (2.0 + h.abs().sqrt()) * delta;
            let graze = h.abs() <= 2.0 * grown;
            let rim = exact
                .crossing
                .is_some_and(|(n, f)| edge(n.0.to_f64(), f.0.to_f64()));
            graze || rim
        }
    }
}

/// An ellipsoid by its world-space quadric, the form a student may write instead of
/// taking the ray into object space: `(p − c)ᵀQ(p − c) = 1` with `Q = A⁻ᵀA⁻¹` (rows
/// `q`, computed in `f64` and rounded once), so along `e + t·D` with `f = e − c`:
/// `a = DᵀQD`, `b = 2fᵀQD`, `c′ = fᵀQf − 1`, `disc = b² − 4ac′`, roots `(−b ± √disc)/2a`,
/// the nearest `t > t_min`. It is the lecture's discriminant in a stretched metric, and
/// fails where that one fails (far away, `c′` cancels) and at a flat ellipsoid, where `Q`
/// holds numbers `κ²` apart.
pub fn ellipsoid_quadric<T: Real>(
    q: &[T::V3; 3],
    c: T::V3,
    e: T::V3,
    D: T::V3,
    t_min: T,
) -> Option<T> {
    let apply = |v: T::V3| T::V3::new(q[0].dot(v), q[1].dot(v), q[2].dot(v));
    let f = e - c;
    let QD = apply(D);
    let a = D.dot(QD);
    let b = T::TWO * f.dot(QD);
    let cc = f.dot(apply(f)) - T::ONE;
    let disc = b * b - T::TWO * T::TWO * a * cc;
    // `disc < 0`, or NaN (a flat Q overflowing): no root.
    if disc < T::ZERO || disc.is_nan() {
        return None;
    }
    let root = disc.sqrt();
    let two_a = T::TWO * a;
    let (t0, t1) = ((-b - root) / two_a, (-b + root) / two_a);
    let (lo, hi) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    if lo > t_min {
        Some(lo)
    } else if hi > t_min {
        Some(hi)
    } else {
        None
    }
}

/// The rows of `Q = A⁻ᵀA⁻¹` of a placement `M` (for [`ellipsoid_quadric`]), in `f64`.
pub fn quadric_rows(M: &glam::DMat4) -> [glam::DVec3; 3] {
    let inv = glam::DMat3::from_mat4(*M).inverse();
    let q = inv.transpose() * inv;
    let t = q.transpose();
    [t.x_axis, t.y_axis, t.z_axis]
}

/// The outline of a placed object in world space, as polylines for a wireframe drawing:
/// an ellipsoid's three principal ellipses (the unit sphere's great circles under `M`),
/// an oriented box's twelve edges, a cylinder's two rims and four of its lines, a cone's
/// base rim and four lines to its apex.
pub fn outline(p: &Placed) -> Vec<Vec<glam::DVec3>> {
    use glam::DVec3;
    let m = |v: DVec3| p.matrix.transform_point3(v);
    const SEGMENTS: usize = 48;
    let circle = |f: &dyn Fn(f64, f64) -> DVec3| -> Vec<DVec3> {
        (0..=SEGMENTS)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
                m(f(a.cos(), a.sin()))
            })
            .collect()
    };
    let quarter = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];
    match p.shape {
        Shape::Sphere => vec![
            circle(&|c, s| DVec3::new(c, s, 0.0)),
            circle(&|c, s| DVec3::new(0.0, c, s)),
            circle(&|c, s| DVec3::new(s, 0.0, c)),
        ],
        Shape::Cube => crate::scene::BOX_EDGES
            .iter()
            .map(|&(a, b)| {
                let corner = |k: usize| {
                    DVec3::new(
                        if k & 1 == 0 { -1.0 } else { 1.0 },
                        if k & 2 == 0 { -1.0 } else { 1.0 },
                        if k & 4 == 0 { -1.0 } else { 1.0 },
                    )
                };
                vec![m(corner(a)), m(corner(b))]
            })
            .collect(),
        Shape::Cylinder(_) => {
            let mut lines = vec![
                circle(&|c, s| DVec3::new(c, 1.0, s)),
                circle(&|c, s| DVec3::new(c, -1.0, s)),
            ];
            lines.extend(
                quarter
                    .iter()
                    .map(|&(x, z)| vec![m(DVec3::new(x, -1.0, z)), m(DVec3::new(x, 1.0, z))]),
            );
            lines
        }
        Shape::Cone(_) => {
            let mut lines = vec![circle(&|c, s| DVec3::new(c, -1.0, s))];
            lines.extend(
                quarter
                    .iter()
                    .map(|&(x, z)| vec![m(DVec3::new(x, -1.0, z)), m(DVec3::Y)]),
            );
            lines
        }
    }
}
