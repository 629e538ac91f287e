//! The packet kernel: the closest-hit loop of [`super::closest_hit`] on [`Lanes::WIDTH`]
//! neighbouring rays at once (4 to 16, by instruction set and precision).
//!
//! Lane `k` of every step is the scalar step of the teaching loop for pixel `k` — the same
//! operations in the same order, so every pixel gets the same bits (tested in
//! `tests/kernels.rs` against [`super::closest_hit`] on random scenes, for every
//! instruction set this CPU has). Three things make it fast without changing a bit:
//!
//! 1. **Constants hoisted.** Primary rays all start at the eye `e`, so everything of a
//!    sphere that depends only on `e` and the sphere — `f = e − c`, `c' = f·f − R²`, `|f|`,
//!    the thresholds of the far-miss shortcut — and the box planes relative to the eye,
//!    `x1 − ex` and `x2 − ex`, are computed once per render ([`PacketScene`]), by the same
//!    expressions the scalar functions evaluate per call.
//! 2. **Lanes.** The ray set-up (`D`, `a = D·D`, `D̂`, `1/D`) and each object test run on a
//!    whole packet. Branches become masks: a lane that the scalar code would send down
//!    another branch computes both and keeps the one the scalar code takes. A sphere whose
//!    far-miss shortcut holds for every lane of the packet is skipped, as the scalar code
//!    skips it ray by ray.
//! 3. **Tiles.** The image is cut into [`TILE_W`] × [`TILE_H`] tiles; with a BVH each tile
//!    walks it front to back and gets, a chunk at a time, the objects its rays can
//!    possibly hit ([`super::bvh`]), nearest first; its packets test only those, each
//!    stopping where all its lanes have a hit nearer than the next candidate can be
//!    ([`trace_packet`]), and keep their best hits between chunks; once some of a packet's
//!    rays are done, the tile's open rays are gathered into packets of their own
//!    ([`TilePackets`]). A hit replaces the best when
//!    nearer, or equally near with a lower id, so ties go to the lowest id, as in the
//!    teaching loop, whatever the order ([`keep_nearest`]).
//!
//! A miss is `t = +∞` in a lane. The teaching loop's `Some(t)` with `t < t_best` and
//! the lane's `t < best` agree: a lane with no root carries `+∞`, which is never `< best`.
#![allow(non_snake_case)] // D, R, A, B are the lecture's symbols.

use super::bvh::{Bvh, Candidate, Candidates, Frustum, TileTester, TileView};
use super::{Hits, RenderScene, TraceCost, hit_normal};
use crate::arch::{LaneJob, Lanes, Mask};
use crate::precision::{Real, Vector3};
use crate::shapes::placed::{PlacedAt, placed_hit, placed_lecture};
use crate::stages::camera::ImagePlane;
use crate::stages::rays::{offset_u, offset_v};

/// `[e(0), e(1), e(2)]` for an expression `e` of the axis `k`, written out. Not
/// `array::from_fn` or `map`: their closures are compiled as functions of their own,
/// outside the function compiled for the instruction set, and every lane operation in
/// them would become a call (measured: a third of the shading time).
macro_rules! each3 {
    ($k:ident => $e:expr) => {
        [
            {
                let $k = 0;
                $e
            },
            {
                let $k = 1;
                $e
            },
            {
                let $k = 2;
                $e
            },
        ]
    };
}

/// The most lanes of any packet (AVX-512 `f32`): the length of a packet's scratch arrays.
pub const MAX_LANES: usize = 16;

/// Tile width in pixels: a multiple of every lane count.
pub const TILE_W: usize = 32;
/// Tile height in pixels. A tile of 32 × 16 = 512 rays shares one BVH visit.
///
/// Measured (`cargo bench --bench render`'s trace of `benches/vs_mitsuba.py`'s scenes at
/// 1920×1080, `f32`, AVX-512, 2 threads, fastest of 300, tiles of 32 × 16 against 16 × 8
/// in the same session): 1000 ellipsoids and oriented boxes 3.9 against 5.6 ms, the
/// constant-density 1000 objects 2.9 against 4.9 ms, 100 spheres 1.9 against 3.8 ms,
/// 10 000 spheres 12.7 against 19.0 ms, the default scene 1.8 against 2.4 ms, the opaque
/// 100 000 objects 22.5 against 24.9 ms. A tile's walk of the BVH from its root costs the
/// same whatever the tile's size, and a wider tile's frustum keeps few more objects. 16 × 16
/// was between the two (and best, by up to 10 %, on the constant-density 100 000); 32 × 32,
/// 64 × 16 and 64 × 8 were slower than 32 × 16 on most scenes.
pub const TILE_H: usize = 16;
// `TilePackets::test` keeps a pixel's place in the tile as two bytes.
const _: () = assert!(TILE_W.is_multiple_of(MAX_LANES) && TILE_W <= 256 && TILE_H <= 256);

/// The id carried by a lane that hit nothing; `as i32` it is −1, the miss id of the
/// outputs.
const MISS: u32 = u32::MAX;

/// One sphere, as the kernel needs it for rays from the eye `e`.
#[derive(Clone, Copy, Debug)]
pub struct SphereConst<T> {
    /// `f = e − c`.
    pub f: [T; 3],
    /// `R`.
    pub R: T,
    /// `c' = f·f − R²`.
    pub c: T,
    /// `4R²`, the first test of the far-miss shortcut of [`crate::stages::sphere::sphere_hit`].
    pub four_RR: T,
    /// `(4γ₁₆)²·f·f`, its second test.
    pub g2ff: T,
    /// `|f| + R`, in the graze bound `δh = γ₁₆(R + |l|)(|f| + R + |l|)`.
    pub len_f_R: T,
}

impl<T: Real> SphereConst<T> {
    /// The constants of sphere `(center, R)` for rays from `e`, each by the expression
    /// `sphere_hit` and `sphere_stable_ray` evaluate.
    pub fn new(e: T::V3, center: T::V3, R: T) -> Self {
        let f = e - center;
        let ff = f.dot(f);
        let g = T::TWO * T::TWO * T::gamma_n(16);
        SphereConst {
            f: f.to_array(),
            R,
            c: ff - R * R,
            four_RR: T::TWO * T::TWO * R * R,
            g2ff: g * g * ff,
            len_f_R: f.length() + R,
        }
    }
}

/// A placed object as the kernel tests it. Primary rays share the eye, so the eye in
/// object space `e′ = A⁻¹(e − c)` is a constant of the object, computed by
/// [`crate::shapes::transform::Placement::to_object`]'s expression; each lane then takes
/// its `D′ = A⁻¹D` by the same dot products (rows of `A⁻¹`, `x + y + z` in that order) and
/// runs the unit shape's lanes: [`sphere_lanes`] for the unit sphere (`f = e′ − 0`, `R =
/// 1`), [`box_lanes`] for `[−1, 1]³`.
#[derive(Clone, Debug)]
pub enum PlacedConst<T: Real> {
    /// An ellipsoid: the rows of `A⁻¹` and the unit sphere's constants for `e′`.
    Sphere {
        /// Rows of `A⁻¹`.
        inv: [[T; 3]; 3],
        /// The unit sphere seen from `e′`.
        sphere: SphereConst<T>,
    },
    /// An oriented box: the rows of `A⁻¹` and the unit cube's planes relative to `e′`.
    Cube {
        /// Rows of `A⁻¹`.
        inv: [[T; 3]; 3],
        /// `±1 − e′`.
        planes: BoxConst<T>,
    },
    /// A cylinder or cone: the scalar test on each lane.
    Scalar(PlacedAt<T>),
}

impl<T: Real> PlacedConst<T> {
    /// The constants of `o` for rays from `e`.
    pub fn new(o: &PlacedAt<T>, e: T::V3) -> Self {
        let (e1, _) = o.placement.to_object(e, e);
        let inv = o.placement.inv.map(|r| r.to_array());
        let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
        match o.shape {
            crate::scene::Shape::Sphere => PlacedConst::Sphere {
                inv,
                sphere: SphereConst::new(e1, zero, T::ONE),
            },
            crate::scene::Shape::Cube => {
                let unit = crate::stages::slab3d::BoxAt {
                    min: [-T::ONE; 3],
                    max: [T::ONE; 3],
                };
                PlacedConst::Cube {
                    inv,
                    planes: BoxConst::new(e1.to_array(), &unit),
                }
            }
            _ => PlacedConst::Scalar(*o),
        }
    }
}

/// One box, as the kernel needs it for rays from `e`: its planes relative to the eye.
#[derive(Clone, Copy, Debug)]
pub struct BoxConst<T> {
    /// `x1 − ex, y1 − ey, z1 − ez`.
    pub lo_o: [T; 3],
    /// `x2 − ex, y2 − ey, z2 − ez`.
    pub hi_o: [T; 3],
}

impl<T: Real> BoxConst<T> {
    /// The planes of box `b` relative to the eye `e`, by the expression the slab
    /// functions evaluate (`x1 − ex`, …).
    pub fn new(e: [T; 3], b: &crate::stages::slab3d::BoxAt<T>) -> Self {
        BoxConst {
            lo_o: std::array::from_fn(|k| b.min[k] - e[k]),
            hi_o: std::array::from_fn(|k| b.max[k] - e[k]),
        }
    }
}

/// A sphere as a packet tests it ([`sphere_lanes`]): [`SphereConst`]'s numbers, one per
/// lane — the same in every lane for rays from the eye ([`SphereLanes::splat`]), each
/// lane's own for rays from their own origins ([`SphereLanes::from_origins`]).
#[derive(Clone, Copy)]
struct SphereLanes<L: Lanes> {
    f: [L; 3],
    R: L,
    c: L,
    four_RR: L,
    g2ff: L,
    /// `|f| + R`, or `None` where [`sphere_lanes`] computes it from `f·f` (`ff`), after its
    /// shortcuts: a square root a packet that most tests from a shadow ray's origin skip.
    len_f_R: Option<L>,
    ff: L,
}

impl<L: Lanes> SphereLanes<L> {
    /// The constants of rays from the eye, in every lane.
    #[inline(always)]
    fn splat(sc: &SphereConst<L::Elem>) -> Self {
        let s = L::splat;
        SphereLanes {
            f: each3!(k => s(sc.f[k])),
            R: s(sc.R),
            c: s(sc.c),
            four_RR: s(sc.four_RR),
            g2ff: s(sc.g2ff),
            len_f_R: Some(s(sc.len_f_R)),
            ff: s(L::Elem::ZERO),
        }
    }

