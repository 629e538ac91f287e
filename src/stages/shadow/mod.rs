//! Stage `shadow`: the self-intersection problem of the next lecture's shadow rays, measured.
//!
//! A shadow ray leaves the hit point `p = e + t·D` towards a light. But `p` was rounded: it
//! lies a little off the surface, as often inside as outside, and a ray from just inside
//! hits the surface it started on. That is *shadow acne*: a lit point found in shadow. The
//! lab's patch is a fixed epsilon, `t > 0.001`, which is wrong at both ends of the scale:
//! far from the origin the rounding is larger than 0.001 (acne again), and near it an
//! occluder closer than 0.001 is skipped, so light leaks through a thin wall or between
//! touching objects (a *leak*: a point in true shadow found lit).
//!
//! The stage sends, from every pixel's hit and towards every light, the shadow ray of each
//! [`Method`] — no offset, a fixed `t_min` of 1e-3 and 1e-4, a fixed offset of 1e-4 along
//! `N`, Wächter and Binder's integer-ulp offset, and the renderer's offset derived from the
//! rounding error bound ([`crate::shading::OFFSET_ULPS`]) — and judges each against a
//! reference one precision higher ([`Real::Reference`]: `f64` for `f32`, double-double for
//! `f64`):
//!
//! ```text
//! p* = e + t*·D                 the same rounded ray met in the reference precision
//! N*, and L* = light − p*       its normal, turned to face the eye, and the way to the light
//! shadowed* = some object meets p* + s·L* at 0 < s < s_light
//!             (its own surface only beyond the reference's own rounding, REFERENCE_OWN_ULPS)
//! acne  = the method finds it blocked, the reference does not
//! leak  = the reference finds it blocked, the method does not
//! ```
//!
//! A (pixel, light) pair is judged only where the reference sees the same object, the
//! light on the same side of the surface, and the same answer when the shadow ray is moved
//! sideways by [`EDGE_ULPS`] units of its own rounding (away from a shadow's edge, where
//! the occluder's own test, not the offset, decides); the pairs left out are counted.
//!
//! Beside the scene's own pixels, the stage runs [`hard_scenes`]: the same small scene
//! moved 1e2 to 1e6 from the origin, shrunk to 1e-4 and grown to 1e4, lit at a graze, with
//! two spheres touching and a thin plate, and an ellipsoid resting on a box 1e-3 thick —
//! in `f32` and `f64`. Their table is in `shadow.json` and `docs/shadow.md`.
//!
//! The intersections are the renderer's own ([`crate::shading::blocked`] for the methods
//! that count every `t > 0`, and the same per-object functions with a least `t` for the
//! fixed `t_min`s): this stage chooses origins and counts, it intersects nothing of its own.
#![allow(non_snake_case)] // the lecture's symbols: D, N, L

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use super::camera::{Frame, ImagePlane, camera_frame};
use super::rays::direction_camera;
use super::render::{self, Accel, Kernel, RenderScene, bvh::Bvh, hit_normal};
use crate::arch::Element;
use crate::output::{Artifact, ExrOf};
use crate::precision::{Real, Vector3};
use crate::scene::{Light, LightKind, Scene, Shape};
use crate::shading::{ShadowRay, blocked, nearest_on, offset_distance, shadow_ray, spot_factor};
use crate::shapes::placed::placed_hit;
use crate::shapes::slab::{SlabRay, box_robust};
use crate::shapes::sphere::{SphereRay, sphere_hit};

mod figure;

/// A way to keep a shadow ray off the surface it leaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// From `p` itself, every `t > 0`.
    None,
    /// From `p`, along the unit `L`, only `t > 10⁻³` (the labs' epsilon).
    TMin3,
    /// From `p`, along the unit `L`, only `t > 10⁻⁴`.
    TMin4,
    /// From `p + 10⁻⁴·N`, every `t > 0`.
    Normal,
    /// From `p` moved 256 units in the last place of each coordinate along `N`
    /// (Wächter and Binder, *Ray Tracing Gems*, ch. 6; [`integer_ulps_origin`]).
    IntegerUlps,
    /// From `p + δN`, `δ` derived from the rounding error bound of `p` and of the
    /// object's own test ([`crate::shading::offset_distance`]): the renderer's.
    Derived,
}

impl Method {
    /// Every method, in the order of the tables.
    pub const ALL: [Method; 6] = [
        Method::None,
        Method::TMin3,
        Method::TMin4,
        Method::Normal,
        Method::IntegerUlps,
        Method::Derived,
    ];

