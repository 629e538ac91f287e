//! Which spheres matter to a pixel's line, without solving every sphere: the sphere
//! stage's bounding-volume hierarchy over the scene's spheres.
//!
//! A pixel of the stage needs, of all the spheres, three things: each form's nearest hit,
//! whether some sphere is in its tangency band, and, where a form misses, the sphere
//! "closest to being hit" (the largest `disc/4aR²` that form computes) for the case map
//! and the `disc` channel. Solving every sphere for every pixel costs pixels × spheres
//! (62 s for 10 000 spheres at 320 × 240). [`SphereIndex::candidates`] gives the spheres
//! the first two can depend on; [`SphereIndex::closest`] finds the third by a best-first
//! search. Both are conservative by derived margins, so the stage's files are the same
//! bytes as with every sphere solved (`tests/sphere.rs` compares them).
//!
//! **Which spheres can matter** (`d` the distance from the centre to the line `e + t·D`,
//! `F = |e − c|`, `γₙ` of the run's precision; the bounds are those the solvers document):
//!
//! - The lecture form and Press's keep roots only where their computed `disc ≥ 0`. With
//!   `|δdisc| ≤ γ₁₂(b² + 4a(F² + R²))` and `b² ≤ 4aF²`, the exact `4a(R² − d²)` is then
//!   at least `−4aγ₁₂(2F² + R²)`: `d² ≤ (1 + γ₁₂)R² + 2γ₁₂F²`.
//! - The stable form and Hearn and Baker's keep roots only where their computed `h ≥ 0`,
//!   and `h` is within `δh = γ₁₆(R + d)(F + R + d)` of `R² − d²`: `d ≤ R + γ₁₆(F + R + d)`.
//! - The tangency band is `|h_ref| ≤ 2δh`, so `d ≤ R + 2γ₁₆(F + R + d)`; the reference's
//!   own hits lie inside it.
//!
//! [`reach`] covers all three with a factor 2 on each bound, plus the `f64` roundings of
//! computing `d` and `F` here. The solvers' bounds are first order: `δh` assumes the
//! error of `l` (about `14εF`) small beside `R + |l|`, and a review measured the stable
//! form's `h` up to 2.6 `δh` from `R² − d²` for spheres smaller than that (`R < 14εF`),
//! so the stable reach adds `64εF` and the closeness bound below `(32εF)²/R²`. (The
//! lecture form's `√(4γ₁₂)·F`, far wider, covered it already.) A node is walked when
//! the line meets its box of centres grown by the reach of its largest sphere at its
//! farthest corner.
//!
//! **Closest to being hit.** The stage keeps, on a miss of form `F`, the sphere with the
//! largest `disc/(4aR²)` as `F` computes it (ties to the highest id, as `Iterator::max_by`
//! keeps the last). That value is `1 − d²/R²` up to the form's rounding: at most
//! `(2γ₁₆(R + F)(2F + R) + (32εF)²)/R²` above it for the stable form (`δh`, with `d ≤ F`,
//! and the second-order term above), and
//! `2γ₁₂(2F² + R²)/R²` for the lecture form (`|δdisc|/4a`, `a` rounded by `γ₃`), and a
//! relative `16u` for the final roundings. A node's upper bound takes the least `d`, the
//! largest `R` for `1 − d²/R²` and the least for the rounding terms
//! ([`SphereIndex::closest`]); nodes are opened best bound first, and the search stops
//! when the best bound left is below the best score found.
#![allow(non_snake_case)] // D, R, F are the lecture's symbols.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::{SphereAt, SphereSolve, SphereSolver, T_MIN_PRIMARY};
use crate::precision::{Real, Vector3};

/// Spheres a leaf holds at most.
const LEAF_SIZE: usize = 4;

/// One node: the box of its spheres' centres and the range of their radii; a leaf holds
/// `count > 0` spheres from `first` in [`SphereIndex::order`], an inner node has its
/// children at the next index and at `first`.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    r_lo: f64,
    r_hi: f64,
    first: u32,
    count: u32,
}