    /// The sphere `(center, R)` seen from each lane's origin `o`, by
    /// [`SphereConst::new`]'s expressions lane by lane (`f = o − c`, `f·f` as
    /// `x + y + z`, `|f| = √(f·f)`).
    #[inline(always)]
    fn from_origins(o: [L; 3], center: [L::Elem; 3], R: L::Elem) -> Self {
        let s = L::splat;
        let f: [L; 3] = each3!(k => o[k] - s(center[k]));
        let ff = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
        let two = L::Elem::TWO;
        let g = two * two * L::Elem::gamma_n(16);
        SphereLanes {
            f,
            R: s(R),
            c: ff - s(R * R),
            four_RR: s(two * two * R * R),
            g2ff: s(g * g) * ff,
            len_f_R: None,
            ff,
        }
    }
}

/// A box as a packet tests it ([`box_lanes`]): its planes relative to each lane's origin.
#[derive(Clone, Copy)]
struct BoxLanes<L: Lanes> {
    lo_o: [L; 3],
    hi_o: [L; 3],
}

impl<L: Lanes> BoxLanes<L> {
    /// The planes relative to the eye, in every lane.
    #[inline(always)]
    fn splat(bc: &BoxConst<L::Elem>) -> Self {
        let s = L::splat;
        BoxLanes {
            lo_o: each3!(k => s(bc.lo_o[k])),
            hi_o: each3!(k => s(bc.hi_o[k])),
        }
    }

    /// The planes of `b` relative to each lane's origin `o`: `x1 − o_x`, … as
    /// [`BoxConst::new`] (and the slab functions) compute them.
    #[inline(always)]
    fn from_origins(o: [L; 3], b: &crate::stages::slab3d::BoxAt<L::Elem>) -> Self {
        let s = L::splat;
        BoxLanes {
            lo_o: each3!(k => s(b.min[k]) - o[k]),
            hi_o: each3!(k => s(b.max[k]) - o[k]),
        }
    }
}

/// The scene and camera of one render, prepared for the kernel.
#[derive(Clone, Debug)]
pub struct PacketScene<T: Real> {
    /// Per sphere, object id = index.
    pub spheres: Vec<SphereConst<T>>,
    /// Per box, object id = number of spheres + index.
    pub boxes: Vec<BoxConst<T>>,
    /// The placed objects, after the boxes: an ellipsoid's or oriented box's constants
    /// for the lanes, or (cylinders, cones) the object for the scalar [`placed_hit`], lane
    /// by lane (each lane's bits the teaching loop's by construction).
    pub placed: Vec<PlacedConst<T>>,
    /// The eye `e`.
    pub e: T::V3,
    /// Every object, in id order: the candidate list when there is no BVH.
    all: Vec<Candidate>,
    /// `−d·n`.
    nd: [T; 3],
    /// `u`.
    u: [T; 3],
    /// `v`.
    v: [T; 3],
    /// Column `i`'s `(i+½)·W/X − W/2`, padded past `X` with the last column's value so a
    /// packet hanging over the right edge loads valid rays (their results are dropped).
    col_a: Vec<T>,
    /// Row `j`'s `(j+½)·H/Y − H/2`.
    row_b: Vec<T>,
    /// `γ₁₆`.
    gamma16: T,
    /// `1 + 2γ₃`, the robust slab test's enlargement of `tfar`.
    widen_far: T,
    /// Image size.
    X: usize,
    /// Image size.
    Y: usize,
    /// The eye in `f64`, for frustums.
    e64: [f64; 3],
    /// Per column of tiles, its two frustum planes of constant `A`.
    planes_u: Vec<[[f64; 3]; 2]>,
    /// Per row of tiles (storage order), its two frustum planes of constant `B`.
    planes_v: Vec<[[f64; 3]; 2]>,
    /// `−d·n`, `u`, `v` in `f64` (the run's numbers, converted exactly).
    frame64: [[f64; 3]; 3],
    /// Per column of tiles, the least and greatest `A` of its columns.
    tile_a: Vec<(f64, f64)>,
    /// Per row of tiles (storage order), the least and greatest `B` of its rows.
    tile_b: Vec<(f64, f64)>,
    /// `γ₃` of the run's precision, in `f64`.
    gamma3: f64,
}

impl<T: Real> PacketScene<T> {
    /// Prepare `scene` seen through `plane`.
    pub fn new(scene: &RenderScene<T>, plane: &ImagePlane<T>) -> Self {
        let e = plane.e;
        let (X, Y) = (plane.X as usize, plane.Y as usize);
        let padded = X.div_ceil(TILE_W) * TILE_W + TILE_W;
        let col_a = (0..padded)
            .map(|i| offset_u(plane, i.min(X - 1) as u32))
            .collect();
        let eo = e.to_array();
        let wide = |v: T::V3| v.to_dvec3().to_array();
        let frame = [wide(-(plane.n * plane.d)), wide(plane.u), wide(plane.v)];
        // Storage row r holds j = Y − 1 − r.
        let b_by_row: Vec<T> = (0..Y)
            .map(|r| offset_v(plane, (Y - 1 - r) as u32))
            .collect();
        let a_by_col: Vec<T> = (0..X).map(|i| offset_u(plane, i as u32)).collect();
        let tile_a = tile_ranges(&a_by_col, TILE_W);
        let tile_b = tile_ranges(&b_by_row, TILE_H);
        let [nd, u, v] = frame;
        let objects = scene.colors.len();
        PacketScene {
            e64: wide(e),
            planes_u: tile_a
                .iter()
                .map(|&a| Frustum::planes_u(nd, u, v, a))
                .collect(),
            planes_v: tile_b
                .iter()
                .map(|&b| Frustum::planes_v(nd, u, v, b))
                .collect(),
            frame64: frame,
            tile_a,
            tile_b,
            gamma3: T::gamma_n(3).to_f64(),
            all: (0..objects as u32)
                .map(|id| Candidate { t_min: 0.0, id })
                .collect(),
            spheres: scene
                .spheres
                .iter()
                .map(|s| SphereConst::new(e, s.center, s.radius))
                .collect(),
            boxes: scene.boxes.iter().map(|b| BoxConst::new(eo, b)).collect(),
            placed: scene
                .placed
                .iter()
                .map(|o| PlacedConst::new(o, e))
                .collect(),
            e,
            nd: (-(plane.n * plane.d)).to_array(),
            u: plane.u.to_array(),
            v: plane.v.to_array(),
            col_a,
            row_b: (0..Y).map(|j| offset_v(plane, j as u32)).collect(),
            gamma16: T::gamma_n(16),
            widen_far: T::ONE + T::TWO * T::gamma_n(3),
            X,
            Y,
        }
    }

    /// The frustum of the tile whose first column is `x0` and first storage row `row0`
    /// (both multiples of the tile size): the pyramid from the eye through its pixel
    /// centres.
    pub fn tile_frustum(&self, x0: usize, row0: usize) -> Frustum {
        Frustum::of_planes(
            self.e64,
            self.planes_u[x0 / TILE_W],
            self.planes_v[row0 / TILE_H],
        )
    }

    /// What the BVH's visit of that tile needs to know of its rays ([`TileView`]).
    ///
    /// `|D|` is bounded at the tile's corners: the exact `|−d·n + u·A + v·B|` is convex
    /// in `(A, B)`, so greatest at a corner, and the kernel's computed `D` (two products
    /// and two sums a component) is within `γ₃(|d·n| + |A||u| + |B||v|)` of it, also
    /// greatest at a corner; the sum, evaluated in `f64`, is raised by `2⁻⁴⁸` to cover
    /// its own roundings.
    pub fn tile_view(&self, x0: usize, row0: usize) -> TileView {
        let [nd, u, v] = self.frame64;
        let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let (a, b) = (self.tile_a[x0 / TILE_W], self.tile_b[row0 / TILE_H]);
        let mut d_max: f64 = 0.0;
        for A in [a.0, a.1] {
            for B in [b.0, b.1] {
                let D: [f64; 3] = std::array::from_fn(|k| nd[k] + u[k] * A + v[k] * B);
                let slack = self.gamma3 * (norm(nd) + A.abs() * norm(u) + B.abs() * norm(v));
                d_max = d_max.max(norm(D) + slack);
            }
        }
        let centre: [f64; 3] =
            std::array::from_fn(|k| nd[k] + u[k] * 0.5 * (a.0 + a.1) + v[k] * 0.5 * (b.0 + b.1));
        TileView {
            frustum: self.tile_frustum(x0, row0),
            d_max: d_max * (1.0 + 1.0 / (1u64 << 48) as f64),
            ahead: centre.map(|x| x >= 0.0),
        }
    }
}

/// The least and greatest of each run of `step` offsets (a tile's columns or rows).
fn tile_ranges<T: Real>(offsets: &[T], step: usize) -> Vec<(f64, f64)> {
    offsets
        .chunks(step)
        .map(|tile| {
            tile.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x.to_f64()), hi.max(x.to_f64()))
                })
        })
        .collect()
}

