//! The lecture's lighting: Phong (or Blinn–Phong) shading of a hit, with a shadow ray to
//! each light (`shading = "phong"`, `docs/shading.md`).
//!
//! For a hit at `p = e + t·D` with unit normal `N` (turned to face the eye), a view
//! vector `V = −D̂` and the object's material (`k_d` its colour, `k_a`, `k_s`, `k_e`,
//! the exponent `n`):
//!
//! ```text
//! I = k_e + I_a·k_a + Σ_lights S·I_L·(k_d·max(N·L, 0) + k_s·max(R·V, 0)ⁿ),  R = 2(N·L)N − L
//! ```
//!
//! with Blinn's half vector `H = (L + V)/|L + V|` and `max(N·H, 0)ⁿ` in place of `R·V`
//! for `blinn_phong`. `I_L` is the light's colour times its intensity (times a spot's
//! fall-off), `I_a` Inventor's ambient intensity 0.2, and `S` is 0 where the shadow ray
//! hits an object before the light, else 1.
//!
//! **The shadow ray's origin.** A ray that leaves `p` can hit the surface `p` lies on:
//! `p` was rounded, so it may lie just inside. The origin is moved off the surface along
//! `N`, by a distance derived from the rounding errors ([`offset_distance`]), to the side
//! the ray leaves by; the shadow ray then uses the same intersection functions as the
//! camera's rays, with `t > 0`.

#![allow(non_snake_case)] // The lecture's symbols: N, L, V, R, H, D.

use crate::arch::{Element, Isa};
use crate::precision::{Real, Vector3};
use crate::scene::{Light, LightKind, Material, Shading};
use crate::shapes::placed::placed_hit;
use crate::shapes::slab::{SlabRay, box_robust};
use crate::shapes::sphere::{SphereRay, T_MIN_PRIMARY, sphere_hit};
use crate::stages::render::bvh::Beam;
use crate::stages::render::{RenderScene, closest_hit, closest_hit_among};

/// Inventor's ambient intensity (`SoEnvironment`'s `ambientIntensity`, default 0.2, white):
/// the ambient term is `0.2·k_a`.
pub const AMBIENT_INTENSITY: f32 = 0.2;

/// The offset of a shadow ray's origin, in units of the run's unit roundoff `u` times the
/// size of the numbers involved ([`offset_distance`]): 64.
///
/// Why it covers the self-hit: the computed `p = e ⊕ t ⊗ D` lies within
/// `γ₂(|e| + |t||D|)` of the exact point on the computed ray (componentwise, two
/// roundings), and the computed `t` within a few units of `u` of the root, relative, so
/// `p` lies within about `4u(|e| + |t||D|)` of the surface away from grazing (at a graze
/// the error along the ray is larger, but it runs along the surface). Rounding the offset
/// origin to the run's precision moves it by `u|p|`. The shadow ray's own test of that
/// surface then decides which side of it `o` is on:
///
/// - a box face by `x₁ − o_x`, exact to `u|x₁ − o_x|`, a few `u` of the offset itself —
///   the box's size does not enter;
/// - a sphere by `c' = |o − c|² − R²`, whose error `γ₁₆(|o − c|² + R²)` is a distance
///   error of about `γ₁₆R` (`docs/sphere.md`): the radius enters;
/// - a placed object by its unit shape at `o′ = A⁻¹(o − c)`: row `i` of `A⁻¹` errs by
///   `γ₃|rowᵢ||o − c|`, and along the object normal `n′` that is
///   `γ₃|o − c|·Σ|n′ᵢ||rowᵢ|`; a world distance `δ` along `N` is `δ|A⁻ᵀn′|` there, so the
///   ratio `ρ = Σ|n′ᵢ||rowᵢ| / |A⁻ᵀn′|` (1 for a scale and a rotation, larger only for
///   a shear) times `|o − c|` enters, and the unit shape's own `γ₁₆` is `γ₁₆ / |A⁻ᵀn′|`
///   in the world.
///
/// The sum is below `20u` times `|e| + |t||D| + |p| + s`, with `s` the radius, or
/// `ρ|p − c| + 1/|A⁻ᵀn′|`, or 0; 64 leaves a factor 3 for the roundings of the offset.
/// `tests/shading.rs` tests it 10⁵ from the origin, on every kind of object, and under a
/// floor 10⁴ wide with a slab just above it.
pub const OFFSET_ULPS: f64 = 64.0;

/// The distance a shadow ray's origin is moved off the surface at the hit `p = e + t·D`
/// on object `id` ([`OFFSET_ULPS`]).
pub fn offset_distance<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    t: T,
    id: usize,
) -> f64 {
    let p = e + D * t;
    let size = object_size(scene, e, D, t, id);
    let sum = inf_norm::<T>(e) + t.to_f64().abs() * inf_norm::<T>(D) + inf_norm::<T>(p) + size;
    OFFSET_ULPS * T::UNIT_ROUNDOFF * sum
}

/// `|v|∞` in `f64`.
#[inline]
fn inf_norm<T: Real>(v: T::V3) -> f64 {
    v.to_dvec3().abs().max_element()
}

/// The object's own term of the offset at the hit ([`OFFSET_ULPS`]): a sphere's radius,
/// nothing for a box, and for a placed object `ρ|p − c| + 1/|A⁻ᵀn′|`.
#[inline(always)]
fn object_size<T: Real>(scene: &RenderScene<T>, e: T::V3, D: T::V3, t: T, id: usize) -> f64 {
    let (ns, nb) = (scene.spheres.len(), scene.boxes.len());
    if id < ns {
        scene.spheres[id].radius.to_f64()
    } else if id < ns + nb {
        0.0
    } else {
        let o = &scene.placed[id - ns - nb];
        let pl = &o.placement;
        let n1 = crate::shapes::placed::placed_object_normal(o, e, D, t).to_dvec3();
        let rows = pl.inv.map(|r| r.to_dvec3().length());
        let spread: f64 = (0..3).map(|i| n1[i].abs() * rows[i]).sum();
        let An = glam::DVec3::from_array(pl.normal.map(|r| r.to_dvec3().dot(n1))).length();
        if !(An > 0.0 && An.is_finite()) {
            // A degenerate normal (at a cone's apex): the whole condition number.
            return pl.kappa * ((e + D * t).to_dvec3() - pl.c.to_dvec3()).length() + pl.kappa;
        }
        let p_c = ((e + D * t).to_dvec3() - pl.c.to_dvec3()).length();
        spread / An * p_c + 1.0 / An
    }
}