    /// The method's name in `shadow.json`, `shadow.acne.exr` and `tracer report`.
    pub fn id(self) -> &'static str {
        match self {
            Method::None => "none",
            Method::TMin3 => "t_min_1e-3",
            Method::TMin4 => "t_min_1e-4",
            Method::Normal => "normal_1e-4",
            Method::IntegerUlps => "integer_ulps",
            Method::Derived => "derived",
        }
    }

    /// The method as the figures and tables print it.
    pub fn label(self) -> &'static str {
        match self {
            Method::None => "no offset: from p, t > 0",
            Method::TMin3 => "fixed t > 1e-3",
            Method::TMin4 => "fixed t > 1e-4",
            Method::Normal => "fixed offset p + 1e-4·N",
            Method::IntegerUlps => "integer ulps (Wächter–Binder)",
            Method::Derived => "derived bound p + δN (the renderer's)",
        }
    }

    /// The least `t` the method counts, along a unit direction for the fixed `t_min`s.
    fn t_min(self) -> f64 {
        match self {
            Method::TMin3 => 1e-3,
            Method::TMin4 => 1e-4,
            _ => 0.0,
        }
    }
}

/// The fixed offset along `N` of [`Method::Normal`]: 10⁻⁴, pbrt-v3's shadow epsilon.
pub const FIXED_NORMAL_OFFSET: f64 = 1e-4;

/// A hit as the renderer shades it: `p = e + t·D` rounded to the run's precision and
/// widened, the unit normal turned to face the eye, and the derived offset `δ` — the
/// same steps as the lit colour's ([`crate::shading::lit`]).
#[derive(Clone, Copy, Debug)]
pub struct ShadedHit<T: Real> {
    /// The eye.
    pub e: T::V3,
    /// The pixel's direction.
    pub D: T::V3,
    /// The hit's `t`.
    pub t: T,
    /// The object's id.
    pub id: usize,
    /// `p = e + t·D`, computed at the run's precision.
    pub p: DVec3,
    /// The unit normal facing the eye.
    pub N: DVec3,
    /// The derived offset `δ`.
    pub delta: f64,
}

impl<T: Real> ShadedHit<T> {
    /// The hit of `e + t·D` on object `id`.
    pub fn new(scene: &RenderScene<T>, e: T::V3, D: T::V3, t: T, id: usize) -> ShadedHit<T> {
        let p = (e + D * t).to_dvec3();
        let mut N = hit_normal(scene, e, D, t, id).to_dvec3();
        if N.dot(D.to_dvec3()) > 0.0 {
            N = -N;
        }
        ShadedHit {
            e,
            D,
            t,
            id,
            p,
            N,
            delta: offset_distance(scene, e, D, t, id),
        }
    }
}

/// `x` moved `k` units in the last place of precision `T` (`f32` or `f64`), away from 0
/// for `k > 0`, through its bits as an integer.
fn add_ulps<T: Real>(x: T, k: i64) -> T {
    if T::UNIT_ROUNDOFF == f64::from(f32::EPSILON) / 2.0 {
        let b = (x.to_f64() as f32).to_bits() as i64;
        T::from_f64(f64::from(f32::from_bits((b + k) as u32)))
    } else {
        let b = x.to_f64().to_bits() as i64;
        T::from_f64(f64::from_bits((b + k) as u64))
    }
}

/// Wächter and Binder's origin (*Ray Tracing Gems*, ch. 6, "A fast and robust method for
/// avoiding self-intersection"): each coordinate of `p` moved `⌊256·N_i⌋` units in its
/// last place, the way `N` points; a coordinate within 1/32 of 0, where ulps are tiny,
/// moved `N_i/65536` instead. The constants are theirs, for `f32`; for `f64` the ulps are
/// the same 256 and the near-zero step is scaled by the ratio of the unit roundoffs
/// (`2⁻²⁹`), so that it is the same multiple of an ulp at 1/32 (our adaptation).
pub fn integer_ulps_origin<T: Real>(p: T::V3, N: T::V3) -> T::V3 {
    const ORIGIN: f64 = 1.0 / 32.0;
    const INT_SCALE: f64 = 256.0;
    let float_scale = (1.0 / 65536.0) * T::UNIT_ROUNDOFF / (f64::from(f32::EPSILON) / 2.0);
    let c = |i: usize| {
        let (x, n) = (p.axis(i), N.axis(i));
        if x.to_f64().abs() < ORIGIN {
            x + T::from_f64(float_scale) * n
        } else {
            let of = (INT_SCALE * n.to_f64()) as i64;
            add_ulps(x, if x.to_f64() < 0.0 { -of } else { of })
        }
    };
    T::V3::new(c(0), c(1), c(2))
}