/// Closest hits of one packet: the rays `e + t·D` with `D = −d·n + u·A + v·B` (lane `k`
/// has offsets `A[k]`, `B[k]`), against `candidates` (nearest first, [`Candidates`]).
/// Returns each lane's `t` (`+∞` on a miss), object id ([`Lanes::splat_id`] bits,
/// `u32::MAX` on a miss), and the number of candidates tested.
///
/// **Early exit.** Once every lane has a hit nearer than a candidate's `t_min`, that
/// candidate, and every one after it, can only give hits farther than the lane's best,
/// which [`keep_nearest`] would not keep: the walk stops there. The result is what the
/// whole list gives, so the same as testing every object.
///
/// `best` and `best_id` are the lanes' best hits so far (`+∞` and [`Lanes::splat_id`]
/// of `u32::MAX` before any): a BVH walk hands a tile's candidates over in chunks.
#[inline(always)]
pub fn trace_packet<L: Lanes>(
    ps: &PacketScene<L::Elem>,
    A: L,
    B: L,
    candidates: &[Candidate],
    mut best: L,
    mut best_id: L,
) -> (L, L, usize) {
    let s = L::splat;
    let (zero, inf) = (s(L::Elem::ZERO), s(L::Elem::INFINITY));
    // The ray, camera-space form: D = −d·n + u·A + v·B (stage rays).
    let D: [L; 3] = each3!(k => s(ps.nd[k]) + s(ps.u[k]) * A + s(ps.v[k]) * B);
    // SphereRay::new: a = D·D, D̂ = D·(1/√a). A square root and a division a packet,
    // only where there are spheres to test (placed ones take their own D′).
    let a = D[0] * D[0] + D[1] * D[1] + D[2] * D[2];
    let D_hat = if ps.spheres.is_empty() {
        D
    } else {
        let inv_len = s(L::Elem::ONE) / a.sqrt();
        each3!(k => D[k] * inv_len)
    };
    // SlabRay::new: 1/D per axis (±∞ for D = ±0); the near plane by the sign of 1/D.
    // Three divisions a packet, only where there are boxes to test.
    let inv = if ps.boxes.is_empty() {
        D
    } else {
        each3!(k => s(L::Elem::ONE) / D[k])
    };
    let flip = each3!(k => inv[k].sign_negative());
    let first_box = ps.spheres.len() as u32;
    let first_placed = first_box + ps.boxes.len() as u32;
    let mut tested = 0;
    for c in candidates {
        // `t_min` rounded down to the lanes' precision: `t_min·(1 − 2u)` rounded to
        // nearest is at most `t_min·(1 − 2u)(1 + u) < t_min` (`u` the unit roundoff).
        let t_min = s(L::Elem::from_f64(
            c.t_min * (1.0 - 2.0 * L::Elem::UNIT_ROUNDOFF),
        ));
        if !t_min.le(best).any() {
            break;
        }
        tested += 1;
        let t = if c.id < first_box {
            let sphere = SphereLanes::splat(&ps.spheres[c.id as usize]);
            sphere_lanes(&sphere, ps.gamma16, D, a, D_hat)
        } else if c.id < first_placed {
            let b = &ps.boxes[(c.id - first_box) as usize];
            box_lanes(&BoxLanes::splat(b), ps.widen_far, inv, flip, zero, inf)
        } else {
            placed_lanes(ps, &ps.placed[(c.id - first_placed) as usize], D, zero, inf)
        };
        keep_nearest(t, c.id, &mut best, &mut best_id);
    }
    (best, best_id, tested)
}