/// The hierarchy over a scene's spheres at the run's precision (their centres and radii
/// as the run rounded them, exactly in `f64`).
#[derive(Clone, Debug)]
pub struct SphereIndex {
    nodes: Vec<Node>,
    /// Sphere ids in leaf order.
    order: Vec<u32>,
    centres: Vec<[f64; 3]>,
    radii: Vec<f64>,
    /// `γ₁₂` and `γ₁₆` of the run's precision, and its unit roundoff.
    g12: f64,
    g16: f64,
    u: f64,
}

/// `|a|` of an `f64` triple.
fn length(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// `a − b`.
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The distance from `p` to the line through `e` along the unit `u`.
fn line_distance(e: [f64; 3], u: [f64; 3], p: [f64; 3]) -> f64 {
    let f = sub(p, e);
    let s = f[0] * u[0] + f[1] * u[1] + f[2] * u[2];
    length([f[0] - s * u[0], f[1] - s * u[1], f[2] - s * u[2]])
}

/// The greatest distance from `e` to a point of the box `[lo, hi]`.
fn farthest(e: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let far = |k: usize| (lo[k] - e[k]).abs().max((hi[k] - e[k]).abs());
    length([far(0), far(1), far(2)])
}

impl SphereIndex {
    /// Build the hierarchy over `spheres` (ids are their positions): median splits on the
    /// longest axis of the centres' box, ties by id, so the same spheres give the same
    /// tree.
    pub fn new<T: Real>(spheres: &[SphereAt<T>]) -> SphereIndex {
        let centres: Vec<[f64; 3]> = spheres
            .iter()
            .map(|s| s.center.to_array().map(Real::to_f64))
            .collect();
        let radii = spheres.iter().map(|s| s.radius.to_f64()).collect();
        let mut index = SphereIndex {
            nodes: Vec::new(),
            order: (0..spheres.len() as u32).collect(),
            centres,
            radii,
            g12: T::gamma_n(12).to_f64(),
            g16: T::gamma_n(16).to_f64(),
            u: T::UNIT_ROUNDOFF,
        };
        if !spheres.is_empty() {
            let mut order = std::mem::take(&mut index.order);
            index.build(&mut order, 0);
            index.order = order;
        }
        index
    }

    /// Add the subtree of `ids` (which start at `offset` in the order) and return its
    /// node's index.
    fn build(&mut self, ids: &mut [u32], offset: usize) -> usize {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let (mut r_lo, mut r_hi) = (f64::INFINITY, 0.0f64);
        for &id in ids.iter() {
            let c = self.centres[id as usize];
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
            r_lo = r_lo.min(self.radii[id as usize]);
            r_hi = r_hi.max(self.radii[id as usize]);
        }
        let k = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            r_lo,
            r_hi,
            first: offset as u32,
            count: ids.len() as u32,
        });
        if ids.len() <= LEAF_SIZE {
            return k;
        }
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        let centres = &self.centres;
        ids.sort_unstable_by(|&a, &b| {
            centres[a as usize][axis]
                .total_cmp(&centres[b as usize][axis])
                .then(a.cmp(&b))
        });
        let mid = ids.len() / 2;
        let (left, right) = ids.split_at_mut(mid);
        self.build(left, offset);
        let second = self.build(right, offset + mid);
        self.nodes[k].first = second as u32;
        self.nodes[k].count = 0;
        k
    }

    /// The distance within which the line must pass the centre of a sphere of radius `R`
    /// at distance `F` from the eye for the sphere to matter (module docs), with the `f64`
    /// roundings of this module's distances: `scale` bounds the coordinates involved.
    fn reach(&self, R: f64, F: f64, scale: f64) -> f64 {
        let (g12, g16) = (2.0 * self.g12, 2.0 * self.g16);
        let lecture = ((1.0 + g12) * R * R + 2.0 * g12 * F * F).sqrt();
        // δh is first order; `l` itself carries about 14uF, which for a sphere smaller
        // than that moves `d` by as much again: the second term.
        let stable = (R + 2.0 * g16 * (F + R)) / (1.0 - 2.0 * g16) + 64.0 * self.u * F;
        // Computing d and F here: a few roundings of numbers up to `scale + F`.
        let here = 64.0 * f64::EPSILON * (scale + F + R);
        lecture.max(stable) * (1.0 + 1e-9) + here
    }

    /// Every sphere that can matter to the line `e + t·D` (module docs), in id order, into
    /// `out`; `stack` is scratch space.
    pub fn candidates(&self, e: [f64; 3], D: [f64; 3], out: &mut Vec<u32>, stack: &mut Vec<u32>) {
        out.clear();
        stack.clear();
        if self.nodes.is_empty() {
            return;
        }
        let len = length(D);
        let u = D.map(|x| x / len);
        let e_size = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        stack.push(0);
        while let Some(k) = stack.pop() {
            let n = self.nodes[k as usize];
            let scale = e_size + n.lo.iter().chain(&n.hi).fold(0.0f64, |m, x| m.max(x.abs()));
            let g = self.reach(n.r_hi, farthest(e, n.lo, n.hi), scale);
            if !crate::stages::render::bvh::line_meets_box(e, D, n.lo, n.hi, g) {
                continue;
            }
            if n.count == 0 {
                stack.push(n.first);
                stack.push(k + 1);
                continue;
            }
            let first = n.first as usize;
            for &id in &self.order[first..first + n.count as usize] {
                let c = self.centres[id as usize];
                let R = self.radii[id as usize];
                let F = length(sub(c, e));
                let scale = e_size + c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                if line_distance(e, u, c) <= self.reach(R, F, scale) {
                    out.push(id);
                }
            }
        }
        out.sort_unstable();
    }

    /// On a miss of the form `solver` (`lecture`: the lecture form's rounding, else the
    /// stable form's), the sphere with the largest [`closeness`] along `e + t·D`, ties to
    /// the highest id, and its solve: what the maximum over every sphere gives, found
    /// best first (module docs). `None` without spheres.
    pub fn closest<T: Real>(
        &self,
        spheres: &[SphereAt<T>],
        e: T::V3,
        D: T::V3,
        solver: SphereSolver<T>,
        lecture: bool,
    ) -> Option<(usize, SphereSolve<T>)> {
        if self.nodes.is_empty() {
            return None;
        }
        let e64 = e.to_array().map(Real::to_f64);
        let D64 = D.to_array().map(Real::to_f64);
        let len = length(D64);
        let u = D64.map(|x| x / len);
        let t_min = T::from_f64(T_MIN_PRIMARY);
        let bound = |n: &Node| self.upper(n, e64, u, lecture);
        let mut heap = BinaryHeap::new();
        heap.push(Open(bound(&self.nodes[0]), 0));
        let mut best: Option<(f64, usize, SphereSolve<T>)> = None;
        while let Some(Open(upper, k)) = heap.pop() {
            if best.is_some_and(|(score, ..)| upper < score) {
                break;
            }
            let n = self.nodes[k as usize];
            if n.count == 0 {
                for child in [k + 1, n.first] {
                    heap.push(Open(bound(&self.nodes[child as usize]), child));
                }
                continue;
            }
            let first = n.first as usize;
            for &id in &self.order[first..first + n.count as usize] {
                let s = &spheres[id as usize];
                let solve = solver(e, D, s.center, s.radius, t_min);
                let score = closeness(&solve, s.radius);
                let better = best.is_none_or(|(b, b_id, _)| {
                    score.total_cmp(&b).then((id as usize).cmp(&b_id)) == Ordering::Greater
                });
                if better {
                    best = Some((score, id as usize, solve));
                }
            }
        }
        best.map(|(_, id, solve)| (id, solve))
    }
}