/// The shadow ray `method` sends from `hit` towards `light`, and the least `t` it counts;
/// `None` where no shadow ray is sent (the light behind the surface, `N·L ≤ 0`, or a spot
/// that does not reach `p`): the same for every method, decided at `p`.
pub fn method_ray<T: Real>(
    method: Method,
    hit: &ShadedHit<T>,
    light: &Light,
) -> Option<(ShadowRay, f64)> {
    let at_p = shadow_ray(hit.p, hit.N, 0.0, light)?;
    if spot_factor(light, at_p.L) == 0.0 {
        return None;
    }
    let towards = |origin: DVec3| match light.kind {
        LightKind::Point { location } | LightKind::Spot { location, .. } => {
            (location - origin, 1.0)
        }
        LightKind::Directional { direction } => (-direction, f64::INFINITY),
    };
    let ray = match method {
        Method::None => at_p,
        Method::Normal => shadow_ray(hit.p, hit.N, FIXED_NORMAL_OFFSET, light)?,
        Method::Derived => shadow_ray(hit.p, hit.N, hit.delta, light)?,
        Method::TMin3 | Method::TMin4 => {
            // Along the unit L, so that t is a distance, as the labs write it.
            let (to, t_light) = towards(hit.p);
            let length = to.length();
            let t_max = if t_light.is_finite() {
                length
            } else {
                f64::INFINITY
            };
            ShadowRay {
                origin: hit.p,
                direction: to / length,
                t_max,
                L: at_p.L,
            }
        }
        Method::IntegerUlps => {
            let o = integer_ulps_origin::<T>(T::V3::from_dvec3(hit.p), T::V3::from_dvec3(hit.N))
                .to_dvec3();
            let (direction, t_max) = towards(o);
            ShadowRay {
                origin: o,
                direction,
                t_max,
                L: at_p.L,
            }
        }
    };
    Some((ray, method.t_min()))
}

/// Whether `method`'s shadow ray is blocked: [`blocked`] itself (the renderer's) for the
/// methods that count every `t > 0`, and for a fixed `t_min` the same objects' own
/// tests with that least `t`.
pub fn method_blocked<T: Real>(scene: &RenderScene<T>, ray: &ShadowRay, t_min: f64) -> bool {
    if t_min == 0.0 {
        return blocked(scene, ray);
    }
    let (o, D) = (
        T::V3::from_dvec3(ray.origin),
        T::V3::from_dvec3(ray.direction),
    );
    let t_lo = T::from_f64(t_min);
    any_candidate(scene, o.to_dvec3(), D.to_dvec3(), ray.t_max, |id| {
        hit_after(scene, o, D, id, t_lo).is_some_and(|t| t.to_f64() < ray.t_max)
    })
}

/// Object `id`'s first hit along `o + t·D` at `t > t_lo`, by the renderer's own test for
/// its kind: the sphere's, cylinder's and cone's take the least `t`; a box's (an axis box,
/// or an oriented one in its own space) is its entry `tnear`, or its exit `tfar` when the
/// entry is not beyond `t_lo` — with `t_lo = 0`, a hit at `t = 0` counts, as the
/// renderer's boxes count their boundary as inside.
pub fn hit_after<U: Real>(
    scene: &RenderScene<U>,
    o: U::V3,
    D: U::V3,
    id: usize,
    t_lo: U,
) -> Option<U> {
    let (ns, nb) = (scene.spheres.len(), scene.boxes.len());
    if id < ns {
        let s = &scene.spheres[id];
        sphere_hit(&SphereRay::new(o, D), s.center, s.radius, t_lo)
    } else if id < ns + nb {
        let b = &scene.boxes[id - ns];
        box_after(&box_robust(&SlabRay::new(o, D), b.min, b.max), t_lo)
    } else {
        let p = &scene.placed[id - ns - nb];
        if p.shape == Shape::Cube {
            // The placed test returns the cube's t whatever t_min (a box's convention).
            let (o1, D1) = p.placement.to_object(o, D);
            let slabs = box_robust(&SlabRay::new(o1, D1), [-U::ONE; 3], [U::ONE; 3]);
            return box_after(&slabs, t_lo);
        }
        placed_hit(p, o, D, t_lo)
    }
}

/// A box's first hit beyond `t_lo` from its slabs ([`hit_after`]).
fn box_after<U: Real>(slabs: &crate::shapes::slab::Slabs<U, 3>, t_lo: U) -> Option<U> {
    match slabs.t {
        Some(t) if t > t_lo || t_lo == U::ZERO => Some(t),
        Some(_) if slabs.tfar > t_lo => Some(slabs.tfar),
        _ => None,
    }
}