/// Whether [`shadow_ray`] sends a ray from a hit with unit normal `N` towards a point
/// light at `p + t` — whether `N·L > 0` for `L`, `t` normalized as it computes it — where
/// the sign of `N·t` settles that without `L`'s square root and division; `None` where
/// it does not (then [`shadow_ray`] itself decides).
///
/// With `t·t` in `[2⁻²⁰⁰, 2²⁰⁰]`, `|t|` and `r = 1/|t|` are finite and positive, so `L`
/// is `t ⊗ r`. Let `S = N·t` exactly and `A = Σ|Nᵢtᵢ|`. The computed `N·t` is within
/// `γ₃A` of `S` (three products, two sums); the computed `N·L = Σ Nᵢ ⊗ (tᵢ ⊗ r)`, summed,
/// is `r(S + E)` with `|E| ≤ γ₄A` (one more rounding a term). Where the computed `|N·t|`
/// exceeds `2⁻⁴⁹ = 16u` times the computed `A` (itself within `γ₃A` of `A`), `|S| > 12uA >
/// |E|`, so the computed `N·L` has the sign of the computed `N·t` and is not 0. With
/// `A ≥ 2⁻¹⁰⁰` the value `r·|S + E| > 2⁻²⁵⁰` dwarfs any underflow (below `2⁻¹⁰⁷⁰` in
/// all, `|Nᵢ| ≤ 1`). `tests/shading.rs` checks it against [`shadow_ray`] near `N·t = 0`.
pub fn faces_point(N: glam::DVec3, t: glam::DVec3) -> Option<bool> {
    let tt = t.dot(t);
    let s = N.dot(t);
    let a = (N.x * t.x).abs() + (N.y * t.y).abs() + (N.z * t.z).abs();
    ((TWO_TO_MINUS_200..=TWO_TO_200).contains(&tt)
        && a >= TWO_TO_MINUS_100
        && s.abs() > TWO_TO_MINUS_49 * a)
        .then_some(s > 0.0)
}

/// `2ᵏ` as an `f64`, for `−1022 ≤ k ≤ 1023`.
pub const fn two_to(k: i32) -> f64 {
    f64::from_bits(((1023 + k) as u64) << 52)
}

/// The bounds of [`faces_point`] (also on lanes,
/// [`crate::stages::render::packet::TowardsPoint`]): `t·t` at least this,
pub(crate) const TWO_TO_MINUS_200: f64 = two_to(-200);
/// `t·t` at most this,
pub(crate) const TWO_TO_200: f64 = two_to(200);
/// `Σ|Nᵢtᵢ|` at least this,
pub(crate) const TWO_TO_MINUS_100: f64 = two_to(-100);
/// and `|N·t|` more than this times `Σ|Nᵢtᵢ|`.
pub(crate) const TWO_TO_MINUS_49: f64 = two_to(-49);

/// The shadow ray towards `light` from the hit `p` with outward normal `N` (facing the
/// eye) and offset `delta`: its origin, its direction (to the light itself for a point or
/// spot light, so that the light is at `t = 1`), and the unit `L` towards the light.
/// `None` when the light is behind the surface (`N·L ≤ 0`): no shadow ray is needed.
pub fn shadow_ray(p: glam::DVec3, N: glam::DVec3, delta: f64, light: &Light) -> Option<ShadowRay> {
    let to_light = match light.kind {
        LightKind::Point { location } | LightKind::Spot { location, .. } => location - p,
        LightKind::Directional { direction } => -direction,
    };
    let L = to_light.normalize_or_zero();
    if N.dot(L) <= 0.0 {
        return None;
    }
    // Off the surface, on the side the ray leaves by (`N·L > 0`: along `N`).
    let origin = p + N * delta;
    let (direction, t_max) = match light.kind {
        LightKind::Point { location } | LightKind::Spot { location, .. } => {
            (location - origin, 1.0)
        }
        LightKind::Directional { direction } => (-direction, f64::INFINITY),
    };
    Some(ShadowRay {
        origin,
        direction,
        t_max,
        L,
    })
}

/// A shadow ray ([`shadow_ray`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowRay {
    /// The offset origin `o`.
    pub origin: glam::DVec3,
    /// `D_s`: to the light (a point or spot light is at `t = 1`), or against a directional
    /// light's direction.
    pub direction: glam::DVec3,
    /// The light's `t`: 1, or `+∞` for a directional light.
    pub t_max: f64,
    /// The unit vector towards the light from the hit.
    pub L: glam::DVec3,
}

/// Whether the shadow ray is blocked: some object hit at `0 < t < t_max`, by the camera
/// rays' own intersection functions at the run's precision. With the scene's shadow BVH
/// the objects are tested in its walk's order and the walk stops at the first such hit
/// ([`crate::stages::render::bvh::Bvh::along_ray_from`]); the answer is the loop's over
/// every object, since some object hits before the light exactly when the nearest does.
pub fn blocked<T: Real>(scene: &RenderScene<T>, ray: &ShadowRay) -> bool {
    let Some(bvh) = &scene.shadow_bvh else {
        return nearest_on(scene, ray).is_some_and(|(t, _)| t.to_f64() < ray.t_max);
    };
    let (o, D) = (
        T::V3::from_dvec3(ray.origin),
        T::V3::from_dvec3(ray.direction),
    );
    walk_blocked(scene, bvh, &Probe::new(scene, o, D, ray.t_max))
}

/// [`blocked`] by the shadow BVH's one-ray walk, for a prepared ray.
fn walk_blocked<T: Real>(
    scene: &RenderScene<T>,
    bvh: &crate::stages::render::bvh::Bvh,
    probe: &Probe<T>,
) -> bool {
    let (o64, D64) = (probe.o.to_dvec3().to_array(), probe.D.to_dvec3().to_array());
    SCRATCH.with_borrow_mut(|s| {
        bvh.along_ray_from(o64, D64, probe.t_max, &mut s.stack, |id| {
            probe.blocked_by(scene, id)
        })
    })
}

/// A shadow ray at the run's precision, prepared once for the any-hit tests of many
/// objects.
struct Probe<T: Real> {
    o: T::V3,
    D: T::V3,
    t_max: f64,
    sphere: SphereRay<T>,
    /// Prepared only when the scene has boxes.
    slab: Option<SlabRay<T>>,
}

impl<T: Real> Probe<T> {
    fn new(scene: &RenderScene<T>, o: T::V3, D: T::V3, t_max: f64) -> Self {
        Probe {
            o,
            D,
            t_max,
            sphere: SphereRay::new(o, D),
            slab: (!scene.boxes.is_empty()).then(|| SlabRay::new(o, D)),
        }
    }