/// A block's hits' offset origins, on `f64` lanes ([`crate::shading::lit_block`]): the
/// offset `δ` by [`crate::shading::offset_distance`]'s expression,
/// `64u·(|e|∞ + |t|·|D|∞ + |p|∞ + s)`, and `o = p + N·δ`, in `f64` and rounded to the run's
/// precision `T` — lane by lane the operations the scalar code does, in its order — and
/// the box around the origins.
pub struct Offsets<'a, T: Real> {
    /// `64u` (`OFFSET_ULPS` times the run's unit roundoff).
    pub scale: f64,
    /// `|e|∞`.
    pub inf_e: f64,
    /// The hits `p`, by axis: a multiple of [`MAX_LANES`] of them (padding included).
    pub p: [&'a [f64]; 3],
    /// Their unit normals `N` (facing the eye), by axis, as `p`.
    pub N: [&'a [f64]; 3],
    /// The camera rays' directions `D`, by axis, as `p`.
    pub D: [&'a [f64]; 3],
    /// The hits' `t`, as `p`.
    pub t: &'a [f64],
    /// The objects' own terms `s` of the offset, as `p`.
    pub size: &'a [f64],
    /// Out: `δ`, as `p`.
    pub delta: &'a mut [f64],
    /// Out: `o`, by axis, as `p`.
    pub o: [&'a mut [f64]; 3],
    /// Out: `o` at the run's precision, by axis, as `p`.
    pub oT: [&'a mut [T]; 3],
}

impl<T: Real> LaneJob<f64> for Offsets<'_, T> {
    /// The box around the origins `o`, in `f64`: its least and greatest corner, and
    /// whether some `o` is NaN (then the box means nothing).
    type Output = ([f64; 3], [f64; 3], bool);

    /// `|v|∞` as glam's `abs().max_element()`: `max(max(|x|, |y|), |z|)` with `max(a, b)`
    /// `a` where `a > b`, else `b`.
    #[inline(always)]
    fn run<L: Lanes<Elem = f64>>(self) -> ([f64; 3], [f64; 3], bool) {
        let Offsets {
            scale,
            inf_e,
            p,
            N,
            D,
            t,
            size,
            delta,
            o,
            oT,
        } = self;
        let s = L::splat;
        let w = L::WIDTH;
        let mut lanes = [0.0; MAX_LANES];
        let mut lo = [s(f64::INFINITY); 3];
        let mut hi = [s(f64::NEG_INFINITY); 3];
        let mut nan = lo[0].lt(lo[0]);
        for c in 0..delta.len() / w {
            let r = c * w;
            let pl: [L; 3] = each3!(k => L::load(&p[k][r..r + w]));
            let Dl: [L; 3] = each3!(k => L::load(&D[k][r..r + w]));
            let sum = s(inf_e)
                + abs_lanes(L::load(&t[r..r + w])) * inf_norm_lanes(Dl)
                + inf_norm_lanes(pl)
                + L::load(&size[r..r + w]);
            let d = s(scale) * sum;
            d.store(&mut delta[r..r + w]);
            for k in 0..3 {
                let ok = pl[k] + L::load(&N[k][r..r + w]) * d;
                nan = nan | ok.is_nan();
                (lo[k], hi[k]) = (lo[k].min(ok), hi[k].max(ok));
                ok.store(&mut o[k][r..r + w]);
                ok.store(&mut lanes);
                for (x, &y) in oT[k][r..r + w].iter_mut().zip(&lanes) {
                    *x = T::from_f64(y);
                }
            }
        }
        let reduce = |v: [L; 3], keep: fn(f64, f64) -> f64| {
            let mut out = [0.0; 3];
            for k in 0..3 {
                let mut x = [0.0; MAX_LANES];
                v[k].store(&mut x);
                out[k] = x[..w].iter().copied().reduce(keep).unwrap_or(0.0);
            }
            out
        };
        (reduce(lo, f64::min), reduce(hi, f64::max), nan.any())
    }
}

/// `|v|∞` on every lane, as glam's `abs().max_element()` ([`Offsets`]).
#[inline(always)]
fn inf_norm_lanes<L: Lanes>(v: [L; 3]) -> L {
    let a = each3!(k => abs_lanes(v[k]));
    let xy = L::select(a[0].gt(a[1]), a[0], a[1]);
    L::select(xy.gt(a[2]), xy, a[2])
}

/// A block's shadow rays towards one point light, set up on `f64` lanes
/// ([`crate::shading::lit_block`]): from each hit `p` with normal `N` and offset origin
/// `o`, whether the light faces the hit, by [`crate::shading::faces_point`] of `N` and
/// `ℓ − p` (its expressions lane by lane), and the direction `ℓ − o` rounded to the
/// run's precision `T`, as [`crate::shading::shadow_ray`] and the one-ray test compute
/// them.
pub struct TowardsPoint<'a, T: Real> {
    /// The light's position `ℓ`.
    pub location: [f64; 3],
    /// The hits `p`, by axis: a multiple of [`MAX_LANES`] of them (padding included).
    pub p: [&'a [f64]; 3],
    /// Their unit normals `N` (facing the eye), by axis, as `p`.
    pub N: [&'a [f64]; 3],
    /// The offset origins `o`, by axis, as `p`.
    pub o: [&'a [f64]; 3],
    /// Out: `ℓ − o` at the run's precision, by axis, as `p`.
    pub D: [&'a mut [T]; 3],
    /// Out, per hit: 1 where `faces_point` says the light faces it, else 0 (where it says
    /// it does not, or leaves that to [`crate::shading::shadow_ray`]).
    pub sends: &'a mut [T],
}

impl<T: Real> LaneJob<f64> for TowardsPoint<'_, T> {
    /// Whether `faces_point` left some hit undecided.
    type Output = bool;

    /// `t = ℓ − p`, `t·t`, `N·t` and `Σ|Nᵢtᵢ|` as `faces_point` evaluates them (glam's
    /// `dot` is `(x + y) + z`), its three bounds, and `ℓ − o`, a packet of hits at a time.
    #[inline(always)]
    fn run<L: Lanes<Elem = f64>>(self) -> bool {
        use crate::shading::{TWO_TO_200, TWO_TO_MINUS_49, TWO_TO_MINUS_100, TWO_TO_MINUS_200};
        let TowardsPoint {
            location,
            p,
            N,
            o,
            D,
            sends,
        } = self;
        let s = L::splat;
        let l: [L; 3] = each3!(k => s(location[k]));
        let (zero, one) = (s(0.0), s(1.0));
        let mut undecided = zero.lt(zero);
        let w = L::WIDTH;
        let mut lanes = [0.0; MAX_LANES];
        for c in 0..sends.len() / w {
            let start = c * w;
            let pl: [L; 3] = each3!(k => L::load(&p[k][start..start + w]));
            let Nl: [L; 3] = each3!(k => L::load(&N[k][start..start + w]));
            let t: [L; 3] = each3!(k => l[k] - pl[k]);
            let tt = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
            let Nt: [L; 3] = each3!(k => Nl[k] * t[k]);
            let st = Nt[0] + Nt[1] + Nt[2];
            let a = abs_lanes(Nt[0]) + abs_lanes(Nt[1]) + abs_lanes(Nt[2]);
            let decided = s(TWO_TO_MINUS_200).le(tt)
                & tt.le(s(TWO_TO_200))
                & s(TWO_TO_MINUS_100).le(a)
                & abs_lanes(st).gt(s(TWO_TO_MINUS_49) * a);
            undecided = undecided | !decided;
            L::select(decided & st.gt(zero), one, zero).store(&mut lanes);
            for (x, &y) in sends[start..start + w].iter_mut().zip(&lanes) {
                *x = T::from_f64(y);
            }
            for k in 0..3 {
                (l[k] - L::load(&o[k][start..start + w])).store(&mut lanes);
                for (x, &y) in D[k][start..start + w].iter_mut().zip(&lanes) {
                    *x = T::from_f64(y);
                }
            }
        }
        undecided.any()
    }
}

/// `|x|` on every lane: the sign bit cleared (of `−x` where it is set), as `f64::abs`.
#[inline(always)]
fn abs_lanes<L: Lanes>(x: L) -> L {
    L::select(x.sign_negative(), -x, x)
}

/// A block's shadow rays towards one light, for the lanes ([`ShadowRays::run`]): each
/// ray's origin and direction at the run's precision, by axis, whether it is sent, and
/// the objects the block's beam left ([`crate::shading::lit_block`]).
pub struct ShadowRays<'a, T: Real> {
    /// The scene.
    pub scene: &'a RenderScene<T>,
    /// The origins `o`, by axis: as many as `sends`, a multiple of [`MAX_LANES`].
    pub o: [&'a [T]; 3],
    /// The directions `D_s`, by axis, as `o`.
    pub D: [&'a [T]; 3],
    /// Per ray, 1 where it is sent, 0 where it is not (the light behind the hit, or the
    /// padding): those lanes are not asked, and their answers are 0.
    pub sends: &'a [T],
    /// The light's `t`: 1, or `+∞` for a directional light.
    pub t_max: T,
    /// The objects to ask, by id.
    pub candidates: &'a [u32],
    /// Out, as `sends`: 1 where the ray is sent and one of the candidates is hit at
    /// `0 < t < t_max`, else 0.
    pub blocked: &'a mut [T],
}

// The lanes' nearest root is the first root `> 0`: the scalar tests' `t_min`.
const _: () = assert!(crate::stages::sphere::T_MIN_PRIMARY == 0.0);

impl<T: Real> LaneJob<T> for ShadowRays<'_, T> {
    type Output = ();

    /// Every sent ray's answer, a packet at a time: the ray set-up of [`SphereRay`] and
    /// [`SlabRay`] on the lanes (only for the kinds among the candidates), then each
    /// candidate's test — [`sphere_lanes`] and [`box_lanes`] with each lane's own origin,
    /// [`placed_hit`] lane by lane — until every sent lane of the packet is blocked. Lane
    /// `k` computes what [`crate::shading`]'s one-ray test computes for ray `k`, operation
    /// for operation, so each answer is the teaching loop's (tested in `tests/shading.rs`).
    ///
    /// [`SphereRay`]: crate::shapes::sphere::SphereRay
    /// [`SlabRay`]: crate::shapes::slab::SlabRay
    #[inline(always)]
    fn run<L: Lanes<Elem = T>>(self) {
        let ShadowRays {
            scene,
            o,
            D,
            sends,
            t_max,
            candidates,
            blocked,
        } = self;
        let s = L::splat;
        let (zero, half, one, inf) = (s(T::ZERO), s(T::HALF), s(T::ONE), s(T::INFINITY));
        let (ns, nb) = (scene.spheres.len() as u32, scene.boxes.len() as u32);
        let spheres = candidates.iter().any(|&id| id < ns);
        let boxes = candidates.iter().any(|&id| (ns..ns + nb).contains(&id));
        let placed = candidates.iter().any(|&id| id >= ns + nb);
        let gamma16 = T::gamma_n(16);
        let widen_far = T::ONE + T::TWO * T::gamma_n(3);
        let t_max = s(t_max);
        for start in (0..blocked.len()).step_by(L::WIDTH) {
            let sent = L::load(&sends[start..]).gt(half);
            if !sent.any() {
                zero.store(&mut blocked[start..]);
                continue;
            }
            let ol: [L; 3] = each3!(k => L::load(&o[k][start..]));
            let Dl: [L; 3] = each3!(k => L::load(&D[k][start..]));
            // SphereRay::new: a = D·D, D̂ = D·(1/√a); SlabRay::new: 1/D.
            let a = Dl[0] * Dl[0] + Dl[1] * Dl[1] + Dl[2] * Dl[2];
            let D_hat = if spheres {
                let inv_len = one / a.sqrt();
                each3!(k => Dl[k] * inv_len)
            } else {
                Dl
            };
            let inv = if boxes { each3!(k => one / Dl[k]) } else { Dl };
            let flip = each3!(k => inv[k].sign_negative());
            // A lane not sent counts as done.
            let mut done = !sent;
            // The spheres and boxes, then the placed objects: in a loop of their own, the
            // per-lane work of theirs is not set up for packets that never get to them.
            for &id in candidates {
                let t = if id < ns {
                    let sp = &scene.spheres[id as usize];
                    let sl = SphereLanes::from_origins(ol, sp.center.to_array(), sp.radius);
                    sphere_lanes(&sl, gamma16, Dl, a, D_hat)
                } else if id < ns + nb {
                    let bl = BoxLanes::from_origins(ol, &scene.boxes[(id - ns) as usize]);
                    box_lanes(&bl, widen_far, inv, flip, zero, inf)
                } else {
                    continue;
                };
                done = done | t.lt(t_max);
                if !(!done).any() {
                    break;
                }
            }
            if placed && (!done).any() {
                for &id in candidates.iter().filter(|&&id| id >= ns + nb) {
                    let o = &scene.placed[(id - ns - nb) as usize];
                    done = done | placed_from_origins(o, ol, Dl).lt(t_max);
                    if !(!done).any() {
                        break;
                    }
                }
            }
            L::select(done & sent, one, zero).store(&mut blocked[start..]);
        }
    }
}

/// [`placed_hit`] of each lane's ray from its own origin, `+∞` where it returns none.
#[inline(always)]
fn placed_from_origins<L: Lanes>(o: &PlacedAt<L::Elem>, ol: [L; 3], Dl: [L; 3]) -> L {
    let mut v = [[L::Elem::ZERO; MAX_LANES]; 6];
    for k in 0..3 {
        ol[k].store(&mut v[k]);
        Dl[k].store(&mut v[3 + k]);
    }
    let t_min = L::Elem::from_f64(crate::stages::sphere::T_MIN_PRIMARY);
    let mut t = [L::Elem::INFINITY; MAX_LANES];
    for lane in 0..L::WIDTH {
        let at = |k: usize| <L::Elem as Real>::V3::new(v[k][lane], v[k + 1][lane], v[k + 2][lane]);
        if let Some(x) = placed_hit(o, at(0), at(3), t_min) {
            t[lane] = x;
        }
    }
    L::load(&t)
}

/// [`placed_hit`] on every lane (the [`PlacedConst`] docs).
#[inline(always)]
fn placed_lanes<L: Lanes>(
    ps: &PacketScene<L::Elem>,
    o: &PlacedConst<L::Elem>,
    D: [L; 3],
    zero: L,
    inf: L,
) -> L {
    let s = L::splat;
    match o {
        PlacedConst::Sphere { inv, sphere } => {
            let D1 = to_object_lanes(inv, D);
            // SphereRay::new of (e′, D′).
            let a = D1[0] * D1[0] + D1[1] * D1[1] + D1[2] * D1[2];
            let inv_len = s(L::Elem::ONE) / a.sqrt();
            let D_hat = each3!(k => D1[k] * inv_len);
            sphere_lanes(&SphereLanes::splat(sphere), ps.gamma16, D1, a, D_hat)
        }
        PlacedConst::Cube { inv, planes } => {
            let D1 = to_object_lanes(inv, D);
            let inv_D = each3!(k => s(L::Elem::ONE) / D1[k]);
            let flip = each3!(k => inv_D[k].sign_negative());
            box_lanes(
                &BoxLanes::splat(planes),
                ps.widen_far,
                inv_D,
                flip,
                zero,
                inf,
            )
        }
        PlacedConst::Scalar(o) => {
            let t_min = L::Elem::from_f64(crate::stages::sphere::T_MIN_PRIMARY);
            lane_by_lane(D, |Dl| placed_hit(o, ps.e, Dl, t_min))
        }
    }
}

/// `D′ = A⁻¹D` on every lane: each row's dot product, `x + y + z` in that order, as
/// [`crate::shapes::transform::Placement::to_object`] computes it. A function, not a
/// closure: a closure does not inherit the SIMD target features of the function it is
/// written in, so its vector operations were calls (measured with `perf`: 17 % of a
/// render of 1000 ellipsoids and oriented boxes in `_mm512_mul_ps` alone).
#[inline(always)]
fn to_object_lanes<L: Lanes>(inv: &[[L::Elem; 3]; 3], D: [L; 3]) -> [L; 3] {
    let s = L::splat;
    each3!(k => s(inv[k][0]) * D[0] + s(inv[k][1]) * D[1] + s(inv[k][2]) * D[2])
}

/// A scalar intersection `hit` of each lane's ray direction, `+∞` where it returns none:
/// for the placed objects, whose object-space rays differ per object and per lane (the
/// scalar function *is* the lane's computation, so the bits are the teaching loop's).
#[inline(always)]
fn lane_by_lane<L: Lanes>(D: [L; 3], hit: impl Fn(<L::Elem as Real>::V3) -> Option<L::Elem>) -> L {
    let mut d = [[L::Elem::ZERO; MAX_LANES]; 3];
    for k in 0..3 {
        D[k].store(&mut d[k]);
    }
    let mut t = [L::Elem::INFINITY; MAX_LANES];
    for lane in 0..L::WIDTH {
        if let Some(x) = hit(<L::Elem as Real>::V3::new(
            d[0][lane], d[1][lane], d[2][lane],
        )) {
            t[lane] = x;
        }
    }
    L::load(&t)
}

/// Keep, lane by lane, the nearer of the best so far and object `id`'s `t`: nearer by
/// `t`, and at an equal `t` the lower id — the teaching loop's winner, whatever order the
/// objects come in (it tests them in id order and keeps a strictly nearer one, so of equal
/// `t`s the first, the lowest id, stays).
#[inline(always)]
fn keep_nearest<L: Lanes>(t: L, id: u32, best: &mut L, best_id: &mut L) {
    let mut take = t.lt(*best);
    // Equal finite t: rare (a face two boxes share), settled lane by lane by the ids.
    let tie = t.eq(*best) & t.lt(L::splat(L::Elem::INFINITY));
    if tie.any() {
        let (mut ids, mut ties) = ([0u32; MAX_LANES], [L::Elem::ZERO; MAX_LANES]);
        best_id.store_ids(&mut ids);
        L::select(tie, L::splat(L::Elem::ONE), L::splat(L::Elem::ZERO)).store(&mut ties);
        let mut lower = [L::Elem::ZERO; MAX_LANES];
        for lane in 0..L::WIDTH {
            if ties[lane] == L::Elem::ONE && id < ids[lane] {
                lower[lane] = L::Elem::ONE;
            }
        }
        take = take | L::load(&lower).gt(L::splat(L::Elem::HALF));
    }
    *best = L::select(take, t, *best);
    *best_id = L::select(take, L::splat_id(id), *best_id);
}

/// [`crate::stages::sphere::sphere_hit`] on every lane: the nearest root `t > 0` of the
/// stable form, `+∞` where there is none.
#[inline(always)]
fn sphere_lanes<L: Lanes>(
    sc: &SphereLanes<L>,
    gamma16: L::Elem,
    D: [L; 3],
    a: L,
    D_hat: [L; 3],
) -> L {
    let s = L::splat;
    let (zero, inf) = (s(L::Elem::ZERO), s(L::Elem::INFINITY));
    let f = sc.f;
    // Sphere quadratic coefficients: b = 2·D·f (c' is a constant of the sphere).
    let b = s(L::Elem::TWO) * (D[0] * f[0] + D[1] * f[1] + D[2] * f[2]);
    // sphere_hit's shortcuts: leaving the sphere from outside (b > 0, c' > 0: no root
    // t > 0), and the far miss (|l|² > 4R² and |l|² > (4γ₁₆)²|f|²). The full solve gives
    // +∞ on both; a packet whose every lane takes one is done. Leaving is asked first, on
    // its own: every shadow ray leaves the sphere it starts on.
    let leaving = b.gt(zero) & sc.c.gt(zero);
    if !(!leaving).any() {
        return inf;
    }
    // The closest-approach vector l = f − (f·D̂)D̂ and |l|².
    let fD_hat = f[0] * D_hat[0] + f[1] * D_hat[1] + f[2] * D_hat[2];
    let l: [L; 3] = each3!(k => f[k] - D_hat[k] * fD_hat);
    let ll = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
    let far = ll.gt(sc.four_RR) & ll.gt(sc.g2ff);
    if !(!(far | leaving)).any() {
        return inf;
    }
    let R = sc.R;
    // Discriminant from the closest approach: h = (R − |l|)(R + |l|), disc = 4a·h.
    let len_l = ll.sqrt();
    let h = (R - len_l) * (R + len_l);
    let len_f_R = match sc.len_f_R {
        Some(x) => x,
        None => sc.ff.sqrt() + R,
    };
    let h_bound = s(gamma16) * (R + len_l) * (len_f_R + len_l);
    let four_a = s(L::Elem::TWO) * s(L::Elem::TWO) * a;
    let disc = four_a * h;
    // No roots: the case is Miss (h < −δh), or a graze whose computed disc is negative.
    let no_roots = h.lt(-h_bound) | disc.lt(zero);
    // Roots: q = −½(b + sign(b)·√disc), t0 = c'/q, t1 = q/a; or −b/2a when disc = 0.
    let root = disc.sqrt();
    let half = s(L::Elem::HALF);
    let q = L::select(b.sign_negative(), (root - b) * half, -(b + root) * half);
    let (t0, t1) = (sc.c / q, q / a);
    let in_order = t0.le(t1);
    let (lo, hi) = (L::select(in_order, t0, t1), L::select(in_order, t1, t0));
    let touching = disc.eq(zero);
    let t_touch = -b / (s(L::Elem::TWO) * a);
    let (lo, hi) = (
        L::select(touching, t_touch, lo),
        L::select(touching, t_touch, hi),
    );
    // The nearest root in front of the eye (t_min = 0): the entry, else the exit.
    let t = L::select(lo.gt(zero), lo, L::select(hi.gt(zero), hi, inf));
    L::select(no_roots | far, inf, t)
}

/// [`crate::stages::slab3d::box_robust`] on every lane: `tnear` (or `tfar` from inside)
/// where the slabs overlap in front of the eye, `+∞` elsewhere.
///
/// The scalar test also names an axis with `D = ±0` and the origin outside that slab
/// ("parallel outside") before comparing. It needs no lanes of its own: with `1/D = ±∞`
/// that slab's interval is `[+∞, +∞]` or `[−∞, −∞]`, and since `D ≠ 0` some other axis has
/// finite `t1, t2`, so `tnear = +∞ > tfar·(1 + 2γ₃)` (finite) or `tfar·(1 + 2γ₃) = −∞ <
/// tnear` — the gap test already says miss, as the scalar verdict does.
#[inline(always)]
fn box_lanes<L: Lanes>(
    bc: &BoxLanes<L>,
    widen_far: L::Elem,
    inv: [L; 3],
    flip: [L::Mask; 3],
    zero: L,
    inf: L,
) -> L {
    // The axes are not needed here; the compiler drops their selects.
    let slabs = slabs_lanes(bc, inv, flip, inf);
    let test_far = slabs.tfar * L::splat(widen_far);
    let miss = slabs.tnear.gt(test_far) | test_far.lt(zero);
    // From inside (tnear < 0) the exit tfar; `+ 0` turns −0 into +0.
    let t = L::select(slabs.tnear.lt(zero), slabs.tfar + zero, slabs.tnear + zero);
    L::select(miss, inf, t)
}

/// The slab intervals of one box combined on every lane, as `Slabs::combine` does.
struct SlabLanes<L: Lanes> {
    /// `max t1` (of ±0, either).
    tnear: L,
    /// `min t2`.
    tfar: L,
    /// The first axis whose `t1` is the maximum, as a number 0, 1, 2 (3 if none).
    near_axis: L,
    /// The first axis whose `t2` is the minimum, as a number (3 if none).
    far_axis: L,
}

#[inline(always)]
fn slabs_lanes<L: Lanes>(
    bc: &BoxLanes<L>,
    inv: [L; 3],
    flip: [L::Mask; 3],
    inf: L,
) -> SlabLanes<L> {
    let s = L::splat;
    let mut out = SlabLanes {
        tnear: -inf,
        tfar: inf,
        near_axis: s(L::Elem::from_f64(3.0)),
        far_axis: s(L::Elem::from_f64(3.0)),
    };
    for k in 0..3 {
        // slab_interval_robust: near and far planes by the sign of 1/D.
        let (lo, hi) = (bc.lo_o[k], bc.hi_o[k]);
        let t1 = L::select(flip[k], hi, lo) * inv[k];
        let t2 = L::select(flip[k], lo, hi) * inv[k];
        // 0·∞ (origin on a plane, D = ±0) is NaN: no constraint from that plane.
        let t1 = L::select(t1.is_nan(), -inf, t1);
        let t2 = L::select(t2.is_nan(), inf, t2);
        // combine: "if larger, take it", axis by axis, so the first axis wins a tie.
        let (later_in, earlier_out) = (t1.gt(out.tnear), t2.lt(out.tfar));
        let axis = s(L::Elem::from_f64(k as f64));
        out.tnear = L::select(later_in, t1, out.tnear);
        out.near_axis = L::select(later_in, axis, out.near_axis);
        out.tfar = L::select(earlier_out, t2, out.tfar);
        out.far_axis = L::select(earlier_out, axis, out.far_axis);
    }
    out
}

/// One band of image rows for [`super::trace`]: the work of one parallel task.
pub struct Band<'a, T: Real> {
    /// The prepared scene.
    pub scene: &'a PacketScene<T>,
    /// The BVH, if the render uses one.
    pub bvh: Option<&'a Bvh>,
    /// The first storage row of the band.
    pub row0: usize,
    /// The band's `t`, whole rows.
    pub t: &'a mut [T],
    /// The band's ids, whole rows.
    pub id: &'a mut [i32],
}

impl<T: Real> LaneJob<T> for Band<'_, T> {
    type Output = TraceCost;

    #[inline(always)]
    fn run<L: Lanes<Elem = T>>(self) -> TraceCost {
        trace_band::<L>(self)
    }
}

/// Trace a band tile by tile, packet by packet.
#[inline(always)]
fn trace_band<L: Lanes>(band: Band<'_, L::Elem>) -> TraceCost {
    let Band {
        scene: ps,
        bvh,
        row0,
        t: t_out,
        id: id_out,
    } = band;
    const { assert!(L::WIDTH <= MAX_LANES && TILE_W.is_multiple_of(L::WIDTH)) };
    let x = ps.X;
    let rows = t_out.len() / x;
    let mut cost = TraceCost {
        rays: t_out.len() as u64,
        ..TraceCost::default()
    };
    let mut candidates = Candidates::default();
    for x0 in (0..x).step_by(TILE_W) {
        let mut tile = TilePackets::<L>::new(ps, (x0, row0), (rows, TILE_W.min(x - x0)));
        match bvh {
            None => {
                tile.test(&ps.all, true);
            }
            Some(bvh) => bvh.walk(
                &ps.tile_view(x0, row0),
                &mut candidates,
                &mut tile,
                &mut cost,
            ),
        }
        tile.write(&mut *t_out, &mut *id_out);
        cost.intersection_tests += tile.tested;
    }
    cost
}

/// The pixels of one tile and their best hits so far, to which a BVH walk hands its
/// candidates ([`Bvh::walk`]).
///
/// A chunk is tested by the pixels it can still change: those whose best `t` is at least
/// the chunk's nearest [`Candidate::t_min`]. A packet of a tile row whose lanes all can
/// (always, for the first chunk) is traced where it stands; the open pixels of the other
/// packets are gathered into full packets, so that a few rays passing between the objects
/// do not drag their finished neighbours through the rest of the tile's frustum. Each
/// lane computes only its own ray, with the same operations wherever it sits, so the
/// grouping changes the speed and never a bit (`tests/kernels.rs`).
struct TilePackets<'a, L: Lanes> {
    ps: &'a PacketScene<L::Elem>,
    /// The tile's first column, and its band's first storage row.
    at: (usize, usize),
    /// The tile's rows and columns inside the image.
    size: (usize, usize),
    /// Pixel `(r, c)` of the tile at `r·TILE_W + c`: its best `t` so far, and its id's
    /// bits ([`Lanes::splat_id`]). Lanes past the image's right edge trace its last
    /// column's ray again, so they never lower the greatest best.
    t: [L::Elem; TILE_W * TILE_H],
    id: [L::Elem; TILE_W * TILE_H],
    /// Intersection tests so far: each test of a packet counts once per pixel in it
    /// (lanes past the image's edge not counted).
    tested: u64,
}

impl<'a, L: Lanes> TilePackets<'a, L> {
    /// The tile at column `at.0` of the band whose first storage row is `at.1`, with
    /// `size` = (rows, columns) inside the image, no pixel hit yet.
    #[inline(always)]
    fn new(ps: &'a PacketScene<L::Elem>, at: (usize, usize), size: (usize, usize)) -> Self {
        let mut id = [L::Elem::ZERO; TILE_W * TILE_H];
        let miss = L::splat_id(MISS);
        for k in (0..id.len()).step_by(L::WIDTH) {
            miss.store(&mut id[k..]);
        }
        TilePackets {
            ps,
            at,
            size,
            t: [L::Elem::INFINITY; TILE_W * TILE_H],
            id,
            tested: 0,
        }
    }

    /// The ray offsets `A` and `B` (stage rays) of tile row `r`, from column `c` on.
    #[inline(always)]
    fn row(&self, r: usize, c: usize) -> (&[L::Elem], L::Elem) {
        let ps = self.ps;
        let (x0, row0) = self.at;
        (&ps.col_a[x0 + c..], ps.row_b[ps.Y - 1 - (row0 + r)])
    }

    /// Copy the tile's hits into its band's rows `t_out` and `id_out`.
    #[inline(always)]
    fn write(&self, t_out: &mut [L::Elem], id_out: &mut [i32]) {
        let ((x0, _), (rows, cols)) = (self.at, self.size);
        let x = self.ps.X;
        let mut ids = [0u32; TILE_W];
        for r in 0..rows {
            let (line, k) = (r * x + x0, r * TILE_W);
            t_out[line..line + cols].copy_from_slice(&self.t[k..k + cols]);
            for c in (0..cols).step_by(L::WIDTH) {
                L::load(&self.id[k + c..]).store_ids(&mut ids[c..]);
            }
            for (o, &id) in id_out[line..line + cols].iter_mut().zip(&ids) {
                *o = id as i32;
            }
        }
    }
}

impl<L: Lanes> TileTester for TilePackets<'_, L> {
    #[inline(always)]
    fn test(&mut self, chunk: &[Candidate], last: bool) -> f64 {
        let (rows, cols) = self.size;
        if let Some(nearest) = chunk.first() {
            // trace_packet's rounding of `t_min`: a lane below it cannot change.
            let from = L::Elem::from_f64(nearest.t_min * (1.0 - 2.0 * L::Elem::UNIT_ROUNDOFF));
            let from_lanes = L::splat(from);
            // The open pixels of partly open packets, as (row, column).
            let mut open = [(0u8, 0u8); TILE_W * TILE_H];
            let mut m = 0;
            for r in 0..rows {
                for c in (0..cols).step_by(L::WIDTH) {
                    let k = r * TILE_W + c;
                    let best = L::load(&self.t[k..]);
                    let opens = from_lanes.le(best);
                    if !(!opens).any() {
                        let (a, b) = self.row(r, c);
                        let (best, best_id, tested) = trace_packet(
                            self.ps,
                            L::load(a),
                            L::splat(b),
                            chunk,
                            best,
                            L::load(&self.id[k..]),
                        );
                        self.tested += (tested * L::WIDTH.min(cols - c)) as u64;
                        best.store(&mut self.t[k..]);
                        best_id.store(&mut self.id[k..]);
                    } else if opens.any() {
                        for i in c..(c + L::WIDTH).min(cols) {
                            open[m] = (r as u8, i as u8);
                            m += usize::from(from <= self.t[r * TILE_W + i]);
                        }
                    }
                }
            }
            let z = L::Elem::ZERO;
            for first in (0..m).step_by(L::WIDTH) {
                let lanes = L::WIDTH.min(m - first);
                let (mut a, mut b, mut t, mut id) = (
                    [z; MAX_LANES],
                    [z; MAX_LANES],
                    [z; MAX_LANES],
                    [z; MAX_LANES],
                );
                for lane in 0..L::WIDTH {
                    // Past the open pixels, the packet's last one again.
                    let (r, c) = open[first + lane.min(lanes - 1)];
                    let (r, c) = (r as usize, c as usize);
                    let k = r * TILE_W + c;
                    (a[lane], b[lane]) = (self.row(r, c).0[0], self.row(r, c).1);
                    (t[lane], id[lane]) = (self.t[k], self.id[k]);
                }
                let (best, best_id, tested) = trace_packet(
                    self.ps,
                    L::load(&a),
                    L::load(&b),
                    chunk,
                    L::load(&t),
                    L::load(&id),
                );
                self.tested += (tested * lanes) as u64;
                best.store(&mut t);
                best_id.store(&mut id);
                for lane in 0..lanes {
                    let (r, c) = open[first + lane];
                    let k = r as usize * TILE_W + c as usize;
                    (self.t[k], self.id[k]) = (t[lane], id[lane]);
                }
            }
        }
        if last {
            return f64::INFINITY;
        }
        let mut farthest = L::splat(L::Elem::ZERO);
        for r in 0..rows {
            for c in (0..cols).step_by(L::WIDTH) {
                farthest = farthest.max(L::load(&self.t[r * TILE_W + c..]));
            }
        }
        let mut t_lanes = [L::Elem::ZERO; MAX_LANES];
        farthest.store(&mut t_lanes);
        t_lanes[..L::WIDTH]
            .iter()
            .fold(0.0, |m, t| m.max(t.to_f64()))
    }
}

/// Per lane, what the image channels need of a hit beyond `t` and the id, each as
/// [`super::shade`] computes it: the distance `Z = t·|D|`, the outward normal `N`, and the
/// facing ratio `|N·D / |D||`.
struct Shaded<L> {
    z: L,
    normal: [L; 3],
    facing: L,
}

/// Shade one packet: lanes with offsets `A`, `B`, hits `t` (`+∞` a miss) and object ids
/// `ids` (−1 a miss; the lanes of a miss get `Z = +∞` and a meaningless normal). Where
/// every hit of the packet shows the same object — most packets — its normal is computed
/// on all lanes at once; otherwise lane by lane with [`hit_normal`].
#[inline(always)]
fn shade_packet<L: Lanes>(
    ps: &PacketScene<L::Elem>,
    scene: &RenderScene<L::Elem>,
    eye: <L::Elem as Real>::V3,
    A: L,
    B: L,
    t: L,
    ids: &[i32],
) -> Shaded<L> {
    let s = L::splat;
    let (zero, one, inf) = (s(L::Elem::ZERO), s(L::Elem::ONE), s(L::Elem::INFINITY));
    let w = L::WIDTH;
    let D: [L; 3] = each3!(k => s(ps.nd[k]) + s(ps.u[k]) * A + s(ps.v[k]) * B);
    // D.length(): √(D·D).
    let a = D[0] * D[0] + D[1] * D[1] + D[2] * D[2];
    let len_D = a.sqrt();
    let z = t * len_D;
    let hits = &ids[..w];
    let first = hits.iter().copied().find(|&id| id >= 0).unwrap_or(-1);
    let uniform = hits.iter().all(|&id| id < 0 || id == first);
    let spheres = ps.spheres.len() as i32;
    let normal: [L; 3] = if first < 0 {
        [zero; 3]
    } else if uniform && first < spheres {
        // sphere_normal: n = (e − c) + D·t, N = n·(1/|n|), or −D̂ if |n| = 0.
        let f = each3!(k => s(ps.spheres[first as usize].f[k]));
        let n: [L; 3] = each3!(k => f[k] + D[k] * t);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let (inv_len, inv_a) = (one / len, one / a.sqrt());
        let away = len.gt(zero);
        each3!(k => L::select(away, n[k] * inv_len, -(D[k] * inv_a)))
    } else if uniform && first < spheres + ps.boxes.len() as i32 {
        // hit_face of box_robust's verdict: the entry face (tnear's axis), or from inside
        // (tnear < 0) the exit face (tfar's axis); the normal is ±1 on that axis, + where
        // the face is the max plane: entering and D < 0, or leaving and D ≥ 0.
        let bc = &ps.boxes[(first - spheres) as usize];
        let inv = each3!(k => one / D[k]);
        let flip = each3!(k => inv[k].sign_negative());
        let slabs = slabs_lanes(&BoxLanes::splat(bc), inv, flip, inf);
        let inside = slabs.tnear.lt(zero);
        let axis = L::select(inside, slabs.far_axis, slabs.near_axis);
        // No axis (impossible for a hit, as D ≠ 0) is hit_face's fallback, face 0 (−X).
        let no_axis = axis.eq(s(L::Elem::from_f64(3.0)));
        // each3!, not `array::from_fn` with a closure: a closure does not inherit the SIMD
        // target features (see `to_object_lanes`).
        each3!(k => {
            let on_axis = axis.eq(s(L::Elem::from_f64(k as f64)));
            let positive = !D[k].sign_negative();
            // max plane ⇔ positive ≠ entering ⇔ positive == inside.
            let max_plane = (positive & inside) | (!positive & !inside);
            let n = L::select(on_axis, L::select(max_plane, one, -one), zero);
            if k == 0 {
                L::select(no_axis, -one, n)
            } else {
                n
            }
        })
    } else {
        // Mixed objects: lane by lane.
        let mut d = [[L::Elem::ZERO; MAX_LANES]; 3];
        let mut tl = [L::Elem::ZERO; MAX_LANES];
        for k in 0..3 {
            D[k].store(&mut d[k]);
        }
        t.store(&mut tl);
        let mut n = [[L::Elem::ZERO; MAX_LANES]; 3];
        for (lane, &id) in hits.iter().enumerate() {
            if id >= 0 {
                let Dl = <L::Elem as Real>::V3::new(d[0][lane], d[1][lane], d[2][lane]);
                let normal = hit_normal(scene, eye, Dl, tl[lane], id as usize).to_array();
                for k in 0..3 {
                    n[k][lane] = normal[k];
                }
            }
        }
        each3!(k => L::load(&n[k]))
    };
    // shade's factor: the facing ratio |N·D / |D||, or the lab's |N_z|.
    let factor = if scene.shading == crate::scene::Shading::NormalZ {
        normal[2]
    } else {
        (normal[0] * D[0] + normal[1] * D[1] + normal[2] * D[2]) / len_D
    };
    Shaded {
        z,
        normal,
        facing: L::select(factor.sign_negative(), -factor, factor),
    }
}

/// Rows of `render.exr`'s channels from the hits, a packet at a time: the work of one
/// EXR block for [`super::Shader::exr_rows`].
pub struct ShadeRows<'a, 'b, 'c, T: Real> {
    /// The prepared scene.
    pub scene: &'a PacketScene<T>,
    /// The scene (for the lane-by-lane fallback and the colours).
    pub render: &'a RenderScene<T>,
    /// The eye.
    pub eye: T::V3,
    /// The hits.
    pub hits: &'a Hits<T>,
    /// The first storage row.
    pub row0: usize,
    /// The channels, in [`super::EXR_CHANNELS`] order, whole rows.
    pub channels: &'b mut [&'c mut [f32]],
}

