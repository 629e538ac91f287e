//! A bounding-volume hierarchy over the scene's objects, visited once per tile of pixels
//! with the tile's frustum.
//!
//! **Build.** Binned SAH (surface-area heuristic, 16 bins on the centroids, leaves of at
//! most 4 objects), in `f64`, on each object's bounding box (`c ± R` for a sphere, the box
//! itself); a node whose split would not pay by the SAH stays a leaf of up to 8, and
//! objects whose centroids coincide stay in one leaf whatever their number. Large subtrees are built in parallel; the node order does not depend on the
//! schedule (subtrees are numbered after they are built), so the BVH is the same for any
//! thread count.
//!
//! **Traversal.** Primary rays all start at the eye. The rays of one tile of pixels lie in
//! a pyramid with its apex at the eye — the tile's *frustum*, bounded by four planes
//! through `e` ([`Frustum`]). The BVH is walked once per tile, front to back
//! ([`Bvh::walk`]): the nearer child first (along the tile's central ray), a node whose
//! box lies entirely outside one of the planes skipped with everything below it, and at a
//! leaf each object's own bound tested the same way. The objects that survive are handed
//! to the tile's packets a chunk at a time, each chunk sorted by the least `t` at which a
//! ray of the tile can reach each object ([`TileView::t_min`]); the packets test them
//! nearest first and stop at the first that none of their lanes could take
//! (`packet::trace_packet`). After each chunk the walk knows the farthest best hit of the
//! tile's rays, and from then on skips every node and object that no ray of the tile can
//! reach before it: once a tile's rays have all hit something, the objects behind are
//! never visited. (A tile with one ray that passes between the objects keeps walking to
//! the back of the scene: only its nodes and objects in the frustum are visited then.)
//!
//! **No missed hit.** Culling only removes objects that no ray of the tile can hit, so the
//! packets return exactly what the teaching loop returns over all objects. Why:
//!
//! 0. the bounds contain the objects exactly: a box's bounds are its own corners (exact
//!    in `f64`), a sphere's are `c ± R` rounded outwards, a node's the union of its
//!    children's. Every test below is evaluated relative to the eye, so its own `f64`
//!    rounding is a few `2⁻⁵³` of the distances involved.
//!
//! Now suppose the intersection routine reports a hit of object `o` for a computed ray
//! `e + t·D` of the tile. Then
//!
//! 1. the ray passes within `δ` of `o`, at a point `Q` with `t ≥ 0`, where
//!    `δ ≤ 32ε(|c − e| + R)` for a sphere (`ε` the unit roundoff of the run's precision):
//!    the stable form keeps a root only where its computed `disc = 4a·h ≥ 0` (and
//!    `h ≥ −δh`), i.e. where the computed `|l|` is at most `R` plus a few roundings of
//!    `R`, and the computed `|l|` is within `14ε|f|` of the exact distance of the line from
//!    the centre (the derivation at `sphere_stable`); for a box the robust slab test
//!    accepts lines passing within about `5γ₃·t|D|` of it (`tnear` and `tfar` carry `γ₃`
//!    each, and `tfar` is widened by `2γ₃`), `t|D| ≤ |c − e| + R` with `c`, `R` the box's
//!    centre and half-diagonal;
//! 2. the computed `D` is within an angle of `3γ₃ ≈ 9ε` of the exact direction
//!    `−d·n + u·A + v·B` for that pixel's offsets `A`, `B` (three rounded products and two
//!    rounded sums per component, and `d + |A| + |B| ≤ √3·|D|`), and that exact direction
//!    lies inside the pyramid spanned by the tile's extreme offsets. So `Q` is within
//!    `9ε·|Q − e| ≤ 9ε(|c − e| + R + δ)` of the pyramid.
//!
//! Hence `o`'s bound, grown by `(32 + 9 + 1)ε(|c − e| + R)`, meets the pyramid. The test
//! grows every bound by [`MARGIN_ULPS`]` = 256` such units — six times that — which also
//! covers the `f64` rounding of the frustum planes and of the tests themselves (point 0).
//! A node is culled only when its box is outside by more than its own margin
//! `256ε(|centre − e| + 2·half-diagonal)`, which is at least the margin of every object
//! inside it, so a culled node holds no object that the leaf test would keep.
//!
//! Measured, `tests/kernels.rs`: on the 3000 hard scenes of its margin experiment, hits
//! were lost with margins of 0 to 2 units and none from 4 on; with 256, none of the 2000
//! scenes of the main test differs from brute force in any pixel, in `f32` or `f64`.

mod beam;
pub use beam::Beam;

use super::{RenderScene, TraceCost};
use crate::precision::{Real, Vector3};

/// Objects from which `--accel auto` uses the BVH; below it every ray tests every object.
/// Measured on the 2-core development machine (`cargo bench --bench render`, groups
/// `threshold_bvh` and `threshold_no_bvh`, `docs/performance.md`): with 1 object the two
/// are within the noise (10 % apart, one way in one run and the other way in another);
/// from 2 objects on the BVH is faster in every run, because a tile's frustum culls
/// objects the tile cannot see even when there are few.
pub const AUTO_THRESHOLD: usize = 2;

/// Maximum objects per leaf.
const LEAF_SIZE: usize = 4;
/// SAH bins per axis.
const BINS: usize = 16;
/// Subtrees with more objects than this are built in parallel (below it, a task costs
/// more than it saves: measured, `docs/performance.md`).
const PARALLEL_BUILD: usize = 4096;

/// Bounds are grown by `MARGIN_ULPS · ε · (distance from the eye + size)` before a
/// frustum test; the module docs derive the `42` this must exceed.
pub const MARGIN_ULPS: f64 = 256.0;

/// The pyramid from the eye through a tile's pixel centres: four planes through `e`,
/// unit normals pointing inwards.
#[derive(Clone, Copy, Debug)]
pub struct Frustum {
    e: [f64; 3],
    planes: [[f64; 3]; 4],
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let len = dot(a, a).sqrt();
    a.map(|x| x / len)
}