impl SphereIndex {
    /// An upper bound of the closeness any sphere of node `n` can be computed with along
    /// the line through `e` along the unit `u`, by the lecture form (`lecture`) or the
    /// stable one (module docs).
    fn upper(&self, n: &Node, e: [f64; 3], u: [f64; 3], lecture: bool) -> f64 {
        let mid = [0, 1, 2].map(|k| 0.5 * (n.lo[k] + n.hi[k]));
        let half = 0.5 * length(sub(n.hi, n.lo));
        let d = (line_distance(e, u, mid) - half).max(0.0) * (1.0 - 1e-9);
        let F = farthest(e, n.lo, n.hi) * (1.0 + 1e-9);
        let base = 1.0 - (d * d) / (n.r_hi * n.r_hi);
        let rounding = if lecture {
            2.0 * self.g12 * (2.0 * F * F + n.r_hi * n.r_hi)
        } else {
            let second_order = 32.0 * self.u * F;
            2.0 * self.g16 * (n.r_hi + F) * (2.0 * F + n.r_hi) + second_order * second_order
        } / (n.r_lo * n.r_lo);
        let upper = base + rounding + 16.0 * self.u * (base.abs() + rounding + 1.0);
        let upper = upper + 1e-12 * (upper.abs() + 1.0);
        if upper.is_nan() { f64::INFINITY } else { upper }
    }
}