std::thread_local! {
    /// A thread's walk stack for [`any_candidate`], reused ray after ray.
    static STACK: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Whether `f` is true of some object the segment `o + t·D`, `0 ≤ t ≤ t_max`, may meet:
/// those the scene's shadow BVH visits, or every object.
fn any_candidate<U: Real>(
    scene: &RenderScene<U>,
    o: DVec3,
    D: DVec3,
    t_max: f64,
    mut f: impl FnMut(usize) -> bool,
) -> bool {
    match &scene.shadow_bvh {
        Some(bvh) => STACK.with_borrow_mut(|stack| {
            bvh.along_ray_from(
                o.to_array(),
                D.to_array(),
                t_max,
                stack,
                |id| f(id as usize),
            )
        }),
        None => (0..scene.colors.len()).any(f),
    }
}

/// The reference's own-surface rule: a root on the object `p*` lies on counts only beyond
/// `2²⁰` units of the reference's roundoff times the hit's scale `S`, over the sine of
/// the angle the ray leaves at (`N*·L̂*`). `p*` lies within about `20u_R·S` of the surface
/// (the bound of [`crate::shading::OFFSET_ULPS`], in the reference precision), so a ray
/// leaving at that sine meets the surface again within `20u_R·S/sin`; 2²⁰ leaves a factor
/// 5·10⁴ for the reference's own test, and is still `2⁻³³·S` (f64) or `2⁻⁸⁴·S`
/// (double-double): no object of a scene within the coordinate cap is that thin.
pub const REFERENCE_OWN_ULPS: f64 = (1u64 << 20) as f64;

/// A pair is at a shadow's edge, and left out, when moving its shadow ray sideways by
/// `16u·S` (`u` the run's roundoff, `S` the hit's scale) changes whether another object
/// blocks it. The occluder's own test at the run's precision decides such a ray to about
/// `γ₁₆·S` (`docs/sphere.md`), not the offset; 16 is that, and below the derived offset's
/// 64, so an occluder the offset skips is still counted as a leak.
pub const EDGE_ULPS: f64 = 16.0;

/// What the reference says of one (pixel, light) pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Truth {
    /// The point sees the light.
    Lit,
    /// Some object is between the point and the light.
    Shadowed,
    /// Not judged: the reference sees another object, or no object.
    OtherObject,
    /// Not judged: the reference has the light behind the surface, or outside the spot.
    Terminator,
    /// Not judged: at a shadow's edge ([`EDGE_ULPS`]).
    Edge,
}

/// The reference's verdict on the shadow ray of the run's `hit` towards `light`.
pub fn reference_truth<T: Real>(
    reference: &RenderScene<T::Reference>,
    hit: &ShadedHit<T>,
    light: &Light,
) -> Truth {
    type R<T> = <T as Real>::Reference;
    let e = <R<T> as Real>::V3::from_dvec3(hit.e.to_dvec3());
    let D = <R<T> as Real>::V3::from_dvec3(hit.D.to_dvec3());
    let primary = ShadowRay {
        origin: hit.e.to_dvec3(),
        direction: hit.D.to_dvec3(),
        t_max: f64::INFINITY,
        L: hit.D.to_dvec3(),
    };
    let Some((t, id)) = nearest_on(reference, &primary) else {
        return Truth::OtherObject;
    };
    if id != hit.id {
        return Truth::OtherObject;
    }
    let p = e + D * t;
    let mut N = hit_normal(reference, e, D, t, id);
    if N.dot(D).to_f64() > 0.0 {
        N = -N;
    }
    let (Ls, s_max) = match light.kind {
        LightKind::Point { location } | LightKind::Spot { location, .. } => {
            (<R<T> as Real>::V3::from_dvec3(location) - p, 1.0)
        }
        LightKind::Directional { direction } => {
            (<R<T> as Real>::V3::from_dvec3(-direction), f64::INFINITY)
        }
    };
    let (Nd, Ld, pd) = (N.to_dvec3(), Ls.to_dvec3(), p.to_dvec3());
    let sine = Nd.dot(Ld.normalize());
    if sine.is_nan() || sine <= 0.0 || spot_factor(light, Ld.normalize()) == 0.0 {
        return Truth::Terminator;
    }
    // The hit's scale, the offset's without the object's term: what p's rounding and
    // an occluder's test near p depend on (not the light's distance, which would widen
    // the edge band with it and hide every leak under a far light).
    let inf = |v: DVec3| v.abs().max_element();
    let scale = inf(hit.e.to_dvec3()) + hit.t.to_f64().abs() * inf(hit.D.to_dvec3()) + inf(pd);
    let own_min = REFERENCE_OWN_ULPS * <R<T> as Real>::UNIT_ROUNDOFF * scale / sine / Ld.length();
    let others_block = |o: <R<T> as Real>::V3| {
        any_candidate(reference, o.to_dvec3(), Ld, s_max, |k| {
            k != id
                && hit_after(reference, o, Ls, k, <R<T> as Real>::ZERO)
                    .is_some_and(|s| s.to_f64() < s_max)
        })
    };
    let own = hit_after(reference, p, Ls, id, <R<T> as Real>::from_f64(own_min))
        .is_some_and(|s| s.to_f64() < s_max);
    let others = others_block(p);
    // Sideways, in two directions across the ray, each way.
    let b1 = Ld.normalize().any_orthonormal_vector();
    let b2 = Ld.normalize().cross(b1);
    let step = EDGE_ULPS * T::UNIT_ROUNDOFF * scale;
    for b in [b1, -b1, b2, -b2] {
        let moved = p + <R<T> as Real>::V3::from_dvec3(b * step);
        if others_block(moved) != others {
            return Truth::Edge;
        }
    }
    if own || others {
        Truth::Shadowed
    } else {
        Truth::Lit
    }
}