impl<T: Real> LaneJob<T> for ShadeRows<'_, '_, '_, T> {
    type Output = ();

    #[inline(always)]
    fn run<L: Lanes<Elem = T>>(self) {
        shade_rows::<L>(self)
    }
}

#[inline(always)]
fn shade_rows<L: Lanes>(job: ShadeRows<'_, '_, '_, L::Elem>) {
    let ShadeRows {
        scene: ps,
        render,
        eye,
        hits,
        row0,
        channels,
    } = job;
    let x = ps.X;
    let [red, green, blue, alpha, z, t, nx, ny, nz, id] = channels else {
        panic!("render.exr has ten channels");
    };
    let s = L::splat;
    let (zero, inf) = (s(L::Elem::ZERO), s(L::Elem::INFINITY));
    let background = render.background;
    let facing_shading = render.shading != crate::scene::Shading::Flat;
    let mut t_lanes = [L::Elem::INFINITY; MAX_LANES];
    let mut id_lanes = [-1i32; MAX_LANES];
    let mut buf = [0.0f32; MAX_LANES];
    let mut facing = [0.0f32; MAX_LANES];
    for r in 0..red.len() / x {
        let row = row0 + r;
        let B = s(ps.row_b[ps.Y - 1 - row]);
        for i0 in (0..x).step_by(L::WIDTH) {
            let n = L::WIDTH.min(x - i0);
            let (k0, out) = (row * x + i0, r * x + i0..r * x + i0 + n);
            t_lanes[..n].copy_from_slice(&hits.t[k0..k0 + n]);
            id_lanes[..n].copy_from_slice(&hits.id[k0..k0 + n]);
            id_lanes[n..].fill(-1);
            let tl = L::load(&t_lanes);
            let shaded = shade_packet(ps, render, eye, L::load(&ps.col_a[i0..]), B, tl, &id_lanes);
            let hit = tl.lt(inf);
            let normal = each3!(k => L::select(hit, shaded.normal[k], zero));
            if n == L::WIDTH {
                // A whole packet: straight into the channels.
                shaded.z.store_f32(&mut z[out.clone()]);
                tl.store_f32(&mut t[out.clone()]);
                normal[0].store_f32(&mut nx[out.clone()]);
                normal[1].store_f32(&mut ny[out.clone()]);
                normal[2].store_f32(&mut nz[out.clone()]);
            } else {
                for (lanes, channel) in [shaded.z, tl, normal[0], normal[1], normal[2]]
                    .into_iter()
                    .zip([&mut *z, &mut *t, &mut *nx, &mut *ny, &mut *nz])
                {
                    lanes.store_f32(&mut buf);
                    channel[out.clone()].copy_from_slice(&buf[..n]);
                }
            }
            if facing_shading {
                shaded.facing.store_f32(&mut facing);
            }
            for (lane, k) in out.enumerate() {
                let (rgb, a) = match usize::try_from(id_lanes[lane]) {
                    Err(_) => (background, 0.0),
                    Ok(object) => {
                        let base = render.colors[object];
                        if facing_shading {
                            let facing = facing[lane];
                            (base.map(|c| c * facing), 1.0)
                        } else {
                            (base, 1.0)
                        }
                    }
                };
                red[k] = rgb[0];
                green[k] = rgb[1];
                blue[k] = rgb[2];
                alpha[k] = a;
                id[k] = id_lanes[lane] as f32;
            }
        }
    }
}