    /// Whether object `id` is hit before the light, by the teaching loop's own test of
    /// its kind (the body of [`closest_hit_among`]'s loop, for that one object).
    #[inline]
    fn blocked_by(&self, scene: &RenderScene<T>, id: u32) -> bool {
        let id = id as usize;
        let (ns, nb) = (scene.spheres.len(), scene.boxes.len());
        let t_min = T::from_f64(T_MIN_PRIMARY);
        let t = if id < ns {
            let s = &scene.spheres[id];
            sphere_hit(&self.sphere, s.center, s.radius, t_min)
        } else if id < ns + nb {
            let b = &scene.boxes[id - ns];
            self.slab
                .as_ref()
                .and_then(|slab| box_robust(slab, b.min, b.max).t)
        } else {
            placed_hit(&scene.placed[id - ns - nb], self.o, self.D, t_min)
        };
        t.is_some_and(|t| t.to_f64() < self.t_max)
    }
}

/// The nearest hit along a shadow ray, `(t, object id)`, at `0 < t < t_max` (at any
/// `t > 0` when `t_max` is infinite), by the camera rays' own intersection functions
/// ([`closest_hit`]) at the run's precision — over every object, or over those the
/// scene's shadow BVH visits along the segment
/// ([`crate::stages::render::bvh::Bvh::along_ray_from`]), whose nearest hit there is the
/// same.
pub fn nearest_on<T: Real>(scene: &RenderScene<T>, ray: &ShadowRay) -> Option<(T, usize)> {
    let o = T::V3::from_dvec3(ray.origin);
    let D = T::V3::from_dvec3(ray.direction);
    let hit = match &scene.shadow_bvh {
        None => closest_hit(scene, o, D),
        Some(bvh) => SCRATCH.with_borrow_mut(|s| {
            let (ids, stack) = (&mut s.ids, &mut s.stack);
            let (o64, D64) = (o.to_dvec3().to_array(), D.to_dvec3().to_array());
            ids.clear();
            bvh.along_ray_from(o64, D64, ray.t_max, stack, |id| {
                ids.push(id);
                false
            });
            ids.sort_unstable();
            let (ns, nb) = (scene.spheres.len(), scene.boxes.len());
            let kind = |lo: usize, hi: usize| {
                ids.iter()
                    .map(|&id| id as usize)
                    .filter(move |&id| (lo..hi).contains(&id))
                    .map(move |id| id - lo)
            };
            closest_hit_among(
                scene,
                o,
                D,
                kind(0, ns).map(|k| (k, &scene.spheres[k])),
                kind(ns, ns + nb).map(|k| (k, &scene.boxes[k])),
                kind(ns + nb, usize::MAX).map(|k| (k, &scene.placed[k])),
            )
        }),
    };
    hit.filter(|(t, _)| t.to_f64() < ray.t_max)
}

/// Rays a lit pass sent, by kind ([`count_rays`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    /// Shadow rays.
    pub shadow: u64,
    /// Reflected and refracted rays.
    pub secondary: u64,
    /// Of the shadow rays, those from the camera rays' hits, which blocks of pixels trace
    /// together ([`lit_block`]).
    pub primary_shadow: u64,
    /// The time those took (setting them up from the hits — the offset origins, the
    /// directions and whether the light faces the hit — then building the beams, walking
    /// them through the BVH and testing the candidates, or walking a ray alone), in
    /// nanoseconds summed over the threads: not a count, and not the same from run to run.
    pub primary_shadow_nanos: u64,
    /// Of that time, the part after the rays were set up (their origins, directions and
    /// whether the light faces the hit): building the beams, walking them and testing
    /// the candidates — what a trace of given rays costs. Nanoseconds summed over the
    /// threads.
    pub primary_shadow_trace_nanos: u64,
}

std::thread_local! {
    /// This thread's rays so far, by kind ([`count_rays`]).
    static COUNTS: std::cell::Cell<RayCounts> = const {
        std::cell::Cell::new(RayCounts {
            shadow: 0,
            secondary: 0,
            primary_shadow: 0,
            primary_shadow_nanos: 0,
            primary_shadow_trace_nanos: 0,
        })
    };
}

/// The rays `work` sends on the rayon pool's threads (a thread-local count on each, read
/// and reset on every thread of the pool before and after), with its result. Counts of
/// work, the same for any thread count (but for the time of the primary hits' shadow
/// rays).
pub fn count_rays<R>(work: impl FnOnce() -> R) -> (R, RayCounts) {
    rayon::broadcast(|_| COUNTS.set(RayCounts::default()));
    let r = work();
    let per_thread = rayon::broadcast(|_| COUNTS.replace(RayCounts::default()));
    let sum = per_thread.iter().fold(RayCounts::default(), |a, &c| a + c);
    (r, sum)
}

impl std::ops::Add for RayCounts {
    type Output = RayCounts;
    fn add(self, o: RayCounts) -> RayCounts {
        RayCounts {
            shadow: self.shadow + o.shadow,
            secondary: self.secondary + o.secondary,
            primary_shadow: self.primary_shadow + o.primary_shadow,
            primary_shadow_nanos: self.primary_shadow_nanos + o.primary_shadow_nanos,
            primary_shadow_trace_nanos: self.primary_shadow_trace_nanos
                + o.primary_shadow_trace_nanos,
        }
    }
}

/// Add `more` to this thread's counts.
fn add_counts(more: RayCounts) {
    COUNTS.with(|c| c.set(c.get() + more));
}

/// `shadow` shadow rays and `secondary` reflected or refracted rays sent.
fn counted(shadow: u64, secondary: u64) {
    add_counts(RayCounts {
        shadow,
        secondary,
        ..RayCounts::default()
    });
}

/// A thread's scratch space for the shadow rays, reused ray after ray and tile after tile.
#[derive(Default)]
struct Scratch {
    /// Candidate ids.
    ids: Vec<u32>,
    /// The BVH walk's stack.
    stack: Vec<u32>,
}

/// [`lit_block`]'s room for a beam's walk ([`LitScratch`]; the rays it walks one at a
/// time use [`Scratch`]).
#[derive(Default)]
struct BlockScratch {
    /// The beam's candidates.
    ids: Vec<u32>,
    /// The beam's walk stack.
    stack: Vec<u32>,
}

/// The fewest shadow rays towards one light a block sends together through a beam
/// ([`lit_block`]); fewer are walked one at a time. Any number gives the same colours;
/// with one ray a beam is that ray's walk with more planes to test.
const BEAM_MIN_RAYS: usize = 2;