/// A method's result on the judged pairs of a scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MethodCounts {
    /// Judged pairs the method found blocked.
    pub blocked: u64,
    /// Judged pairs the reference finds lit and the method blocked.
    pub acne: u64,
    /// Judged pairs the reference finds shadowed and the method lit.
    pub leaks: u64,
}

/// A scene's (pixel, light) pairs and what became of them.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Pixels that see an object.
    pub hit_pixels: u64,
    /// (pixel, light) pairs with a shadow ray (the light in front of the surface).
    pub pairs: u64,
    /// Of those, judged against the reference.
    pub judged: u64,
    /// Of the judged, lit and shadowed by the reference.
    pub lit: u64,
    /// Shadowed by the reference.
    pub shadowed: u64,
    /// Left out: the reference sees another object.
    pub other_object: u64,
    /// Left out: the reference has the light behind the surface.
    pub terminator: u64,
    /// Left out: at a shadow's edge.
    pub edge: u64,
    /// Each method, in [`Method::ALL`]'s order.
    pub methods: Vec<(Method, MethodCounts)>,
}

impl Counts {
    fn empty() -> Counts {
        Counts {
            methods: Method::ALL
                .iter()
                .map(|&m| (m, MethodCounts::default()))
                .collect(),
            ..Counts::default()
        }
    }

    fn add(&mut self, other: &Counts) {
        self.hit_pixels += other.hit_pixels;
        self.pairs += other.pairs;
        self.judged += other.judged;
        self.lit += other.lit;
        self.shadowed += other.shadowed;
        self.other_object += other.other_object;
        self.terminator += other.terminator;
        self.edge += other.edge;
        for ((_, a), (_, b)) in self.methods.iter_mut().zip(&other.methods) {
            a.blocked += b.blocked;
            a.acne += b.acne;
            a.leaks += b.leaks;
        }
    }

    /// The counts of `method`.
    pub fn of(&self, method: Method) -> MethodCounts {
        self.methods
            .iter()
            .find(|(m, _)| *m == method)
            .map_or_else(MethodCounts::default, |(_, c)| *c)
    }

    /// As JSON: every count, and the methods by their ids.
    pub fn to_json(&self) -> serde_json::Value {
        let methods: serde_json::Map<String, serde_json::Value> = self
            .methods
            .iter()
            .map(|(m, c)| (m.id().to_string(), serde_json::json!(c)))
            .collect();
        serde_json::json!({
            "hit_pixels": self.hit_pixels,
            "pairs": self.pairs,
            "judged": self.judged,
            "lit": self.lit,
            "shadowed": self.shadowed,
            "left_out": {
                "other_object": self.other_object,
                "terminator": self.terminator,
                "edge": self.edge,
            },
            "methods": methods,
        })
    }
}

/// A pixel's verdict for one method, the worst over its lights: the acne map's colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum PixelClass {
    /// The pixel sees no object.
    Background = 0,
    /// No pair of the pixel was judged.
    LeftOut = 1,
    /// Every judged light reaches the point, and the method agrees.
    Lit = 2,
    /// Some judged light is blocked, and the method agrees on every light.
    Shadowed = 3,
    /// The method finds a light blocked that reaches the point.
    Acne = 4,
    /// The method finds a blocked light reaching the point.
    Leak = 5,
    /// Both, on different lights.
    Both = 6,
}

impl PixelClass {
    fn worst(self, other: PixelClass) -> PixelClass {
        match (self, other) {
            (PixelClass::Acne, PixelClass::Leak) | (PixelClass::Leak, PixelClass::Acne) => {
                PixelClass::Both
            }
            _ => self.max(other),
        }
    }
}

/// One pixel's hit judged: its classes, one per method, and its counts.
fn judge_pixel<T: Real>(
    scene: &RenderScene<T>,
    reference: &RenderScene<T::Reference>,
    lights: &[Light],
    hit: Option<ShadedHit<T>>,
) -> ([PixelClass; 6], Counts) {
    let mut counts = Counts::empty();
    let Some(hit) = hit else {
        return ([PixelClass::Background; 6], counts);
    };
    counts.hit_pixels = 1;
    let mut classes = [PixelClass::LeftOut; 6];
    for light in lights {
        let rays = Method::ALL.map(|m| method_ray(m, &hit, light));
        if rays[0].is_none() {
            continue;
        }
        counts.pairs += 1;
        let truth = reference_truth(reference, &hit, light);
        let shadowed = match truth {
            Truth::Lit => false,
            Truth::Shadowed => true,
            Truth::OtherObject => {
                counts.other_object += 1;
                continue;
            }
            Truth::Terminator => {
                counts.terminator += 1;
                continue;
            }
            Truth::Edge => {
                counts.edge += 1;
                continue;
            }
        };
        counts.judged += 1;
        if shadowed {
            counts.shadowed += 1;
        } else {
            counts.lit += 1;
        }
        for (k, ray) in rays.iter().enumerate() {
            let Some((ray, t_min)) = ray else { continue };
            let b = method_blocked(scene, ray, *t_min);
            let c = &mut counts.methods[k].1;
            c.blocked += u64::from(b);
            let class = match (shadowed, b) {
                (false, false) => PixelClass::Lit,
                (true, true) => PixelClass::Shadowed,
                (false, true) => {
                    c.acne += 1;
                    PixelClass::Acne
                }
                (true, false) => {
                    c.leaks += 1;
                    PixelClass::Leak
                }
            };
            classes[k] = classes[k].worst(class);
        }
    }
    (classes, counts)
}