impl Frustum {
    /// The frustum of the directions `−d·n + u·A + v·B` with `A ∈ [a.0, a.1]` and
    /// `B ∈ [b.0, b.1]`, from the eye `e` (`nd = −d·n`).
    ///
    /// The plane at `A = a.0` contains `w = −d·n + u·a.0` and `v`; its normal `w × v =
    /// d·u + a.0·n` has `(w × v)·D = d(A − a.0)` for a direction `D` of the tile (the frame
    /// is orthonormal): positive inside. Likewise `v × w` at `a.1`, `u × w` at `b.0` and
    /// `w × u` at `b.1`. A tile one pixel wide has two opposite planes at the same `A`: a
    /// wedge of no width, which the margins of the tests widen.
    pub fn new(
        e: [f64; 3],
        nd: [f64; 3],
        u: [f64; 3],
        v: [f64; 3],
        a: (f64, f64),
        b: (f64, f64),
    ) -> Frustum {
        Frustum::of_planes(
            e,
            Frustum::planes_u(nd, u, v, a),
            Frustum::planes_v(nd, u, v, b),
        )
    }

    /// The two planes of [`Frustum::new`] that bound `A ∈ [a.0, a.1]` (they depend only on
    /// a tile's columns, so a render computes them once per column of tiles).
    pub fn planes_u(nd: [f64; 3], u: [f64; 3], v: [f64; 3], a: (f64, f64)) -> [[f64; 3]; 2] {
        let w = |k: f64| -> [f64; 3] { std::array::from_fn(|i| nd[i] + u[i] * k) };
        [unit(cross(w(a.0), v)), unit(cross(v, w(a.1)))]
    }

    /// The two planes that bound `B ∈ [b.0, b.1]` (once per row of tiles).
    pub fn planes_v(nd: [f64; 3], u: [f64; 3], v: [f64; 3], b: (f64, f64)) -> [[f64; 3]; 2] {
        let w = |k: f64| -> [f64; 3] { std::array::from_fn(|i| nd[i] + v[i] * k) };
        [unit(cross(u, w(b.0))), unit(cross(w(b.1), u))]
    }

    /// The frustum from the eye `e` bounded by the planes of [`Frustum::planes_u`] and
    /// [`Frustum::planes_v`].
    pub fn of_planes(e: [f64; 3], pu: [[f64; 3]; 2], pv: [[f64; 3]; 2]) -> Frustum {
        Frustum {
            e,
            planes: [pu[0], pu[1], pv[0], pv[1]],
        }
    }

    /// The frustum of any directions from the eye `e`: each `D` written as a multiple of
    /// `nd + u·A + v·B` in the run's frame (`nd = −d·n`, `u`, `v`), and the pyramid of
    /// their least and greatest `A` and `B` ([`Frustum::new`]). For rays that are not
    /// the camera form's (the lecture's `s − e`), whose `A`, `B` are not given. `None`
    /// when a direction does not point ahead of the eye. The frame in `f64` is the run's,
    /// orthonormal to a few of its roundings, so `A` and `B` are those of `D` to a few
    /// units of the run's precision: within the margins of the tests.
    pub fn of_directions(
        e: [f64; 3],
        [nd, u, v]: [[f64; 3]; 3],
        dirs: impl Iterator<Item = [f64; 3]>,
    ) -> Option<Frustum> {
        let d2 = dot(nd, nd);
        let (mut a, mut b) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for D in dirs {
            // D = w·(nd + u·A + v·B) with w = D·nd/|nd|².
            let w = dot(D, nd) / d2;
            if w.is_nan() || w <= 0.0 {
                return None;
            }
            let (A, B) = (dot(D, u) / w, dot(D, v) / w);
            a = (a.0.min(A), a.1.max(A));
            b = (b.0.min(B), b.1.max(B));
        }
        Some(Frustum::new(e, nd, u, v, a, b))
    }

    /// The box `[lo, hi]` lies outside one plane by more than `margin`.
    #[inline]
    fn excludes_box(&self, lo: [f64; 3], hi: [f64; 3], margin: f64) -> bool {
        self.planes.iter().any(|n| {
            // The corner farthest along the inward normal.
            let p: [f64; 3] = std::array::from_fn(|k| if n[k] >= 0.0 { hi[k] } else { lo[k] });
            dot(*n, sub(p, self.e)) < -margin
        })
    }

    /// The ball `|x − c| ≤ r` lies outside one plane by more than `margin`.
    #[inline]
    fn excludes_ball(&self, c: [f64; 3], r: f64, margin: f64) -> bool {
        let to_c = sub(c, self.e);
        self.planes.iter().any(|n| dot(*n, to_c) < -(r + margin))
    }

    /// The placed object `o` lies outside one plane by more than `margin`. A point of the
    /// unit solid `p′` is at `A·p′ + c`, at `n·(c − e) + (Aᵀn)·p′` along the plane's unit
    /// normal `n`, whose greatest value over the solid is `n·(c − e)` plus the solid's
    /// support `h(Aᵀn)` ([`Oriented::support`]): the exact test of the object's own shape,
    /// where its axis-aligned box holds a turned object loosely (a flat disc at 45° fills
    /// half its box).
    #[inline]
    fn excludes_oriented(&self, o: &Oriented, margin: f64) -> bool {
        let to_c = sub(o.c, self.e);
        self.planes.iter().any(|n| {
            let m = o.cols.map(|col| dot(col, *n));
            dot(*n, to_c) + o.support(m) < -margin
        })
    }
}

/// A placed object's own shape, for the frustum test: the columns of `A` (the run's
/// rounded rows of `A`, in `f64`, as its bounds use them), its translation `c`, and the
/// unit solid it lies in.
#[derive(Clone, Copy, Debug)]
struct Oriented {
    cols: [[f64; 3]; 3],
    c: [f64; 3],
    bound: crate::shapes::transform::UnitBound,
}