/// A camera ray's direction `D` and its nearest hit `(t, id)`, if any.
pub type CameraHit<T> = (<T as Real>::V3, Option<(T, usize)>);

/// A thread's room for [`lit_block`], reused block after block: the block's hits and
/// their shadow rays, and one beam's walk.
pub struct LitScratch<T: Real> {
    hits: BlockHits<T>,
    beams: BlockScratch,
}

impl<T: Real> LitScratch<T> {
    /// Room for blocks of up to `pixels` pixels (more grow it).
    pub fn new(pixels: usize) -> Self {
        LitScratch {
            hits: BlockHits::with_room(pixels),
            beams: BlockScratch::default(),
        }
    }
}

/// A block's hits ([`lit_block`]), by axis for the lanes: per hit its pixel, object and
/// [`Surface`] (`p`, `N`, `V`, the camera ray's `D`, and whether it enters the solid, in
/// `f64`), the camera ray's `t`, and the object's own term of the offset; then the offset
/// `δ` and the origin `o = p + N·δ` (the same towards every light: [`shadow_ray`]'s
/// expression) in `f64` and at the run's precision; then, one light at a time, each
/// ray's direction, whether it is sent and whether it is blocked. Room for a block and
/// the lanes' padding, which repeats the last hit and sends nothing.
struct BlockHits<T: Real> {
    /// How many hits.
    n: usize,
    /// `n` rounded up to a multiple of the widest lanes.
    padded: usize,
    pixel: Vec<usize>,
    id: Vec<usize>,
    p: [Vec<f64>; 3],
    N: [Vec<f64>; 3],
    V: [Vec<f64>; 3],
    camera_D: [Vec<f64>; 3],
    entering: Vec<bool>,
    t: Vec<f64>,
    /// [`object_size`].
    size: Vec<f64>,
    delta: Vec<f64>,
    o: [Vec<f64>; 3],
    oT: [Vec<T>; 3],
    /// One light's `D_s` at the run's precision.
    D: [Vec<T>; 3],
    /// 1 where the ray towards this light is sent, else 0.
    sends: Vec<T>,
    /// 1 where it is sent and blocked, else 0.
    blocked: Vec<T>,
    /// Per hit, bit `k` set where the ray towards light `k` is blocked.
    mask: Vec<u64>,
}

impl<T: Real> BlockHits<T> {
    fn with_room(n: usize) -> Self {
        let room = n + crate::stages::render::packet::MAX_LANES;
        let f64s = || std::array::from_fn(|_| vec![0.0; room]);
        let ts = || std::array::from_fn(|_| vec![T::ZERO; room]);
        BlockHits {
            n: 0,
            padded: 0,
            pixel: vec![0; room],
            id: vec![0; room],
            p: f64s(),
            N: f64s(),
            V: f64s(),
            camera_D: f64s(),
            entering: vec![false; room],
            t: vec![0.0; room],
            size: vec![0.0; room],
            delta: vec![0.0; room],
            o: f64s(),
            oT: ts(),
            D: ts(),
            sends: vec![T::ZERO; room],
            blocked: vec![T::ZERO; room],
            mask: vec![0; room],
        }
    }

    /// Add the hit `s` of pixel `k` on object `id`, by a camera ray at `t`.
    #[inline]
    fn push(&mut self, k: usize, id: usize, t: f64, s: &Surface) {
        let r = self.n;
        self.pixel[r] = k;
        self.id[r] = id;
        for axis in 0..3 {
            self.p[axis][r] = s.p[axis];
            self.N[axis][r] = s.N[axis];
            self.V[axis][r] = s.V[axis];
            self.camera_D[axis][r] = s.D[axis];
        }
        self.entering[r] = s.entering;
        self.t[r] = t;
        self.n += 1;
    }

    /// Hit `r`'s surface.
    #[inline(always)]
    fn surface(&self, r: usize) -> Surface {
        Surface {
            p: Self::at(&self.p, r),
            N: Self::at(&self.N, r),
            V: Self::at(&self.V, r),
            D: Self::at(&self.camera_D, r),
            entering: self.entering[r],
            delta: self.delta[r],
        }
    }

    /// Fill the padding after the `n` hits with copies of the last.
    fn pad(&mut self) {
        let lanes = crate::stages::render::packet::MAX_LANES;
        let (n, m) = (self.n, self.n.div_ceil(lanes) * lanes);
        self.padded = m;
        if n == 0 {
            return;
        }
        let axes = self
            .p
            .iter_mut()
            .chain(&mut self.N)
            .chain(&mut self.camera_D);
        for v in axes.chain([&mut self.t, &mut self.size]) {
            let last = v[n - 1];
            v[n..m].fill(last);
        }
    }

    /// Hit `r`'s origin and direction at the run's precision.
    #[inline]
    fn ray(&self, r: usize) -> (T::V3, T::V3) {
        let at = |v: &[Vec<T>; 3]| T::V3::new(v[0][r], v[1][r], v[2][r]);
        (at(&self.oT), at(&self.D))
    }

    /// Row `r` of the axes `v`.
    #[inline]
    fn at(v: &[Vec<f64>; 3], r: usize) -> glam::DVec3 {
        glam::DVec3::new(v[0][r], v[1][r], v[2][r])
    }

    /// Each of the `n` hits' answer, 1 where its ray is sent and `blocked(o, D)`, one ray
    /// at a time (the teaching loop, and the rays no beam holds).
    fn test_one_at_a_time(&mut self, blocked: impl Fn(T::V3, T::V3) -> bool) {
        for r in 0..self.n {
            let (o, D) = self.ray(r);
            self.blocked[r] = flag(self.sends[r] == T::ONE && blocked(o, D));
        }
    }
}

/// 1 for yes, 0 for no, as the lanes' masks are kept.
#[inline]
fn flag<T: Real>(yes: bool) -> T {
    if yes { T::ONE } else { T::ZERO }
}