/// Every pixel of a scene judged: per pixel its [`PixelClass`] per method and its
/// derived offset (0 on a miss), and the counts over the image, summed band by band in
/// band order (the same for any thread count).
pub struct Judged<T: Real> {
    /// Width and height.
    pub size: [u32; 2],
    /// Per pixel (row 0 the top), one class per method.
    pub classes: Vec<[PixelClass; 6]>,
    /// Per pixel, the derived offset `δ`, 0 on a miss.
    pub delta: Vec<f32>,
    /// The counts.
    pub counts: Counts,
    /// The scene at the run's precision, with its shadow BVH.
    pub flat: Arc<RenderScene<T>>,
    /// The lights judged.
    pub lights: Vec<Light>,
    /// The image plane.
    pub plane: ImagePlane<T>,
    /// The primary hits.
    pub hits: render::Hits<T>,
}

/// The lights of the stage: the scene's lights that are on, or with none, the stage's
/// own: a point light above the eye and to its right, as far above as the eye is from
/// the COI ([`default_light`]).
pub fn stage_lights(scene: &Scene, frame: &Frame) -> (Vec<Light>, bool) {
    if scene.lights.is_empty() {
        (vec![default_light(scene, frame)], true)
    } else {
        (scene.lights.clone(), false)
    }
}

/// The stage's light for a scene that has none: at `eye + d·(v + u/2)`, `d = |COI − eye|`.
pub fn default_light(scene: &Scene, frame: &Frame) -> Light {
    let c = &scene.camera;
    let d = (c.coi - c.eye).length();
    Light {
        kind: LightKind::Point {
            location: c.eye + (frame.v + frame.u * 0.5) * d,
        },
        color: DVec3::ONE,
        intensity: 1.0,
    }
}

/// Judge every pixel of `scene` at precision `T` ([`Judged`]).
pub fn judge<T: Element>(
    scene: &Scene,
    frame: &Frame,
    (kernel, accel): (Kernel, Accel),
    row_done: &(dyn Fn() + Sync),
) -> Judged<T> {
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let mut flat = RenderScene::<T>::new(scene);
    if flat.shadow_bvh.is_none() && flat.colors.len() >= render::bvh::AUTO_THRESHOLD {
        flat.shadow_bvh = Some(Arc::new(Bvh::build(&flat, plane.e)));
    }
    let bvh = (accel == Accel::Bvh).then(|| Bvh::build(&flat, plane.e));
    let hits = render::trace(&flat, &plane, kernel, bvh.as_ref(), row_done).0;
    let reference = flat.widen();
    let (lights, _) = stage_lights(scene, frame);
    let [X, Y] = scene.camera.resolution;
    let n = X as usize * Y as usize;
    let chunk = (render::BAND_ROWS * X as usize).max(1);
    let bands: Vec<(Vec<[PixelClass; 6]>, Vec<f32>, Counts)> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut counts = Counts::empty();
            let mut classes = Vec::with_capacity(chunk);
            let mut deltas = Vec::with_capacity(chunk);
            for k in c * chunk..((c + 1) * chunk).min(n) {
                let (i, j) = ((k % X as usize) as u32, Y - 1 - (k / X as usize) as u32);
                let hit = hits.hit(k).map(|(t, id)| {
                    ShadedHit::new(&flat, plane.e, direction_camera(&plane, i, j), t, id)
                });
                deltas.push(hit.map_or(0.0, |h| h.delta as f32));
                let (cl, co) = judge_pixel(&flat, &reference, &lights, hit);
                classes.push(cl);
                counts.add(&co);
            }
            (classes, deltas, counts)
        })
        .collect();
    let mut counts = Counts::empty();
    let (mut classes, mut delta) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for (cl, d, co) in bands {
        classes.extend(cl);
        delta.extend(d);
        counts.add(&co);
    }
    Judged {
        size: [X, Y],
        classes,
        delta,
        counts,
        flat: Arc::new(flat),
        lights,
        plane,
        hits,
    }
}