impl Oriented {
    /// The support function of the unit solid, `max p′·m` over it: `|m|` for the ball,
    /// `|m|₁` for the cube, `√(m_x² + m_z²) + |m_y|` for the cylinder `x² + z² ≤ 1`,
    /// `|y| ≤ 1` (which holds the cone too). Its `f64` roundings (a few units of `2⁻⁵³` of
    /// `|m|`) are far inside the margin ([`MARGIN_ULPS`], point 0 of the module docs).
    #[inline]
    fn support(&self, m: [f64; 3]) -> f64 {
        use crate::shapes::transform::UnitBound;
        match self.bound {
            UnitBound::Ball => dot(m, m).sqrt(),
            UnitBound::Cube => m[0].abs() + m[1].abs() + m[2].abs(),
            UnitBound::Cylinder => m[0].hypot(m[2]) + m[1].abs(),
        }
    }
}

/// One object as the BVH sees it.
#[derive(Clone, Copy, Debug)]
struct Bound {
    /// The object id: the sphere's index, or the number of spheres plus the box's.
    id: u32,
    /// A sphere (else a box).
    sphere: bool,
    lo: [f64; 3],
    hi: [f64; 3],
    /// Centre and radius of the bounding ball (for a box: centre and half-diagonal).
    centre: [f64; 3],
    radius: f64,
    /// The frustum-test margin.
    margin: f64,
    /// A placed object's index in [`Bvh::oriented`], else `u32::MAX`.
    oriented: u32,
}

impl Bound {
    /// Whether the tile `view`'s frustum keeps this object with its margin `grow` times
    /// over, and then the least `t` at which a ray of the tile can hit it
    /// ([`TileView::t_min`]). A sphere's ball is the tighter bound (the box holds the
    /// ball): its box's corner farthest along a plane's normal lies `r·|n|₁ ≥ r` beyond
    /// the centre, and the box is no farther than the ball.
    ///
    /// A placed object passes its box's test and then its own shape's
    /// ([`Frustum::excludes_oriented`]): the same planes and margin, so the same argument
    /// (the module docs) that no hit is lost.
    #[inline(always)]
    fn seen(&self, view: &TileView, grow: f64, oriented: &[Oriented]) -> Option<f64> {
        let margin = grow * self.margin;
        if self.sphere {
            (!view.frustum.excludes_ball(self.centre, self.radius, margin))
                .then(|| view.t_min_ball(self.centre, self.radius, margin))
        } else {
            let out = view.frustum.excludes_box(self.lo, self.hi, margin)
                || oriented
                    .get(self.oriented as usize)
                    .is_some_and(|o| view.frustum.excludes_oriented(o, margin));
            (!out).then(|| view.t_min(self.lo, self.hi, margin))
        }
    }
}

/// A node: a leaf holds `count > 0` objects from `first` in [`Bvh::objects`]; an inner
/// node's children are the next node and node `first`.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    margin: f64,
    first: u32,
    count: u32,
    /// An inner node: the axis along which its children's centres are farthest apart
    /// (0, 1, 2), plus 4 when the centre of the child that is the next node is the lower
    /// along it (the other child is node `first`); for walking the nearer child first.
    order: u32,
}

/// The hierarchy.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    objects: Vec<Bound>,
    /// The placed objects' own shapes, by their index among the placed objects.
    oriented: Vec<Oriented>,
    /// `margin_ulps · ε` times `κ`, the greatest condition number of a placed object (1
    /// if none), `κ` itself, and the eye the margins were built for: for the margins of
    /// rays from other origins ([`Bvh::along_ray_from`]).
    eps_kappa: f64,
    kappa: f64,
    e: [f64; 3],
}

/// An object a tile's rays must test: its id, and a lower bound of the `t` at which any
/// of them can hit it ([`TileView::t_min`]).
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// No ray of the tile hits the object at a smaller `t`.
    pub t_min: f64,
    /// The object id (spheres first, then boxes).
    pub id: u32,
}

/// What a tile's rays must test, nearest first: by [`Candidate::t_min`], then id.
#[derive(Clone, Debug, Default)]
pub struct Candidates {
    /// The candidates, ascending.
    pub list: Vec<Candidate>,
    /// The traversal stack, kept between tiles to avoid allocating.
    stack: Vec<u32>,
}

/// What the BVH's visit of a tile knows of the tile's rays `e + t·D`.
#[derive(Clone, Copy, Debug)]
pub struct TileView {
    /// The pyramid of the tile's rays.
    pub frustum: Frustum,
    /// An upper bound of `|D|` over the tile's computed directions.
    pub d_max: f64,
    /// Whether the tile's central ray goes up each axis, for walking nearer nodes first
    /// ([`Bvh::walk`]; the order changes the speed only, never the result).
    pub ahead: [bool; 3],
}

/// `1 − 2⁻⁴⁸`: a distance computed in `f64` by a few roundings (differences, squares, a
/// sum, a square root, a division: under ten units of `2⁻⁵³` in all), times this, is below
/// the exact value.
const ROUND_DOWN: f64 = 1.0 - 1.0 / (1u64 << 48) as f64;

impl TileView {
    /// A lower bound of the `t` at which a ray of the tile can hit an object inside the
    /// box `[lo, hi]` with the given margin: the distance from the eye to the box grown by
    /// the margin, over [`TileView::d_max`].
    ///
    /// **Why it is a lower bound.** A hit of object `o` at the computed `t_o` puts the
    /// point `Q = e + t_o·D` of the computed ray within `δ′` of `o`. For a box, `tnear`
    /// carries `γ₃` of `t|D|` (point 1 of the module docs). For a sphere, the stable form
    /// keeps a root only where its `h = R² − |l|²` is at least `−δh`, and a root of
    /// `a(t − t_c)² = h` puts `Q` at `√(|l|² + h) ≤ √(R² + δh) ≤ R + δh/2R` from the
    /// centre, where `δh/2R ≤ 16ε(|f| + 2R)` for the bound `δh` of `sphere_stable`; the
    /// roundings of `b`, `q` and `t` add a few `ε` of `t|D|`. Either way `δ′` is a few
    /// tens of `ε(|c − e| + R)`, below the margin ([`MARGIN_ULPS`] units), so
    /// `t_o·|D| = |Q − e|` is at least the distance to the grown box, and `|D| ≤ d_max`.
    /// (The margin experiment of `tests/kernels.rs` measures the same: margins of 4 units
    /// lose no hit.)
    #[inline]
    pub fn t_min(&self, lo: [f64; 3], hi: [f64; 3], margin: f64) -> f64 {
        let e = self.frustum.e;
        let mut d2 = 0.0;
        for k in 0..3 {
            // The eye's difference first: exact to half an ulp of the difference, however
            // far from the origin the scene is.
            let gap = ((lo[k] - e[k]) - margin)
                .max((e[k] - hi[k]) - margin)
                .max(0.0);
            d2 += gap * gap;
        }
        d2.sqrt() / self.d_max * ROUND_DOWN
    }