/// How close a solve's line comes to being a hit, as the stage ranks misses: `h/R²` =
/// `disc/(4aR²)` as the form computed `disc` (1 through the centre, 0 tangent, negative
/// outside).
pub fn closeness<T: Real>(solve: &SphereSolve<T>, R: T) -> f64 {
    solve.disc.to_f64() / (4.0 * solve.a.to_f64() * R.to_f64().powi(2))
}

/// A node to open, by its upper bound (greatest first).
struct Open(f64, u32);

impl PartialEq for Open {
    fn eq(&self, other: &Open) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Open) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Open {
    fn cmp(&self, other: &Open) -> Ordering {
        self.0.total_cmp(&other.0).then(other.1.cmp(&self.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::sphere::{sphere_lecture, sphere_stable};
    use glam::Vec3;

    #[test]
    fn a_sphere_is_never_computed_closer_than_its_bound_says() {
        // Far, tiny and huge spheres in f32, lines near and far: the computed closeness
        // of both forms stays under the bound of a leaf holding the sphere alone, and
        // without its rounding terms the bound would fail (the lecture form's noise);
        // and every sphere a form finds roots on is a candidate of the line.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = |lo: f64, hi: f64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        let (mut beyond_base, mut rooted) = (0, 0);
        for _ in 0..20_000 {
            let F = 10f64.powf(uniform(-1.0, 5.0));
            let R = F * 10f64.powf(uniform(-7.0, 0.5));
            let c = Vec3::new(uniform(-1e3, 1e3) as f32, uniform(-1e3, 1e3) as f32, 0.0);
            let dir = Vec3::new(uniform(-1.0, 1.0) as f32, uniform(-1.0, 1.0) as f32, 1.0);
            let e = c + dir.normalize() * F as f32;
            let miss = R * 10f64.powf(uniform(-3.0, 2.0));
            let side = Vec3::new(1.0, 0.0, 0.0) * miss as f32;
            let D = (c + side - e) * uniform(0.1, 10.0) as f32;
            let sphere = SphereAt {
                center: c,
                radius: R as f32,
            };
            let index = SphereIndex::new(&[sphere]);
            let e64 = e.to_array().map(f64::from);
            let D64 = D.to_array().map(f64::from);
            let len = length(D64);
            let u = D64.map(|x| x / len);
            for (lecture, solver) in [
                (true, sphere_lecture::<f32> as SphereSolver<f32>),
                (false, sphere_stable::<f32>),
            ] {
                let solve = solver(e, D, c, R as f32, 0.0);
                let score = closeness(&solve, R as f32);
                let upper = index.upper(&index.nodes[0], e64, u, lecture);
                assert!(
                    score <= upper,
                    "{score} over {upper}: F {F}, R {R}, lecture {lecture}"
                );
                let n = index.nodes[0];
                let d = line_distance(e64, u, n.lo);
                beyond_base += usize::from(score > 1.0 - d * d / (n.r_hi * n.r_hi));
            }
            // A sphere any form finds roots on is a candidate of the line.
            let (mut ids, mut stack) = (Vec::new(), Vec::new());
            index.candidates(e64, D64, &mut ids, &mut stack);
            for form in crate::stages::sphere::SphereForm::ALL {
                let solve = form.solver::<f32>()(e, D, c, R as f32, 0.0);
                if solve.roots.is_some() {
                    assert_eq!(ids, [0], "{form:?} has roots: F {F}, R {R}, d {miss}");
                    rooted += 1;
                }
            }
        }
        assert!(beyond_base > 100, "{beyond_base} scores above 1 − d²/R²");
        assert!(rooted > 1000, "{rooted} solves with roots");
    }
}