/// One sphere as the lecture form needs it for rays from the eye `e`, each constant by
/// the expression [`crate::stages::sphere::sphere_lecture`] evaluates.
#[derive(Clone, Copy, Debug)]
pub struct LectureSphere<T> {
    /// `f = e − c`.
    f: [T; 3],
    /// `c' = f·f − R²`.
    c: T,
    /// `f·f + R²`, in the bound of `disc`.
    ff_RR: T,
}

/// One box as the lecture's slab loop needs it for rays from `e`.
#[derive(Clone, Copy, Debug)]
pub struct LectureBox<T> {
    /// Its planes relative to the eye.
    planes: BoxConst<T>,
    /// Per axis, `x1 ≤ ex ≤ x2`: a ray with `D = 0` on that axis is inside the slab for
    /// every `t`, or for none.
    inside: [bool; 3],
}

/// The scene prepared for the lecture forms on lanes ([`LectureTile`]): the picture
/// `render.lecture.png` shows, bit for bit [`super::closest_hit_lecture`].
#[derive(Clone, Debug)]
pub struct LectureScene<T: Real> {
    spheres: Vec<LectureSphere<T>>,
    boxes: Vec<LectureBox<T>>,
    /// The placed objects ([`LecturePlaced`]).
    placed: Vec<LecturePlaced<T>>,
    /// The eye.
    e: T::V3,
    /// `γ₁₂`, of the bound of `disc`.
    gamma12: T,
    /// A root must be greater than this to count ([`crate::stages::sphere::T_MIN_PRIMARY`]).
    t_min: T,
}