    /// [`TileView::t_min`] for an object inside the ball `|x − c| ≤ r`.
    #[inline]
    pub fn t_min_ball(&self, c: [f64; 3], r: f64, margin: f64) -> f64 {
        let to_c = sub(c, self.frustum.e);
        ((dot(to_c, to_c).sqrt() - r - margin).max(0.0) / self.d_max) * ROUND_DOWN
    }
}

/// Summary of a built BVH, for `render.json`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct BvhInfo {
    /// All nodes.
    pub nodes: usize,
    /// Leaves among them.
    pub leaves: usize,
    /// Longest root-to-leaf path, in nodes.
    pub depth: usize,
}

impl Bvh {
    /// Build the BVH of `scene`'s objects for primary rays from `e` (the eye enters the
    /// margins).
    pub fn build<T: Real>(scene: &RenderScene<T>, e: T::V3) -> Bvh {
        Bvh::build_with_margin(scene, e, MARGIN_ULPS)
    }

    /// [`Bvh::build`] with a margin of `margin_ulps` instead of [`MARGIN_ULPS`] units —
    /// for the tests that show a margin too small to cover rounding does miss hits.
    pub fn build_with_margin<T: Real>(scene: &RenderScene<T>, e: T::V3, margin_ulps: f64) -> Bvh {
        let e = e.to_dvec3().to_array();
        let eps = T::UNIT_ROUNDOFF * margin_ulps;
        let margin =
            |centre: [f64; 3], size: f64| eps * (dot(sub(centre, e), sub(centre, e)).sqrt() + size);
        let spheres = scene.spheres.iter().enumerate().map(|(k, s)| {
            let c = s.center.to_dvec3().to_array();
            let r = s.radius.to_f64();
            Bound {
                id: k as u32,
                sphere: true,
                // Rounded outwards: `c ± R` to nearest could fall half an ulp of |c| inside
                // the sphere, which far from the origin (|c| ≫ |c − e|) the margin, scaled
                // by the distance from the eye, would not cover (a review found an f64
                // scene 6e5 from the origin that lost a hit this way; it is a test now).
                lo: c.map(|x| (x - r).next_down()),
                hi: c.map(|x| (x + r).next_up()),
                centre: c,
                radius: r,
                margin: margin(c, r),
                oriented: u32::MAX,
            }
        });
        let first_box = scene.spheres.len();
        let boxes = scene.boxes.iter().enumerate().map(|(k, b)| {
            let lo = b.min.map(|x| x.to_f64());
            let hi = b.max.map(|x| x.to_f64());
            let centre = std::array::from_fn(|i| 0.5 * (lo[i] + hi[i]));
            let radius = 0.5 * dot(sub(hi, lo), sub(hi, lo)).sqrt();
            Bound {
                id: (first_box + k) as u32,
                sphere: false,
                lo,
                hi,
                centre,
                radius,
                margin: margin(centre, radius),
                oriented: u32::MAX,
            }
        });
        // A placed object: its unit shape's world bound from `M` (`half_extents`, of the
        // run's rounded rows of `A`, rounded outwards like a sphere's), and a margin `κ`
        // times an object's of that size and distance. The margin must hold the hit points
        // its test can give: moved back to world space by `A`, the object-space errors —
        // `e′` and `D′` carry `κγ₃(|e − c| + t|D|)` and the unit shape's own rounding `‖A‖`
        // times a few tens of `ε` of object-space lengths, at most `κ` tens of
        // `ε(|c − e| + R)` (`shapes::transform`) — are within `κ` of the derivation above
        // for a plain object, which [`MARGIN_ULPS`] covers six times over; the bound of
        // the rounded `A` differs from the shape of the rounded `A⁻¹` by `κε` of its size,
        // inside that too. The distance also counts `|e| + |c|`: the lecture's
        // homogeneous form `e′ = A⁻¹e − A⁻¹c` errs by `κγ₄(|e| + |c|)`, relative to the
        // distance from the origin, which far from it is the larger.
        let first_placed = first_box + scene.boxes.len();
        let norm = |a: [f64; 3]| dot(a, a).sqrt();
        let placed = scene.placed.iter().enumerate().map(|(k, o)| {
            let p = &o.placement;
            let c = p.c.to_dvec3().to_array();
            let h = crate::shapes::transform::half_extents_of(
                &p.A.map(|r| r.to_dvec3()),
                o.shape.bound(),
            );
            let radius = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            Bound {
                id: (first_placed + k) as u32,
                sphere: false,
                lo: std::array::from_fn(|i| (c[i] - h[i]).next_down()),
                hi: std::array::from_fn(|i| (c[i] + h[i]).next_up()),
                centre: c,
                radius,
                margin: margin(c, radius + norm(c) + norm(e)) * p.kappa.max(1.0),
                oriented: k as u32,
            }
        });
        let oriented = scene
            .placed
            .iter()
            .map(|o| {
                let rows = o.placement.A.map(|r| r.to_dvec3().to_array());
                Oriented {
                    cols: std::array::from_fn(|j| std::array::from_fn(|i| rows[i][j])),
                    c: o.placement.c.to_dvec3().to_array(),
                    bound: o.shape.bound(),
                }
            })
            .collect();
        let mut objects: Vec<Bound> = spheres.chain(boxes).chain(placed).collect();
        // No objects, no nodes (a leaf of none would read as an inner node).
        let nodes = if objects.is_empty() {
            Vec::new()
        } else {
            build_subtree(&mut objects, 0, &|c, size| margin(c, size))
        };
        let kappa = scene
            .placed
            .iter()
            .fold(1.0f64, |m, o| m.max(o.placement.kappa));
        Bvh {
            nodes,
            objects,
            oriented,
            eps_kappa: eps * kappa,
            kappa,
            e,
        }
    }