/// One of the stage's hard scenes ([`hard_scenes`]).
#[derive(Clone, Debug)]
pub struct HardScene {
    /// Its name in the tables.
    pub name: String,
    /// What makes it hard.
    pub description: String,
    /// The scene, as TOML.
    pub toml: String,
}

/// The scene every hard case is made of, scaled by `k` and moved by `X·(0.99, 0.5, −0.3)`
/// (0.99, so that the farthest, `X = 10⁶`, stays within the coordinate cap of 10⁶): a floor box 0.2 thick, a unit sphere resting on it, a second touching
/// the first, and a plate 10⁻⁴ thick hovering 0.5 above the floor; lit by a point light
/// above and a directional light at a graze (5.7° above the floor).
fn base_scene(k: f64, X: f64, size: u32) -> String {
    let at = |x: f64, y: f64, z: f64| {
        format!(
            "[{}, {}, {}]",
            x * k + X * 0.99,
            y * k + X * 0.5,
            z * k - X * 0.3
        )
    };
    format!(
        "shading = \"phong\"\n\
         [camera]\neye = {}\ncoi = {}\nfov_y = 50\nresolution = [{size}, {size}]\n\
         [[light]]\nkind = \"point\"\nposition = {}\n\
         [[light]]\nkind = \"directional\"\ndirection = [-1, -0.1, -0.3]\n\
         [[box]]\nmin = {}\nmax = {}\n\
         [[sphere]]\ncenter = {}\nradius = {k}\n\
         [[sphere]]\ncenter = {}\nradius = {k}\n\
         [[box]]\nmin = {}\nmax = {}\n",
        at(5.0, 5.0, 7.0),
        at(0.0, 0.6, 0.0),
        at(2.0, 7.0, 4.0),
        at(-5.0, -0.2, -5.0),
        at(5.0, 0.0, 5.0),
        at(0.0, 1.0, 0.0),
        at(2.0, 1.0, 0.0),
        at(-3.0, 0.5, 1.5),
        at(-1.0, 0.5001, 3.5),
    )
}

/// An ellipsoid (2 × 0.5 × 1) resting on a box 10⁻³ thick that lies on a floor, lit from
/// above and at a graze: the box's top is in the ellipsoid's shadow right up to where
/// they touch, and the floor in the box's.
fn ellipsoid_on_thin_box(size: u32) -> String {
    format!(
        "shading = \"phong\"\n\
         [camera]\neye = [4, 3.5, 5]\ncoi = [0, 0.3, 0]\nfov_y = 45\nresolution = [{size}, {size}]\n\
         [[light]]\nkind = \"point\"\nposition = [1, 6, 2]\n\
         [[light]]\nkind = \"directional\"\ndirection = [-1, -0.12, -0.4]\n\
         [[box]]\nmin = [-5, -0.2, -5]\nmax = [5, 0, 5]\n\
         [[box]]\nmin = [-2.5, 0, -1.5]\nmax = [2.5, 0.001, 1.5]\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = {{ scale = [2, 0.5, 1], translate = [0, 0.501, 0] }}\n"
    )
}

/// The side of the hard scenes' images: 64 pixels, 4096 pixels and about 7000 pairs each.
pub const HARD_SIZE: u32 = 64;

/// The stage's hard scenes, each at [`HARD_SIZE`]²: the base scene at the origin, moved
/// 10², 10⁴ and 10⁶ away, shrunk to 10⁻⁴ and grown to 10⁴, and the ellipsoid on a thin box.
pub fn hard_scenes() -> Vec<HardScene> {
    let s = HARD_SIZE;
    let mut out = vec![HardScene {
        name: "near".into(),
        description: "unit spheres touching each other and the floor, a plate 1e-4 thick, a grazing light; at the origin".into(),
        toml: base_scene(1.0, 0.0, s),
    }];
    for X in [1e2, 1e4, 1e6] {
        out.push(HardScene {
            name: format!("far {X:e}"),
            description: format!("the near scene moved by {X:e}·(0.99, 0.5, −0.3)"),
            toml: base_scene(1.0, X, s),
        });
    }
    out.push(HardScene {
        name: "tiny 1e-4".into(),
        description: "the near scene shrunk 1e4 times: spheres of radius 1e-4, a plate 1e-8 thick"
            .into(),
        toml: base_scene(1e-4, 0.0, s),
    });
    out.push(HardScene {
        name: "huge 1e4".into(),
        description: "the near scene grown 1e4 times: spheres of radius 1e4, a plate 1 thick"
            .into(),
        toml: base_scene(1e4, 0.0, s),
    });
    out.push(HardScene {
        name: "ellipsoid on a thin box".into(),
        description:
            "an ellipsoid resting on a box 1e-3 thick on a floor, lit from above and at a graze"
                .into(),
        toml: ellipsoid_on_thin_box(s),
    });
    out
}

/// One hard scene's counts at one precision.
pub fn hard_counts<T: Element>(h: &HardScene) -> Counts {
    judge_hard::<T>(h).counts
}