/// The lit colours of a block of neighbouring pixels whose rays from the eye `e` along
/// `D` found `hit` (the background where none), into `out` — each, bit for bit, the
/// colour [`lit`] gives the pixel alone. The block's shadow rays towards one light go
/// together: they are set up on lanes ([`crate::stages::render::packet::Offsets`], and
/// towards a point light [`crate::stages::render::packet::TowardsPoint`]), the shadow BVH
/// is walked once for their beam ([`crate::stages::render::bvh::Bvh::in_beam`]), and each
/// ray then asks only the objects the beam left whether one blocks it, by the teaching
/// loop's own tests ([`Probe::blocked_by`]) — or, given an instruction set `lanes` (the
/// packet kernel), a packet of rays at a time by the same tests on lanes
/// ([`crate::stages::render::packet::ShadowRays`]). A ray is blocked exactly when some
/// object is hit before the light, so the order of asking changes nothing. The reflected
/// and refracted rays, and their shadow rays, go one at a time.
pub fn lit_block<T: Element>(
    scene: &RenderScene<T>,
    e: T::V3,
    pixels: &[CameraHit<T>],
    lanes: Option<Isa>,
    scratch: &mut LitScratch<T>,
    out: &mut [[f32; 3]],
) {
    let LitScratch { hits: st, beams } = scratch;
    if st.pixel.len() < pixels.len() + crate::stages::render::packet::MAX_LANES {
        *st = BlockHits::with_room(pixels.len());
    }
    // The shading's surfaces.
    st.n = 0;
    for (k, &(D, hit)) in pixels.iter().enumerate() {
        if let Some((t, id)) = hit {
            let N = crate::stages::render::hit_normal(scene, e, D, t, id);
            st.push(k, id, t.to_f64(), &Surface::facing(e, D, t, N));
        }
    }
    let n = st.n;
    out.fill(scene.background);
    if n == 0 {
        return;
    }
    let start = std::time::Instant::now();
    // Each hit's offset `δ` and origin `o = p + N·δ`, on lanes.
    for r in 0..n {
        let D = T::V3::from_dvec3(BlockHits::<T>::at(&st.camera_D, r));
        st.size[r] = object_size(scene, e, D, T::from_f64(st.t[r]), st.id[r]);
    }
    st.pad();
    let m = st.padded;
    let setup_isa = lanes.unwrap_or(Isa::PORTABLE);
    let (lo, hi, nan) = {
        let [o0, o1, o2] = &mut st.o;
        let [q0, q1, q2] = &mut st.oT;
        let job = crate::stages::render::packet::Offsets {
            scale: OFFSET_ULPS * T::UNIT_ROUNDOFF,
            inf_e: inf_norm::<T>(e),
            p: [&st.p[0][..m], &st.p[1][..m], &st.p[2][..m]],
            N: [&st.N[0][..m], &st.N[1][..m], &st.N[2][..m]],
            D: [
                &st.camera_D[0][..m],
                &st.camera_D[1][..m],
                &st.camera_D[2][..m],
            ],
            t: &st.t[..m],
            size: &st.size[..m],
            delta: &mut st.delta[..m],
            o: [&mut o0[..m], &mut o1[..m], &mut o2[..m]],
            oT: [&mut q0[..m], &mut q1[..m], &mut q2[..m]],
        };
        f64::dispatch(setup_isa, job)
    };
    st.mask[..n].fill(0);
    let corners = (!nan).then(|| origin_corners::<T>(lo, hi)).flatten();
    let mut sent = 0;
    let mut traced = std::time::Duration::ZERO;
    for (index, light) in scene.lights.iter().enumerate() {
        // The rays `shadow_ray` sends (`Surface::towards` for a spot's cone), each from
        // its `o` along `D` at the run's precision.
        match light.kind {
            LightKind::Point { location } => {
                let [D0, D1, D2] = &mut st.D;
                let job = crate::stages::render::packet::TowardsPoint {
                    location: location.to_array(),
                    p: [&st.p[0][..m], &st.p[1][..m], &st.p[2][..m]],
                    N: [&st.N[0][..m], &st.N[1][..m], &st.N[2][..m]],
                    o: [&st.o[0][..m], &st.o[1][..m], &st.o[2][..m]],
                    D: [&mut D0[..m], &mut D1[..m], &mut D2[..m]],
                    sends: &mut st.sends[..m],
                };
                if f64::dispatch(setup_isa, job) {
                    // The rare hit `faces_point` leaves to `shadow_ray`.
                    for r in 0..n {
                        let (p, N) = (BlockHits::<T>::at(&st.p, r), BlockHits::<T>::at(&st.N, r));
                        if faces_point(N, location - p).is_none()
                            && shadow_ray(p, N, st.delta[r], light).is_some()
                        {
                            st.sends[r] = T::ONE;
                        }
                    }
                }
            }
            LightKind::Directional { direction } => {
                let L = (-direction).normalize_or_zero();
                let D = T::V3::from_dvec3(-direction).to_array();
                for r in 0..m {
                    // `shadow_ray`'s test as it is written: no ray at `N·L ≤ 0` (so a
                    // NaN would send one).
                    let NL = BlockHits::<T>::at(&st.N, r).dot(L);
                    st.sends[r] = flag(NL > 0.0 || NL.is_nan());
                    for (v, &d) in st.D.iter_mut().zip(&D) {
                        v[r] = d;
                    }
                }
            }
            LightKind::Spot { location, .. } => {
                for r in 0..m {
                    let ray = st.surface(r.min(n - 1)).towards(light).0;
                    st.sends[r] = flag(ray.is_some());
                    let D =
                        ray.map_or(location - BlockHits::<T>::at(&st.o, r), |ray| ray.direction);
                    let D = T::V3::from_dvec3(D).to_array();
                    for (v, &d) in st.D.iter_mut().zip(&D) {
                        v[r] = d;
                    }
                }
            }
        }
        // The padding sends nothing.
        st.sends[n..m].fill(T::ZERO);
        let count = st.sends[..n].iter().filter(|&&s| s == T::ONE).count();
        if count == 0 {
            continue;
        }
        sent += count as u64;
        let trace_start = std::time::Instant::now();
        let t_max = match light.kind {
            LightKind::Directional { .. } => f64::INFINITY,
            _ => 1.0,
        };
        let sc = &mut *beams;
        let beam = match &scene.shadow_bvh {
            None => {
                // Without a BVH, every object is a candidate: the teaching loop.
                sc.ids.clear();
                sc.ids.extend(0..scene.colors.len() as u32);
                Ok(())
            }
            Some(bvh) if count >= BEAM_MIN_RAYS => match &corners {
                Some(c) if beam_of::<T>(bvh, light, c, sc) => Ok(()),
                _ => Err(bvh),
            },
            Some(bvh) => Err(bvh),
        };
        if let Err(bvh) = beam {
            st.test_one_at_a_time(|o, D| walk_blocked(scene, bvh, &Probe::new(scene, o, D, t_max)));
        } else if sc.ids.is_empty() {
            // No candidate, no test: every ray reaches the light.
            st.blocked[..n].fill(T::ZERO);
        } else if let Some(isa) = lanes {
            let job = crate::stages::render::packet::ShadowRays {
                scene,
                o: [&st.oT[0][..m], &st.oT[1][..m], &st.oT[2][..m]],
                D: [&st.D[0][..m], &st.D[1][..m], &st.D[2][..m]],
                sends: &st.sends[..m],
                t_max: T::from_f64(t_max),
                candidates: &sc.ids,
                blocked: &mut st.blocked[..m],
            };
            T::dispatch(isa, job);
        } else {
            st.test_one_at_a_time(|o, D| {
                let probe = Probe::new(scene, o, D, t_max);
                sc.ids.iter().any(|&id| probe.blocked_by(scene, id))
            });
        }
        traced += trace_start.elapsed();
        for (mask, &b) in st.mask[..n].iter_mut().zip(&st.blocked[..n]) {
            *mask |= u64::from(b == T::ONE) << index;
        }
    }
    if sent > 0 {
        add_counts(RayCounts {
            primary_shadow: sent,
            primary_shadow_nanos: start.elapsed().as_nanos() as u64,
            primary_shadow_trace_nanos: traced.as_nanos() as u64,
            ..RayCounts::default()
        });
    }
    for r in 0..n {
        let s = st.surface(r);
        out[st.pixel[r]] = lit_steps(
            scene,
            &s,
            st.id[r],
            None,
            scene.depth,
            1.0,
            Some(st.mask[r]),
        )
        .as_vec3()
        .to_array();
    }
}