    /// The objects a ray from any origin `o` (a shadow or secondary ray leaving a surface)
    /// may hit at `0 < t < t_max`: those whose bound, grown by its margin plus
    /// `margin_ulps · ε · κ · (|centre − o| + half-size + |o|)` (`κ` the greatest
    /// condition number of a placed object), meets the segment `o + t·D`, `0 ≤ t ≤ t_max`.
    /// The margins of [`Bvh::build`] are derived for rays from the eye `e`, where an
    /// object's computed hits lie within tens of `κε(|c − e| + R + |e| + |c|)` of it; the
    /// derivation is the same for any origin, with `o` for `e`, and the added term covers
    /// `|c − o| + |o|` (for a node, its centre is within its half-size of every object's).
    /// It is taken as `1 + κ` times the bound's own margin plus `margin_ulps · ε · κ ·
    /// (|e − o| + |o|)`, which is at least as large (`|c − o| ≤ |c − e| + |e − o|`, and
    /// the margin holds `|c − e|` and the size) and costs no square root a node.
    /// So every object the teaching loop could report hit at such a `t` is visited.
    /// `visit` is called with each one's id, in the walk's order, until it returns true;
    /// the result is whether it did. `stack` is scratch space.
    pub fn along_ray_from(
        &self,
        o: [f64; 3],
        D: [f64; 3],
        t_max: f64,
        stack: &mut Vec<u32>,
        mut visit: impl FnMut(u32) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let norm = |a: [f64; 3]| dot(a, a).sqrt();
        let inv = D.map(|d| 1.0 / d);
        // Rounded up: the f64 sums of a few terms, raised by 2⁻⁴⁸ of themselves.
        let up = 1.0 + 1.0 / (1u64 << 48) as f64;
        let from_o = self.eps_kappa * (norm(sub(self.e, o)) + norm(o)) * up;
        let grow = (1.0 + self.kappa) * up;
        let meets = |lo: [f64; 3], hi: [f64; 3], margin: f64| {
            segment_meets_box(o, D, inv, (lo, hi), margin * grow + from_o, t_max)
        };
        stack.clear();
        stack.push(0);
        while let Some(k) = stack.pop() {
            let node = self.nodes[k as usize];
            if !meets(node.lo, node.hi, node.margin) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for b in &self.objects[first..first + node.count as usize] {
                    if meets(b.lo, b.hi, b.margin) && visit(b.id) {
                        return true;
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(k + 1);
            }
        }
        false
    }

    /// Node count, leaves and depth.
    pub fn info(&self) -> BvhInfo {
        fn depth(nodes: &[Node], k: usize) -> usize {
            let n = nodes[k];
            if n.count > 0 {
                1
            } else {
                1 + depth(nodes, k + 1).max(depth(nodes, n.first as usize))
            }
        }
        BvhInfo {
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.count > 0).count(),
            depth: if self.nodes.is_empty() {
                0
            } else {
                depth(&self.nodes, 0)
            },
        }
    }

    /// Every object a ray of the tile `view` may hit, nearest first, into `out`, with
    /// every margin `grow` times larger: for forms whose hits stray farther from the
    /// objects than the stable forms' (the lecture's discriminant,
    /// [`super::lecture_margin_ulps`]). The nodes and objects tested are counted in
    /// `cost`.
    pub fn cull_grown(
        &self,
        view: &TileView,
        grow: f64,
        out: &mut Candidates,
        cost: &mut TraceCost,
    ) {
        out.list.clear();
        if self.nodes.is_empty() {
            return;
        }
        let frustum = &view.frustum;
        let stack = &mut out.stack;
        stack.clear();
        stack.push(0);
        while let Some(k) = stack.pop() {
            let node = self.nodes[k as usize];
            cost.bvh_nodes_visited += 1;
            if frustum.excludes_box(node.lo, node.hi, grow * node.margin) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for o in &self.objects[first..first + node.count as usize] {
                    cost.frustum_object_tests += 1;
                    if let Some(t_min) = o.seen(view, grow, &self.oriented) {
                        out.list.push(Candidate { t_min, id: o.id });
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(k + 1);
            }
        }
        out.list
            .sort_unstable_by(|a, b| a.t_min.total_cmp(&b.t_min).then(a.id.cmp(&b.id)));
    }
}

/// What a front-to-back walk of the BVH ([`Bvh::walk`]) hands its candidates to: the
/// packets of a tile.
pub trait TileTester {
    /// Test the tile's rays against `chunk` (nearest first, as [`Candidates`]), each ray
    /// keeping its best hit so far, and return the greatest best `t` over the tile's rays
    /// (`+∞` while one of them has no hit): no object that can only be hit farther than
    /// that can change any ray's hit. With `last`, the walk is over (it always ends with
    /// such a call, the chunk empty or not): the rays' hits are final, and the result is
    /// not used.
    fn test(&mut self, chunk: &[Candidate], last: bool) -> f64;
}

/// Candidates a front-to-back walk gathers before the tile's packets test them: the
/// granularity at which the walk learns how far the tile's rays still reach. Each test of
/// a chunk costs every packet its ray set-up again, so it must not be tiny either.
/// Measured (`render.json`'s trace, 1920×1080, best of 5, against 16 in the same run, on
/// scenes of `docs/performance.md`): 8 was 1.15× as fast on the opaque scenes of 100 000
/// and 10⁶ objects, 1.04× on the opaque 1 000, 0.98× on the constant-density 100 000,
/// 0.94× on the default scene and 0.86× on the constant-density 1 000 (one run each; the
/// machine varies by about ±20 %); 64 was 0.42× on the opaque 100 000, where the walk
/// learns too late that the tile's rays have stopped.
pub const CHUNK: usize = 8;

impl Bvh {
    /// Walk the nodes that the tile `view`'s rays may reach, nearest first (children in
    /// the order of the tile's central ray), handing the objects its frustum keeps to
    /// `tester` a [`CHUNK`] at a time, and skip every node and object that no ray of the
    /// tile can reach before the farthest best hit `tester` has reported so far (their
    /// [`TileView::t_min`] is above it). The nodes and objects tested are counted in
    /// `cost`; `out` is scratch space.
    ///
    /// The rays end with what testing every object gives: an object is skipped only when
    /// the tile's frustum excludes it (as in [`Bvh::cull_grown`]), or when every ray of the tile
    /// already has a hit nearer than any hit of that object can be (`t_min` bounds them
    /// from below, and an equal `t` is not skipped, since a lower id wins it).
    #[inline(always)]
    pub fn walk<C: TileTester>(
        &self,
        view: &TileView,
        out: &mut Candidates,
        tester: &mut C,
        cost: &mut TraceCost,
    ) {
        self.walk_grown(view, 1.0, out, tester, cost);
    }