impl<T: Real> LectureSphere<T> {
    /// The sphere `(center, R)` for rays from `e`, by `sphere_lecture`'s expressions.
    fn new(e: T::V3, center: T::V3, R: T) -> Self {
        let f = e - center;
        let ff = f.dot(f);
        LectureSphere {
            f: f.to_array(),
            c: ff - R * R,
            ff_RR: ff + R * R,
        }
    }
}

impl<T: Real> LectureBox<T> {
    /// The box `[min, max]` for rays from `eo`.
    fn new(eo: [T; 3], b: &crate::stages::slab3d::BoxAt<T>) -> Self {
        LectureBox {
            planes: BoxConst::new(eo, b),
            inside: std::array::from_fn(|k| b.min[k] <= eo[k] && eo[k] <= b.max[k]),
        }
    }
}

/// A placed object as the lecture forms test it: the lecture's `e′ = A⁻¹e − A⁻¹c`
/// ([`crate::shapes::transform::Placement::to_object_lecture`]) is a constant of the
/// object for rays from the eye; each lane takes `D′ = A⁻¹D` and runs the unit shape's
/// lecture lanes. Cylinders and cones: the scalar form, lane by lane.
#[derive(Clone, Debug)]
pub enum LecturePlaced<T: Real> {
    /// An ellipsoid: rows of `A⁻¹`, the unit sphere from `e′`.
    Sphere([[T; 3]; 3], LectureSphere<T>),
    /// An oriented box: rows of `A⁻¹`, the cube `[−1, 1]³` from `e′`.
    Cube([[T; 3]; 3], LectureBox<T>),
    /// The scalar lecture form on each lane.
    Scalar(PlacedAt<T>),
}

impl<T: Real> LectureScene<T> {
    /// Prepare `scene` for rays from `e`.
    pub fn new(scene: &RenderScene<T>, e: T::V3) -> Self {
        let eo = e.to_array();
        let zero = T::V3::new(T::ZERO, T::ZERO, T::ZERO);
        let unit = crate::stages::slab3d::BoxAt {
            min: [-T::ONE; 3],
            max: [T::ONE; 3],
        };
        LectureScene {
            spheres: scene
                .spheres
                .iter()
                .map(|s| LectureSphere::new(e, s.center, s.radius))
                .collect(),
            boxes: scene.boxes.iter().map(|b| LectureBox::new(eo, b)).collect(),
            placed: scene
                .placed
                .iter()
                .map(|o| {
                    let (e1, _) = o.placement.to_object_lecture(e, e);
                    let inv = o.placement.inv.map(|r| r.to_array());
                    match o.shape {
                        crate::scene::Shape::Sphere => {
                            LecturePlaced::Sphere(inv, LectureSphere::new(e1, zero, T::ONE))
                        }
                        crate::scene::Shape::Cube => {
                            LecturePlaced::Cube(inv, LectureBox::new(e1.to_array(), &unit))
                        }
                        _ => LecturePlaced::Scalar(*o),
                    }
                })
                .collect(),
            e,
            gamma12: T::gamma_n(12),
            t_min: T::from_f64(crate::stages::sphere::T_MIN_PRIMARY),
        }
    }
}

/// The lecture forms on one tile of rays, a packet at a time: for each ray `dirs[k]`
/// (`D = s − e`, row by row, `cols` a row), its nearest hit over `ids` (every object
/// when `None`) into `t[k]` (`+∞` on a miss) and `id[k]` (`u32::MAX` on a miss).
///
/// Lane by lane these are the operations of [`super::closest_hit_lecture_among`], in
/// its order: [`crate::stages::sphere::sphere_lecture`]'s `a`, `b`, `disc = b² − 4ac'`,
/// its bound, its cases and its roots `(−b ± √disc)/2a`, the nearest above `t_min`; and
/// [`crate::stages::slab3d::box_lecture`]'s divisions, swaps and comparisons. The loop
/// keeps a strictly nearer hit, in id order; [`keep_nearest`] gives the same winner in
/// any order. Tested bit for bit against the scalar loop (`tests/kernels.rs`).
pub struct LectureTile<'a, T: Real> {
    /// The prepared scene.
    pub scene: &'a LectureScene<T>,
    /// The tile's rays, row by row.
    pub dirs: &'a [T::V3],
    /// The tile's width in pixels.
    pub cols: usize,
    /// The objects to test, ascending (`None`: every object).
    pub ids: Option<&'a [u32]>,
    /// Per ray, its nearest `t`.
    pub t: &'a mut [T],
    /// Per ray, its object.
    pub id: &'a mut [u32],
}

impl<T: Real> LaneJob<T> for LectureTile<'_, T> {
    type Output = ();

    #[inline(always)]
    fn run<L: Lanes<Elem = T>>(self) {
        lecture_tile::<L>(self)
    }
}

#[inline(always)]
fn lecture_tile<L: Lanes>(job: LectureTile<'_, L::Elem>) {
    let LectureTile {
        scene: ls,
        dirs,
        cols,
        ids,
        t,
        id,
    } = job;
    let objects = (ls.spheres.len() + ls.boxes.len() + ls.placed.len()) as u32;
    let mut d = [[L::Elem::ZERO; MAX_LANES]; 3];
    let mut t_lanes = [L::Elem::ZERO; MAX_LANES];
    let mut id_lanes = [0u32; MAX_LANES];
    for (r, row) in dirs.chunks(cols).enumerate() {
        for c in (0..row.len()).step_by(L::WIDTH) {
            // Lanes past the row's end repeat its last ray; their results are dropped.
            for lane in 0..L::WIDTH {
                let D = row[(c + lane).min(row.len() - 1)].to_array();
                for (dk, Dk) in d.iter_mut().zip(D) {
                    dk[lane] = Dk;
                }
            }
            let D: [L; 3] = each3!(k => L::load(&d[k]));
            let none = (L::splat(L::Elem::INFINITY), L::splat_id(MISS));
            let (best, best_id) = match ids {
                Some(ids) => lecture_packet(ls, D, ids.iter().copied(), none.0, none.1),
                None => lecture_packet(ls, D, 0..objects, none.0, none.1),
            };
            let n = L::WIDTH.min(row.len() - c);
            best.store(&mut t_lanes);
            best_id.store_ids(&mut id_lanes);
            let at = r * cols + c;
            t[at..at + n].copy_from_slice(&t_lanes[..n]);
            id[at..at + n].copy_from_slice(&id_lanes[..n]);
        }
    }
}