/// The corners of the box around the block's shadow-ray origins at the run's precision,
/// from the least and greatest `f64` origins `lo` and `hi` (rounding to the nearest is
/// monotonic, so the rounded origins' least and greatest are `lo` and `hi` rounded): a
/// beam through them holds every ray of the block ([`Beam::towards_point`]). `None` with
/// an origin that is not finite at the run's precision (those rays are walked one at a
/// time).
fn origin_corners<T: Real>(lo: [f64; 3], hi: [f64; 3]) -> Option<[[f64; 3]; 8]> {
    let round = |v: [f64; 3]| v.map(|x| T::from_f64(x).to_f64());
    let (lo, hi) = (round(lo), round(hi));
    if lo.iter().chain(&hi).any(|x| !x.is_finite()) {
        return None;
    }
    Some(std::array::from_fn(|c| {
        std::array::from_fn(|k| if c >> k & 1 == 0 { lo[k] } else { hi[k] })
    }))
}

/// How far the end `q = o + D` of a shadow ray towards a point light at `light` can
/// miss it (the beam's `ρ`), for any origin `o` in the box with `corners`, `o` and `D`
/// rounded to the run's precision `T`: a bound, not a measurement.
///
/// Per axis, with `o` the `f64` origin and `d = ℓ ⊖ o` its `f64` direction,
/// `|o_T + D_T − ℓ| ≤ |o_T − o| + |D_T − d| + |d − (ℓ − o)| ≤ u|o| + (u(1 + 2⁻⁵³) + 2⁻⁵³)|ℓ − o|`
/// (`u` the unit roundoff of `T`), and `|o| ≤ |o_T|/(1 − u)`, `|ℓ − o| ≤ |ℓ − o_T| + u|o|`:
/// below `(2u + 2⁻⁵²)(|o_T| + |ℓ − o_T|)(1 + 3u)`. Over the box each term is at most its
/// greatest at a corner (both are convex in `o_T`), and `√3` for the length is below the
/// factor 2 used, which also covers the `(1 + 3u)` and this bound's own rounding. Those
/// relative bounds fail only where a rounding lands among the subnormals, erring there by
/// at most half their spacing (`2⁻¹⁵⁰` in `f32`): the `2⁻¹²⁰` added covers three such.
fn rho_bound<T: Real>(light: glam::DVec3, corners: &[[f64; 3]; 8]) -> f64 {
    let (mut o, mut to_light) = (0.0f64, 0.0f64);
    for c in corners {
        for k in 0..3 {
            o = o.max(c[k].abs());
            to_light = to_light.max((light[k] - c[k]).abs());
        }
    }
    2.0 * (2.0 * T::UNIT_ROUNDOFF + two_to(-52)) * (o + to_light) + two_to(-120)
}

/// The candidates of the beam towards `light` of the block's shadow rays, whose origins
/// lie in the box with `corners`, into `sc.ids` ([`lit_block`]); false when the rays go
/// one at a time instead (a beam too wide). `T` is the run's precision, which rounds the
/// rays' directions ([`rho_bound`]).
fn beam_of<T: Real>(
    bvh: &crate::stages::render::bvh::Bvh,
    light: &Light,
    corners: &[[f64; 3]; 8],
    sc: &mut BlockScratch,
) -> bool {
    let beam = match light.kind {
        LightKind::Point { location } | LightKind::Spot { location, .. } => Beam::towards_point(
            location.to_array(),
            corners,
            rho_bound::<T>(location, corners),
        ),
        LightKind::Directional { direction } => {
            let D = T::V3::from_dvec3(-direction).to_dvec3().to_array();
            Beam::towards_direction(D, corners)
        }
    };
    let Some(beam) = beam else {
        return false;
    };
    bvh.in_beam(&beam, corners, &mut sc.ids, &mut sc.stack);
    true
}

std::thread_local! {
    /// This thread's [`Scratch`].
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// A spot light's fall-off towards `L` (unit, from the hit to the light): 0 outside its
/// cone, `cos(α)^(128·dropOffRate)` inside, as Inventor's OpenGL renderer has it; 1 for
/// other lights.
pub fn spot_factor(light: &Light, L: glam::DVec3) -> f64 {
    match light.kind {
        LightKind::Spot {
            direction,
            cut_off,
            drop_off,
            ..
        } => {
            let cos_alpha = (-L).dot(direction);
            if cos_alpha < cut_off.cos() {
                0.0
            } else {
                cos_alpha.max(0.0).powf(128.0 * drop_off)
            }
        }
        _ => 1.0,
    }
}

/// The lit colour of the hit `e + t·D` on object `id` with outward unit normal `N`, by
/// the scene's `shading` (Phong or Blinn–Phong; [`crate::shading`]).
#[inline]
pub fn lit<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    t: T,
    id: usize,
    N: T::V3,
) -> [f32; 3] {
    let s = Surface::at(scene, e, D, t, id, N);
    lit_steps(scene, &s, id, None, scene.depth, 1.0, None)
        .as_vec3()
        .to_array()
}

/// The most secondary-ray generations `--depth` may ask for: 16. Each hit may send a
/// reflected and a refracted ray, so a pixel costs up to `2^depth` rays at worst; the
/// contribution cut-off ([`CUTOFF`]) ends most paths long before (a weight of `0.5` a
/// bounce falls below it after 9).
pub const MAX_DEPTH: u32 = 16;