    /// [`Bvh::walk`] with every margin `grow` times its own, for forms whose hits may lie
    /// farther from their objects than the stable forms' (the lecture render,
    /// [`super::lecture_margin_ulps`]): `t_min` stays a lower bound of their hits' `t`
    /// where their hit points lie within the grown margins.
    #[inline(always)]
    pub fn walk_grown<C: TileTester>(
        &self,
        view: &TileView,
        grow: f64,
        out: &mut Candidates,
        tester: &mut C,
        cost: &mut TraceCost,
    ) {
        let Candidates { list: chunk, stack } = out;
        chunk.clear();
        stack.clear();
        if !self.nodes.is_empty() {
            stack.push(0);
        }
        let frustum = &view.frustum;
        let nearest_first =
            |a: &Candidate, b: &Candidate| a.t_min.total_cmp(&b.t_min).then(a.id.cmp(&b.id));
        let mut limit = f64::INFINITY;
        while let Some(k) = stack.pop() {
            let node = self.nodes[k as usize];
            cost.bvh_nodes_visited += 1;
            let margin = grow * node.margin;
            if frustum.excludes_box(node.lo, node.hi, margin)
                || (limit < f64::INFINITY && view.t_min(node.lo, node.hi, margin) > limit)
            {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for o in &self.objects[first..first + node.count as usize] {
                    cost.frustum_object_tests += 1;
                    if let Some(t_min) = o.seen(view, grow, &self.oriented)
                        && t_min <= limit
                    {
                        chunk.push(Candidate { t_min, id: o.id });
                    }
                }
                if chunk.len() >= CHUNK {
                    chunk.sort_unstable_by(nearest_first);
                    limit = tester.test(chunk, false);
                    chunk.clear();
                }
            } else {
                // Push the farther child first, so that the nearer is walked first.
                let axis = (node.order & 3) as usize;
                let first_lower = node.order & 4 != 0;
                if first_lower == view.ahead[axis] {
                    stack.push(node.first);
                    stack.push(k + 1);
                } else {
                    stack.push(k + 1);
                    stack.push(node.first);
                }
            }
        }
        chunk.sort_unstable_by(nearest_first);
        tester.test(chunk, true);
    }
}

impl Bvh {
    /// Every object whose bound, grown by its margin, meets the whole line `e + t·D`
    /// (every `t`, behind the eye too), into `out` in id order: the objects the error
    /// sample must judge a ray against ([`super::measure_error`], which derives why the
    /// margin covers them). `stack` is scratch space.
    pub fn along_line(&self, e: [f64; 3], D: [f64; 3], out: &mut Vec<u32>, stack: &mut Vec<u32>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        stack.clear();
        stack.push(0);
        while let Some(k) = stack.pop() {
            let node = self.nodes[k as usize];
            if !line_meets_box(e, D, node.lo, node.hi, node.margin) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                let leaf = &self.objects[first..first + node.count as usize];
                out.extend(
                    leaf.iter()
                        .filter(|o| line_meets_box(e, D, o.lo, o.hi, o.margin))
                        .map(|o| o.id),
                );
            } else {
                stack.push(node.first);
                stack.push(k + 1);
            }
        }
        out.sort_unstable();
    }
}

/// Whether the line `e + t·D`, for any `t`, meets the box `[lo − m, hi + m]`: the slab
/// test on the whole line, relative to `e`. Its `f64` roundings (a difference and a
/// division per bound) move each `t` by at most `2·2⁻⁵³` of itself, so `tnear` is
/// allowed to pass `tfar` by `2⁻⁴⁸` of their size: a line grazing the grown box is kept.
pub(crate) fn line_meets_box(e: [f64; 3], D: [f64; 3], lo: [f64; 3], hi: [f64; 3], m: f64) -> bool {
    let (mut tnear, mut tfar) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        let (l, h) = (lo[a] - m - e[a], hi[a] + m - e[a]);
        if D[a] == 0.0 {
            if l > 0.0 || h < 0.0 {
                return false;
            }
            continue;
        }
        let (t1, t2) = (l / D[a], h / D[a]);
        tnear = tnear.max(t1.min(t2));
        tfar = tfar.min(t1.max(t2));
    }
    tnear <= tfar + 2f64.powi(-48) * tnear.abs().max(tfar.abs())
}