/// The lecture render's tile through a front-to-back walk of the BVH
/// ([`Bvh::walk_grown`]): its rays' best lecture-form hits kept between chunks, each
/// chunk tested by [`lecture_packet`] on every packet that has a lane it can change. The
/// hits are those of the loop over every object, whatever the order of the chunks: a
/// hit replaces the best when nearer, or equally near with a lower id.
pub struct LectureWalk<'a, T: Real> {
    /// The prepared scene.
    pub scene: &'a LectureScene<T>,
    /// The tile's rays, row by row.
    pub dirs: &'a [T::V3],
    /// The tile's width in pixels.
    pub cols: usize,
    /// The BVH and the tile's view of it.
    pub bvh: &'a Bvh,
    /// The tile's rays as the walk sees them.
    pub view: TileView,
    /// The margins' factor ([`super::lecture_margin_ulps`] over [`super::bvh::MARGIN_ULPS`]).
    pub grow: f64,
    /// Scratch space of the walk.
    pub candidates: &'a mut Candidates,
    /// Per ray, its nearest `t` (`+∞` for none).
    pub t: &'a mut [T],
    /// Per ray, its object (`u32::MAX` for none).
    pub id: &'a mut [u32],
}

impl<T: Real> LaneJob<T> for LectureWalk<'_, T> {
    type Output = ();

    #[inline(always)]
    fn run<L: Lanes<Elem = T>>(self) {
        let LectureWalk {
            scene,
            dirs,
            cols,
            bvh,
            view,
            grow,
            candidates,
            t,
            id,
        } = self;
        let mut tile = LectureChunks::<L> {
            scene,
            dirs,
            cols,
            t: [L::Elem::INFINITY; TILE_W * TILE_H],
            id: [L::Elem::ZERO; TILE_W * TILE_H],
            started: false,
        };
        bvh.walk_grown(
            &view,
            grow,
            candidates,
            &mut tile,
            &mut TraceCost::default(),
        );
        let n = dirs.len();
        if tile.started {
            t[..n].copy_from_slice(&tile.t[..n]);
            let mut ids = [0u32; MAX_LANES];
            for k in (0..n).step_by(L::WIDTH) {
                L::load(&tile.id[k..]).store_ids(&mut ids);
                let m = L::WIDTH.min(n - k);
                id[k..k + m].copy_from_slice(&ids[..m]);
            }
        } else {
            t[..n].fill(L::Elem::INFINITY);
            id[..n].fill(MISS);
        }
    }
}

/// The rays of a [`LectureWalk`] and their best hits, ray `k` of the tile (row by row)
/// at `k`; packets are `WIDTH` consecutive rays of a row.
struct LectureChunks<'a, L: Lanes> {
    scene: &'a LectureScene<L::Elem>,
    dirs: &'a [<L::Elem as Real>::V3],
    cols: usize,
    t: [L::Elem; TILE_W * TILE_H],
    /// Id bits ([`Lanes::splat_id`]), meaningful once `started`.
    id: [L::Elem; TILE_W * TILE_H],
    started: bool,
}

impl<L: Lanes> TileTester for LectureChunks<'_, L> {
    #[inline(always)]
    fn test(&mut self, chunk: &[Candidate], _last: bool) -> f64 {
        let mut d = [[L::Elem::ZERO; MAX_LANES]; 3];
        let mut farthest = 0.0f64;
        // A lane whose best is below the chunk's nearest `t_min` (rounded down as
        // trace_packet rounds it) cannot change.
        let from = chunk
            .first()
            .map(|c| L::Elem::from_f64(c.t_min * (1.0 - 2.0 * L::Elem::UNIT_ROUNDOFF)));
        for (r, row) in self.dirs.chunks(self.cols).enumerate() {
            for c in (0..row.len()).step_by(L::WIDTH) {
                let at = r * self.cols + c;
                let n = L::WIDTH.min(row.len() - c);
                let (best, best_id) = if self.started {
                    (L::load(&self.t[at..]), L::load(&self.id[at..]))
                } else {
                    (L::splat(L::Elem::INFINITY), L::splat_id(MISS))
                };
                // A match, not a closure: the SIMD comparison stays inline.
                let open = match from {
                    Some(f) => L::splat(f).le(best).any(),
                    None => false,
                };
                let (best, best_id) = if open {
                    // Lanes past the row's end repeat its last ray; their results are
                    // dropped.
                    for lane in 0..L::WIDTH {
                        let D = row[(c + lane).min(row.len() - 1)].to_array();
                        for (dk, Dk) in d.iter_mut().zip(D) {
                            dk[lane] = Dk;
                        }
                    }
                    let D: [L; 3] = each3!(k => L::load(&d[k]));
                    let ids = chunk.iter().map(|c| c.id);
                    lecture_packet(self.scene, D, ids, best, best_id)
                } else {
                    (best, best_id)
                };
                // Only the row's own lanes go back: a packet at a row's end reaches into
                // the next row's rays.
                let (mut lanes, mut id_lanes) =
                    ([L::Elem::ZERO; MAX_LANES], [L::Elem::ZERO; MAX_LANES]);
                best.store(&mut lanes);
                best_id.store(&mut id_lanes);
                self.t[at..at + n].copy_from_slice(&lanes[..n]);
                self.id[at..at + n].copy_from_slice(&id_lanes[..n]);
                farthest = lanes[..n].iter().fold(farthest, |m, t| m.max(t.to_f64()));
            }
        }
        self.started = true;
        farthest
    }
}

/// [`crate::stages::sphere::sphere_lecture`] on every lane, for the sphere `sc` seen
/// from the rays' origin: `4a` and `2a` (with `a = D·D`) as it computes them.
#[inline(always)]
fn lecture_sphere_lanes<L: Lanes>(
    ls: &LectureScene<L::Elem>,
    sc: &LectureSphere<L::Elem>,
    D: [L; 3],
    four_a: L,
    two_a: L,
    t_min: L,
) -> L {
    let s = L::splat;
    let (zero, inf) = (s(L::Elem::ZERO), s(L::Elem::INFINITY));
    let two = s(L::Elem::TWO);
    let f = each3!(k => s(sc.f[k]));
    // b = 2·D·f, disc = b² − 4ac', its bound γ₁₂(b² + 4a(f·f + R²)).
    let b = two * (D[0] * f[0] + D[1] * f[1] + D[2] * f[2]);
    let bb = b * b;
    let disc = bb - four_a * s(sc.c);
    let bound = s(ls.gamma12) * (bb + four_a * s(sc.ff_RR));
    // The case Miss (disc < −bound), or a graze whose computed disc is negative:
    // no roots.
    let no_roots = disc.lt(-bound) | disc.lt(zero);
    let root = disc.sqrt();
    let (t0, t1) = ((-b - root) / two_a, (-b + root) / two_a);
    let t = L::select(t0.gt(t_min), t0, L::select(t1.gt(t_min), t1, inf));
    L::select(no_roots, inf, t)
}

/// [`crate::stages::slab3d::box_lecture`] on every lane, for the box `bx` seen from the
/// rays' origin.
#[inline(always)]
fn lecture_box_lanes<L: Lanes>(bx: &LectureBox<L::Elem>, D: [L; 3]) -> L {
    let s = L::splat;
    let (zero, inf) = (s(L::Elem::ZERO), s(L::Elem::INFINITY));
    let (mut tnear, mut tfar) = (-inf, inf);
    for (k, Dk) in D.into_iter().enumerate() {
        // slab_interval_lecture: parallel (D = 0) inside for every t or none;
        // else (x1 − ex)/D and (x2 − ex)/D, swapped when in the wrong order.
        let (t1, t2) = (s(bx.planes.lo_o[k]) / Dk, s(bx.planes.hi_o[k]) / Dk);
        let swap = t1.gt(t2);
        let (t1, t2) = (L::select(swap, t2, t1), L::select(swap, t1, t2));
        let parallel = Dk.eq(zero);
        let (p1, p2) = if bx.inside[k] {
            (-inf, inf)
        } else {
            (inf, -inf)
        };
        let (t1, t2) = (L::select(parallel, p1, t1), L::select(parallel, p2, t2));
        // Slabs::combine: "if larger, take it".
        tnear = L::select(t1.gt(tnear), t1, tnear);
        tfar = L::select(t2.lt(tfar), t2, tfar);
    }
    // A parallel axis outside its slab gave tnear = +∞ > tfar = −∞: a miss, as the
    // scalar verdict "parallel outside" is. The lecture compares tfar as is.
    let test_far = tfar * s(L::Elem::ONE);
    let miss = tnear.gt(test_far) | test_far.lt(zero);
    let t = L::select(tnear.lt(zero), tfar + zero, tnear + zero);
    L::select(miss, inf, t)
}

/// The nearest lecture-form hit of each lane's ray `e + t·D` over `ids`, from the best
/// so far `best`, `best_id`.
#[inline(always)]
fn lecture_packet<L: Lanes>(
    ls: &LectureScene<L::Elem>,
    D: [L; 3],
    ids: impl Iterator<Item = u32>,
    mut best: L,
    mut best_id: L,
) -> (L, L) {
    let s = L::splat;
    let two = s(L::Elem::TWO);
    // a = D·D, and 4a as sphere_lecture's `four * a`.
    let a = D[0] * D[0] + D[1] * D[1] + D[2] * D[2];
    let four_a = s(L::Elem::TWO * L::Elem::TWO) * a;
    let two_a = two * a;
    let t_min = s(ls.t_min);
    let first_box = ls.spheres.len() as u32;
    let first_placed = first_box + ls.boxes.len() as u32;
    for id in ids {
        let t = if id < first_box {
            lecture_sphere_lanes(ls, &ls.spheres[id as usize], D, four_a, two_a, t_min)
        } else if id >= first_placed {
            let s = L::splat;
            match &ls.placed[(id - first_placed) as usize] {
                LecturePlaced::Sphere(inv, sphere) => {
                    let D1 = to_object_lanes(inv, D);
                    let a1 = D1[0] * D1[0] + D1[1] * D1[1] + D1[2] * D1[2];
                    let four_a1 = s(L::Elem::TWO * L::Elem::TWO) * a1;
                    lecture_sphere_lanes(ls, sphere, D1, four_a1, two * a1, t_min)
                }
                LecturePlaced::Cube(inv, cube) => lecture_box_lanes(cube, to_object_lanes(inv, D)),
                LecturePlaced::Scalar(o) => {
                    lane_by_lane(D, |Dl| placed_lecture(o, ls.e, Dl, ls.t_min))
                }
            }
        } else {
            lecture_box_lanes(&ls.boxes[(id - first_box) as usize], D)
        };
        keep_nearest(t, id, &mut best, &mut best_id);
    }
    (best, best_id)
}