/// The default `--depth`: 5.
pub const DEFAULT_DEPTH: u32 = 5;

/// A secondary ray is not sent when its weight along the path (the product of the
/// reflectances and transparencies that lead to it) is below this: 1/512, a quarter of
/// an 8-bit level of `render.png` for a radiance up to 1.
pub const CUTOFF: f64 = 1.0 / 512.0;

/// The colour seen along the ray `o + t·D` (`t > 0`), `depth` generations left and
/// `weight` its share of the pixel: the lit colour of its nearest hit, or the
/// background. `trace` keeps the steps, for the `--pixel` trace.
fn colour_along<T: Real>(
    scene: &RenderScene<T>,
    o: glam::DVec3,
    D: glam::DVec3,
    depth: u32,
    weight: f64,
    trace: Option<&mut Secondary>,
) -> glam::DVec3 {
    let ray = ShadowRay {
        origin: o,
        direction: D,
        t_max: f64::INFINITY,
        L: D,
    };
    counted(0, 1);
    let hit = nearest_on(scene, &ray);
    let (oT, DT) = (T::V3::from_dvec3(o), T::V3::from_dvec3(D));
    let background = glam::DVec3::from_array(scene.background.map(f64::from));
    let Some((t, id)) = hit else {
        if let Some(s) = trace {
            s.color = background.to_array();
        }
        return background;
    };
    let N = crate::stages::render::hit_normal(scene, oT, DT, t, id);
    let at = Surface::at(scene, oT, DT, t, id, N);
    match trace {
        Some(s) => {
            let mut sub = LitTrace::default();
            let c = lit_steps(scene, &at, id, Some(&mut sub), depth, weight, None);
            sub.color = c.as_vec3().to_array();
            (s.hit, s.color, s.lit) = (Some((id, t.to_f64())), c.to_array(), Some(Box::new(sub)));
            c
        }
        None => lit_steps(scene, &at, id, None, depth, weight, None),
    }
}

/// A reflected or refracted ray in the `--pixel` trace.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Secondary {
    /// Its origin, moved `δ` off the surface (along `N` for a reflection, against it for
    /// a refraction).
    pub origin: [f64; 3],
    /// Its unit direction.
    pub direction: [f64; 3],
    /// What its colour is multiplied by: the reflectance `k_r` (plus `k_t` under total
    /// internal reflection), or the transparency `k_t`.
    pub weight: [f64; 3],
    /// The object it hit and at which `t`, or `None` (the background).
    pub hit: Option<(usize, f64)>,
    /// The colour it brought back, before the weight.
    pub color: [f64; 3],
    /// How its hit was lit, step by step.
    pub lit: Option<Box<LitTrace>>,
}

/// [`lit`], step by step, for the `--pixel` trace: the same arithmetic, each step kept.
pub fn lit_trace<T: Real>(
    scene: &RenderScene<T>,
    e: T::V3,
    D: T::V3,
    t: T,
    id: usize,
    N: T::V3,
) -> LitTrace {
    let mut trace = LitTrace::default();
    let s = Surface::at(scene, e, D, t, id, N);
    trace.color = lit_steps(scene, &s, id, Some(&mut trace), scene.depth, 1.0, None)
        .as_vec3()
        .to_array();
    trace
}

/// What [`lit_trace`] keeps: the lecture's quantities of the lit colour, in its order.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LitTrace {
    /// The hit point `p = e + t·D`.
    pub p: [f64; 3],
    /// The unit normal, turned to face the eye.
    pub N: [f64; 3],
    /// `V = −D/|D|`.
    pub V: [f64; 3],
    /// The shadow rays' offset `δ` ([`offset_distance`]).
    pub offset: f64,
    /// `k_e + 0.2·k_a`.
    pub ambient: [f64; 3],
    /// Each light that is on, in scene order.
    pub lights: Vec<LightTerm>,
    /// The reflected ray, if one was sent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflected: Option<Secondary>,
    /// The refracted ray, if one was sent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refracted: Option<Secondary>,
    /// The refracted ray would leave at more than the critical angle: its share went to
    /// the reflection.
    pub total_internal_reflection: bool,
    /// The sum, rounded to `f32`: the pixel's colour.
    pub color: [f32; 3],
}

/// One light's part of a lit colour.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LightTerm {
    /// The light's index among the scene's lights that are on.
    pub light: usize,
    /// `L`, the unit vector towards the light.
    pub L: [f64; 3],
    /// `N·L`; at or below 0 the light is behind the surface and adds nothing.
    pub N_dot_L: f64,
    /// A spot's fall-off (1 for other lights); 0 outside its cone.
    pub spot: f64,
    /// The shadow ray's origin `o = p + δN`, when one was sent.
    pub origin: Option<[f64; 3]>,
    /// Its direction: to the light (which is at `t = 1`), or against a directional
    /// light's.
    pub direction: Option<[f64; 3]>,
    /// The nearest object it hit before the light, and at which `t`; `None` when it
    /// reached the light.
    pub blocked_by: Option<(usize, f64)>,
    /// What the light adds: `I_L·(k_d·(N·L) + k_s·highlightⁿ)`, 0 when blocked.
    pub adds: [f64; 3],
}

/// Where a hit's shadow and secondary rays leave from ([`Surface::at`]).
#[derive(Clone, Copy, Debug)]
struct Surface {
    /// The hit point `p = e + t·D`.
    p: glam::DVec3,
    /// The unit normal turned to face the eye.
    N: glam::DVec3,
    /// `V = −D/|D|`.
    V: glam::DVec3,
    /// The ray's direction `D`.
    D: glam::DVec3,
    /// The ray enters the solid (its outward normal faces the ray).
    entering: bool,
    /// The rays' offset `δ` ([`offset_distance`]).
    delta: f64,
}

impl Surface {
    /// The surface where `e + t·D` hits object `id`, whose outward unit normal there is
    /// `N`.
    fn at<T: Real>(scene: &RenderScene<T>, e: T::V3, D: T::V3, t: T, id: usize, N: T::V3) -> Self {
        Surface {
            delta: offset_distance(scene, e, D, t, id),
            ..Surface::facing(e, D, t, N)
        }
    }