/// Whether the segment `o + t·D`, `0 ≤ t ≤ t_max`, meets the box `[lo − m, hi + m]`: the
/// slab test relative to `o` with `inv = 1/D` (a product for a division: one more
/// rounding), so `tnear` may pass `tfar` by `2⁻⁴⁸` of their size, as in
/// [`line_meets_box`].
fn segment_meets_box(
    o: [f64; 3],
    D: [f64; 3],
    inv: [f64; 3],
    (lo, hi): ([f64; 3], [f64; 3]),
    m: f64,
    t_max: f64,
) -> bool {
    let (mut tnear, mut tfar) = (0.0f64, t_max);
    for a in 0..3 {
        let (l, h) = (lo[a] - m - o[a], hi[a] + m - o[a]);
        if D[a] == 0.0 {
            if l > 0.0 || h < 0.0 {
                return false;
            }
            continue;
        }
        let (t1, t2) = (l * inv[a], h * inv[a]);
        tnear = tnear.max(t1.min(t2));
        tfar = tfar.min(t1.max(t2));
    }
    tnear <= tfar + 2f64.powi(-48) * tnear.abs().max(tfar.abs())
}

/// The union of the objects' boxes.
fn bounds_of(objects: &[Bound]) -> ([f64; 3], [f64; 3]) {
    objects.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), o| {
            (
                std::array::from_fn(|k| lo[k].min(o.lo[k])),
                std::array::from_fn(|k| hi[k].max(o.hi[k])),
            )
        },
    )
}