/// The hard scenes' table: each scene's counts in `f32` and `f64`.
pub fn hard_table() -> Vec<(HardScene, Counts, Counts)> {
    hard_scenes()
        .into_iter()
        .map(|h| {
            let a = hard_counts::<f32>(&h);
            let b = hard_counts::<f64>(&h);
            (h, a, b)
        })
        .collect()
}

/// The channels of `shadow.acne.exr`: each method's [`PixelClass`] (as a number, 0 to 6),
/// then the derived offset `δ`.
pub const EXR_CHANNELS: [&str; 7] = [
    "none",
    "t_min_1e-3",
    "t_min_1e-4",
    "normal_1e-4",
    "integer_ulps",
    "derived",
    "delta",
];

/// The stage entry point: `shadow.acne.png` (a map per method), `shadow.offset.png` (the
/// offset at one hit, with its error box and the spawned ray), `shadow.acne.exr` and
/// `shadow.json`. `pixel` is `--pixel`'s first pixel, if any.
pub fn run<T: Element>(
    scene: &Scene,
    frame: &Frame,
    pixel: Option<(u32, u32)>,
    kernel: (Kernel, Accel),
    row_done: &(dyn Fn() + Sync),
) -> Vec<Artifact> {
    let judged = judge::<T>(scene, frame, kernel, row_done);
    let (_, built_in) = stage_lights(scene, frame);
    let hard = hard_table();
    let case = figure::choose_case(&judged, pixel);
    let [X, Y] = judged.size;
    let numbers = serde_json::json!({
        "stage": "shadow",
        "precision": T::NAME,
        "reference": <T::Reference as Real>::NAME,
        "lights": if built_in { "the stage's own point light (the scene has none that is on)" } else { "the scene's lights that are on" },
        "light_count": judged.lights.len(),
        "methods": Method::ALL.iter().map(|m| serde_json::json!({ "id": m.id(), "label": m.label() })).collect::<Vec<_>>(),
        "edge_ulps": EDGE_ULPS,
        "reference_own_ulps": REFERENCE_OWN_ULPS,
        "scene": judged.counts.to_json(),
        "case": case.as_ref().map(figure::OffsetCase::to_json),
        "hard": hard.iter().map(|(h, a, b)| serde_json::json!({
            "name": h.name,
            "description": h.description,
            "size": [HARD_SIZE, HARD_SIZE],
            "f32": a.to_json(),
            "f64": b.to_json(),
        })).collect::<Vec<_>>(),
        "renderer": Method::Derived.id(),
    });
    let acne = figure::acne_maps(&judged);
    let offset = figure::offset_figure(case.as_ref());
    let (classes, delta) = (judged.classes, judged.delta);
    let w = X as usize;
    let exr = ExrOf::from_rows(w, Y as usize, EXR_CHANNELS.to_vec(), move |row0, out| {
        let n = out[0].len();
        for s in 0..n {
            let k = row0 * w + s;
            for (m, channel) in out.iter_mut().take(6).enumerate() {
                channel[s] = f32::from(classes[k][m] as u8);
            }
            out[6][s] = delta[k];
        }
    });
    vec![
        Artifact::figure("shadow.acne.png", acne),
        Artifact::figure("shadow.offset.png", offset),
        Artifact::exr_of("shadow.acne.exr", exr),
        Artifact::json("shadow.json", numbers),
    ]
}

/// Every shadow ray `method` sends over `judged`'s hits, one after another on this
/// thread: how many it sent and how many were blocked (for `tracer report`'s timing).
pub fn send_all<T: Real>(judged: &Judged<T>, method: Method) -> (u64, u64) {
    let [X, Y] = judged.size;
    let (mut sent, mut hit) = (0u64, 0u64);
    for k in 0..judged.hits.t.len() {
        let Some((t, id)) = judged.hits.hit(k) else {
            continue;
        };
        let (i, j) = ((k % X as usize) as u32, Y - 1 - (k / X as usize) as u32);
        let D = direction_camera(&judged.plane, i, j);
        let h = ShadedHit::new(&judged.flat, judged.plane.e, D, t, id);
        for light in &judged.lights {
            if let Some((ray, t_min)) = method_ray(method, &h, light) {
                sent += 1;
                hit += u64::from(method_blocked(&judged.flat, &ray, t_min));
            }
        }
    }
    (sent, hit)
}

/// A hard scene judged at precision `T` ([`hard_scenes`]).
pub fn judge_hard<T: Element>(h: &HardScene) -> Judged<T> {
    let scene = Scene::parse(&h.name, &h.toml).expect("a hard scene parses");
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).expect("a hard scene's camera is sound");
    let kernel = render::resolve(
        render::KernelChoice::Auto,
        render::AccelChoice::Auto,
        scene.object_count(),
    )
    .expect("auto resolves");
    judge::<T>(&scene, &frame, kernel, &|| {})
}