    /// [`Surface::at`] but for its offset `δ`, left 0 to be set.
    fn facing<T: Real>(e: T::V3, D: T::V3, t: T, N: T::V3) -> Self {
        let Dw = D.to_dvec3();
        // The normal that faces the eye (the inside of a surface seen from within).
        let N_out = N.to_dvec3();
        let Nw = if N_out.dot(Dw) > 0.0 { -N_out } else { N_out };
        Surface {
            p: (e + D * t).to_dvec3(),
            N: Nw,
            V: -Dw.normalize(),
            D: Dw,
            entering: N_out.dot(Dw) < 0.0,
            delta: 0.0,
        }
    }

    /// The shadow ray towards `light`, if one is sent (the light faces the surface and a
    /// spot's cone holds it), and a spot's fall-off (0 when none is sent).
    fn towards(&self, light: &Light) -> (Option<ShadowRay>, f64) {
        let ray = shadow_ray(self.p, self.N, self.delta, light);
        let spot = ray.map_or(0.0, |r| spot_factor(light, r.L));
        (ray.filter(|_| spot != 0.0), spot)
    }
}

/// The lit colour at the surface `s` of object `id`, step by step into `trace` if asked,
/// `depth` generations of secondary rays left and `weight` the path's share of the
/// pixel. `known` holds, bit `k` for light `k`, whether its shadow ray is blocked, when a
/// tile's beams have found it ([`lit_block`]); else each shadow ray is traced here.
#[allow(clippy::too_many_arguments)] // the hit, the trace, and the path's depth and weight
fn lit_steps<T: Real>(
    scene: &RenderScene<T>,
    s: &Surface,
    id: usize,
    mut trace: Option<&mut LitTrace>,
    depth: u32,
    weight: f64,
    known: Option<u64>,
) -> glam::DVec3 {
    let m: &Material = &scene.materials[id];
    let kd = glam::DVec3::from_array(scene.colors[id].map(f64::from));
    let ka = glam::DVec3::from_array(m.ambient.map(f64::from));
    let ks = glam::DVec3::from_array(m.specular.map(f64::from));
    let ke = glam::DVec3::from_array(m.emissive.map(f64::from));
    let n = f64::from(m.exponent());
    let Surface {
        p,
        N: Nw,
        V,
        D: Dw,
        entering,
        delta,
    } = *s;
    let mut I = ke + ka * f64::from(AMBIENT_INTENSITY);
    if let Some(tr) = trace.as_deref_mut() {
        (tr.p, tr.N, tr.V, tr.offset) = (p.to_array(), Nw.to_array(), V.to_array(), delta);
        tr.ambient = I.to_array();
    }
    for (index, light) in scene.lights.iter().enumerate() {
        let (ray, spot) = s.towards(light);
        // The trace's record of this light, filled as the steps are taken.
        let mut term = trace.is_some().then(|| {
            let L = match light.kind {
                LightKind::Point { location } | LightKind::Spot { location, .. } => {
                    (location - p).normalize_or_zero()
                }
                LightKind::Directional { direction } => -direction,
            };
            LightTerm {
                light: index,
                L: L.to_array(),
                N_dot_L: Nw.dot(L),
                spot,
                ..LightTerm::default()
            }
        });
        let Some(ray) = ray else {
            if let (Some(tr), Some(term)) = (trace.as_deref_mut(), term) {
                tr.lights.push(term);
            }
            continue;
        };
        counted(1, 0);
        let blocker = if term.is_some() {
            nearest_on(scene, &ray).map(|(t, k)| (k, t.to_f64()))
        } else {
            let is_blocked = match known {
                Some(mask) => mask >> index & 1 == 1,
                None => blocked(scene, &ray),
            };
            is_blocked.then_some((0, 0.0))
        };
        if let Some(term) = term.as_mut() {
            term.origin = Some(ray.origin.to_array());
            term.direction = Some(ray.direction.to_array());
            term.blocked_by = blocker;
        }
        if blocker.is_some() {
            if let (Some(tr), Some(term)) = (trace.as_deref_mut(), term) {
                tr.lights.push(term);
            }
            continue;
        }
        let L = ray.L;
        let NL = Nw.dot(L);
        let highlight = match scene.shading {
            Shading::BlinnPhong => {
                let H = (L + V).normalize_or_zero();
                Nw.dot(H).max(0.0)
            }
            _ => {
                let R = Nw * (2.0 * NL) - L;
                R.dot(V).max(0.0)
            }
        };
        // `0⁰ = 1`: an exponent of 0 is a highlight as wide as the lit side.
        let spec = highlight.powf(n);
        let IL = light.color * (light.intensity * spot);
        let adds = IL * (kd * NL + ks * spec);
        I += adds;
        if let (Some(tr), Some(mut term)) = (trace.as_deref_mut(), term) {
            term.adds = adds.to_array();
            tr.lights.push(term);
        }
    }
    // Whitted's secondary rays: I += k_t·I(refracted) + k_r·I(reflected).
    if depth == 0 {
        return I;
    }
    let kr = glam::DVec3::from_array(m.reflect.map(f64::from));
    let kt = f64::from(m.transparency);
    let Dn = Dw.normalize();
    let cos_i = -Nw.dot(Dn);
    let mut k_reflect = kr;
    if kt > 0.0 && weight * kt >= CUTOFF {
        // Entering the solid where the outward normal faces the ray.
        let ior = f64::from(m.ior);
        let eta = if entering { 1.0 / ior } else { ior };
        let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
        if k < 0.0 {
            k_reflect += glam::DVec3::splat(kt);
            if let Some(tr) = trace.as_deref_mut() {
                tr.total_internal_reflection = true;
            }
        } else {
            let T_dir = Dn * eta + Nw * (eta * cos_i - k.sqrt());
            let origin = p - Nw * delta;
            let mut s = trace.is_some().then(|| Secondary {
                origin: origin.to_array(),
                direction: T_dir.to_array(),
                weight: [kt; 3],
                ..Secondary::default()
            });
            I += colour_along(scene, origin, T_dir, depth - 1, weight * kt, s.as_mut()) * kt;
            if let Some(tr) = trace.as_deref_mut() {
                tr.refracted = s;
            }
        }
    }
    if k_reflect.max_element() > 0.0 && weight * k_reflect.max_element() >= CUTOFF {
        let R_dir = Dn + Nw * (2.0 * cos_i);
        let origin = p + Nw * delta;
        let mut s = trace.is_some().then(|| Secondary {
            origin: origin.to_array(),
            direction: R_dir.to_array(),
            weight: k_reflect.to_array(),
            ..Secondary::default()
        });
        let w = weight * k_reflect.max_element();
        I += colour_along(scene, origin, R_dir, depth - 1, w, s.as_mut()) * k_reflect;
        if let Some(tr) = trace {
            tr.reflected = s;
        }
    }
    I
}