/// Half the surface area of a box (the SAH cost of a node is proportional to it).
fn half_area(lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let d = sub(hi, lo).map(|x| x.max(0.0));
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

/// Build the subtree of `objects` (reordered in place, so a leaf's objects are
/// contiguous); `offset` is the position of `objects[0]` in the whole list. Returns the
/// nodes, the subtree's root first; child indices are relative to that root.
fn build_subtree(
    objects: &mut [Bound],
    offset: usize,
    margin: &(dyn Fn([f64; 3], f64) -> f64 + Sync),
) -> Vec<Node> {
    let (lo, hi) = bounds_of(objects);
    let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let half_diagonal = 0.5 * dot(sub(hi, lo), sub(hi, lo)).sqrt();
    // Twice the half-diagonal: an object inside is at most that far from the centre and
    // no larger, so this margin is at least each plain object's own; a placed object's
    // is larger (by its condition number), and counted as it is.
    let node_margin = objects
        .iter()
        .map(|o| o.margin)
        .fold(margin(centre, 2.0 * half_diagonal), f64::max);
    let leaf = |objects: &[Bound]| Node {
        lo,
        hi,
        margin: node_margin,
        first: offset as u32,
        count: objects.len() as u32,
        order: 0,
    };
    if objects.len() <= LEAF_SIZE {
        return vec![leaf(objects)];
    }
    let Some(split) = sah_split(objects) else {
        return vec![leaf(objects)];
    };
    let (left, right) = objects.split_at_mut(split);
    let (left_nodes, right_nodes) = if left.len() + right.len() > PARALLEL_BUILD {
        rayon::join(
            || build_subtree(left, offset, margin),
            || build_subtree(right, offset + split, margin),
        )
    } else {
        (
            build_subtree(left, offset, margin),
            build_subtree(right, offset + split, margin),
        )
    };
    let right_root = 1 + left_nodes.len();
    let mut nodes = Vec::with_capacity(right_root + right_nodes.len());
    let centre_of = |n: &Node| -> [f64; 3] { std::array::from_fn(|k| 0.5 * (n.lo[k] + n.hi[k])) };
    let (c1, c2) = (centre_of(&left_nodes[0]), centre_of(&right_nodes[0]));
    let gap = sub(c2, c1).map(f64::abs);
    let axis = (0..3).fold(0, |a, k| if gap[k] > gap[a] { k } else { a });
    nodes.push(Node {
        lo,
        hi,
        margin: node_margin,
        first: 0, // set below, relative to this root
        count: 0,
        order: axis as u32 | if c1[axis] <= c2[axis] { 4 } else { 0 },
    });
    nodes[0].first = right_root as u32;
    let shift = |mut n: Node, by: usize| {
        if n.count == 0 {
            n.first += by as u32;
        }
        n
    };
    nodes.extend(left_nodes.into_iter().map(|n| shift(n, 1)));
    nodes.extend(right_nodes.into_iter().map(|n| shift(n, right_root)));
    nodes
}

/// The binned-SAH split of `objects`: reorder them so the first `k` go left, return `k`;
/// `None` when no split beats a leaf (all centroids equal, say).
fn sah_split(objects: &mut [Bound]) -> Option<usize> {
    let (clo, chi) = objects.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), o| {
            (
                std::array::from_fn(|k| lo[k].min(o.centre[k])),
                std::array::from_fn(|k| hi[k].max(o.centre[k])),
            )
        },
    );
    // (cost, axis, bin boundary): the cheapest split over all axes; ties keep the first.
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in 0..3 {
        let extent = chi[axis] - clo[axis];
        if extent <= 0.0 {
            continue;
        }
        let bin_of = |o: &Bound| {
            (((o.centre[axis] - clo[axis]) / extent * BINS as f64) as usize).min(BINS - 1)
        };
        let mut count = [0usize; BINS];
        let mut boxes = [([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]); BINS];
        for o in objects.iter() {
            let b = bin_of(o);
            count[b] += 1;
            boxes[b] = (
                std::array::from_fn(|k| boxes[b].0[k].min(o.lo[k])),
                std::array::from_fn(|k| boxes[b].1[k].max(o.hi[k])),
            );
        }
        // Sweep from the right: the area and count of bins b.. .
        let mut right_area = [0.0; BINS];
        let mut right_count = [0usize; BINS];
        let mut acc = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut n = 0;
        for b in (1..BINS).rev() {
            acc = (
                std::array::from_fn(|k| acc.0[k].min(boxes[b].0[k])),
                std::array::from_fn(|k| acc.1[k].max(boxes[b].1[k])),
            );
            n += count[b];
            right_area[b] = half_area(acc.0, acc.1);
            right_count[b] = n;
        }
        let mut acc = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut n = 0;
        for b in 1..BINS {
            acc = (
                std::array::from_fn(|k| acc.0[k].min(boxes[b - 1].0[k])),
                std::array::from_fn(|k| acc.1[k].max(boxes[b - 1].1[k])),
            );
            n += count[b - 1];
            if n == 0 || right_count[b] == 0 {
                continue;
            }
            let cost = half_area(acc.0, acc.1) * n as f64 + right_area[b] * right_count[b] as f64;
            if best.is_none_or(|(c, ..)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    let (cost, axis, boundary) = best?;
    let (lo, hi) = bounds_of(objects);
    // A leaf costs one test per object for every ray that reaches the node; a split costs
    // a node test plus its children's. Keep the leaf when splitting does not pay.
    if objects.len() <= 2 * LEAF_SIZE && cost >= half_area(lo, hi) * objects.len() as f64 {
        return None;
    }
    let extent = chi[axis] - clo[axis];
    let goes_left = |o: &Bound| {
        ((((o.centre[axis] - clo[axis]) / extent * BINS as f64) as usize).min(BINS - 1)) < boundary
    };
    // A stable partition, so the result does not depend on anything but the input order.
    let (mut left, right): (Vec<Bound>, Vec<Bound>) = objects.iter().partition(|o| goes_left(o));
    let k = left.len();
    left.extend(right);
    objects.copy_from_slice(&left);
    Some(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn scene(n: usize) -> RenderScene<f32> {
        let mut text = String::from("[camera]\neye = [0, 0, 30]\n");
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0
        };
        for k in 0..n {
            let (x, y, z) = (uniform(), uniform(), uniform());
            text.push_str(&format!(
                "[[sphere]]\ncenter = [{x}, {y}, {z}]\nradius = 0.3\n"
            ));
            if k % 3 == 0 {
                text.push_str(&format!(
                    "[[box]]\nmin = [{x}, {y}, {z}]\nmax = [{}, {}, {}]\n",
                    x + 0.5,
                    y + 0.2,
                    z + 0.1
                ));
            }
        }
        RenderScene::new(&Scene::parse("t", &text).unwrap())
    }

    #[test]
    fn every_object_is_in_exactly_one_leaf_and_inside_its_nodes() {
        for n in [1, 2, 5, 37, 1000, 9000] {
            let rs = scene(n);
            let bvh = Bvh::build(&rs, glam::Vec3::new(0.0, 0.0, 30.0));
            let total = rs.spheres.len() + rs.boxes.len();
            let mut seen = vec![0; total];
            fn walk(b: &Bvh, k: usize, lo: [f64; 3], hi: [f64; 3], seen: &mut [u32], ns: usize) {
                let n = b.nodes[k];
                for a in 0..3 {
                    assert!(n.lo[a] >= lo[a] && n.hi[a] <= hi[a], "child outside parent");
                }
                if n.count > 0 {
                    assert!(n.count as usize <= 2 * LEAF_SIZE, "leaf of {}", n.count);
                    for o in &b.objects[n.first as usize..(n.first + n.count) as usize] {
                        for a in 0..3 {
                            assert!(o.lo[a] >= n.lo[a] && o.hi[a] <= n.hi[a]);
                        }
                        assert_eq!(o.sphere, (o.id as usize) < ns);
                        seen[o.id as usize] += 1;
                    }
                } else {
                    walk(b, k + 1, n.lo, n.hi, seen, ns);
                    walk(b, n.first as usize, n.lo, n.hi, seen, ns);
                }
            }
            walk(
                &bvh,
                0,
                [f64::NEG_INFINITY; 3],
                [f64::INFINITY; 3],
                &mut seen,
                rs.spheres.len(),
            );
            assert!(seen.iter().all(|&c| c == 1), "n = {n}");
        }
    }

    #[test]
    fn the_build_does_not_depend_on_the_thread_count() {
        let rs = scene(9000);
        let e = glam::Vec3::new(0.0, 0.0, 30.0);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let a = one.install(|| Bvh::build(&rs, e));
        let b = Bvh::build(&rs, e);
        assert_eq!(format!("{:?}", a.nodes), format!("{:?}", b.nodes));
        assert_eq!(format!("{:?}", a.objects), format!("{:?}", b.objects));
    }

    #[test]
    fn a_frustum_keeps_what_is_inside_and_drops_what_is_behind() {
        // Looking down −z from the origin, offsets in [−0.1, 0.1].
        let f = Frustum::new(
            [0.0; 3],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            (-0.1, 0.1),
            (-0.1, 0.1),
        );
        assert!(!f.excludes_ball([0.0, 0.0, -10.0], 0.1, 0.0));
        assert!(
            !f.excludes_ball([1.05, 0.0, -10.0], 0.1, 0.0),
            "touches the plane x = 0.1·10"
        );
        assert!(f.excludes_ball([1.5, 0.0, -10.0], 0.1, 0.0));
        assert!(
            f.excludes_ball([0.0, 0.0, 10.0], 0.5, 0.0),
            "behind the eye"
        );
        assert!(
            !f.excludes_ball([0.0, 0.0, 0.9], 1.0, 0.0),
            "behind, but touching the eye"
        );
        assert!(
            !f.excludes_ball([0.0, 0.0, 0.5], 1.0, 0.0),
            "contains the eye"
        );
        assert!(!f.excludes_box([-1.0, -1.0, -11.0], [-0.9, 1.0, -9.0], 0.0));
        assert!(f.excludes_box([2.0, 2.0, -11.0], [3.0, 3.0, -9.0], 0.0));
        // A tile one column wide is a wedge: only the margin widens it.
        let w = Frustum::new(
            [0.0; 3],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            (0.0, 0.0),
            (-0.1, 0.1),
        );
        assert!(!w.excludes_ball([0.05, 0.0, -10.0], 0.1, 0.0));
        assert!(w.excludes_ball([0.2, 0.0, -10.0], 0.1, 0.05));
        assert!(!w.excludes_ball([0.2, 0.0, -10.0], 0.1, 0.11));
    }
}
