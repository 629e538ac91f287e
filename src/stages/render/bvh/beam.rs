//! A tile's shadow rays towards one light, walked through the BVH together.
//!
//! The shadow rays of neighbouring pixels towards one point light all end at the light:
//! they lie in a pyramid with its apex at the light, through the rays' origins — the
//! *beam*, as a tile's primary rays lie in a pyramid from the eye ([`super::Frustum`]).
//! Towards a directional light they are parallel, and lie in a prism along the light's
//! direction. The BVH is walked once per beam ([`Bvh::in_beam`]): a node or an object
//! whose bound lies outside one of the beam's planes by more than its margin can block
//! none of the tile's rays, and the rest are the beam's candidates. Each ray then asks
//! only those, with the teaching loop's own intersection functions, whether one of them
//! is hit before the light; since a ray is blocked exactly when some object is, the
//! answer is the one-ray walk's ([`Bvh::along_ray_from`]) and the loop's over every
//! object, bit for bit, in any order the candidates are asked.
//!
//! **No lost blocker.** A shadow ray from `o` with the run's rounded direction `D` is the
//! segment `o + t·D`, `0 < t < 1`, towards a point light. Its end `q = o + D` is not
//! exactly the light `ℓ` (`D` was rounded), but within `ρ = max |q − ℓ|` of it, so every
//! point `(1 − t)o + t·q` of the segment is within `t·ρ ≤ ρ` of `(1 − t)o + t·ℓ`, a point
//! of the pyramid (which is convex and holds every `o` and `ℓ`). An object the teaching
//! loop reports hit along the segment has that hit within the margins of
//! [`Bvh::along_ray_from`] (its bound's margin `1 + κ` times over, plus
//! `ε·κ·(|e − o| + |o|)` for the origin) of the object itself, in distance: for a box
//! and a placed object of its bounding box, for a sphere of its ball — the premise the
//! primary rays' frustum test of a sphere's ball rests on too (point 1 of the BVH's
//! module docs: a computed sphere hit lies within a few tens of `ε(|c − e| + R)` of the
//! sphere). Grown by those margins, the greatest over the block's origins (over the
//! corners of their bounding box, which the caller passes instead), and by `ρ`,
//! the bound meets the pyramid. Towards a directional light the segments are half-lines
//! along the one rounded `D` all the block's rays share; the prism's sides are parallel
//! to `D` up to their rounding, so a ray drifts out of them by a few `2⁻⁵³` of the
//! distance travelled, which an object's own margin (at least `2⁻⁴⁵` of its distance
//! from the eye) and the origin's term cover. The planes are computed in `f64` relative
//! to the apex (or to the first origin), so their roundings are a few units of `2⁻⁵³` of
//! the distances involved: an object's own margin covers them, and the beam's slack and
//! [`Bvh::in_beam`]'s term for the distance from the eye to the apex the rest.

#![allow(non_snake_case)] // The lecture's symbols: D.

use super::{Bvh, cross, dot, sub, unit};

/// The most planes a beam has: four sides, a near and a far cap.
const PLANES: usize = 6;

/// The region a tile's shadow rays towards one light lie in ([`Beam::towards_point`],
/// [`Beam::towards_direction`]): the points `x` with `n·(x − r) ≥ h` for each of its
/// planes `(n, h)`, `n` a unit normal pointing inwards.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    /// The point the planes are written from: the light, or the first origin.
    r: [f64; 3],
    /// The planes, `count` of them.
    planes: [([f64; 3], f64); PLANES],
    count: usize,
    /// How far beyond the planes the rays may reach: `ρ` for a point light, plus the
    /// origins' term of [`Bvh::along_ray_from`]'s margin and the planes' own rounding.
    slack: f64,
}

/// `1 + 2⁻⁴⁸`: a sum of a few positive terms computed in `f64`, times this, is above the
/// exact value.
const ROUND_UP: f64 = 1.0 + 1.0 / (1u64 << 48) as f64;

/// `2⁻⁴⁶`: the planes' rounding, relative to the distances they are written over (a unit
/// normal from a cross product and a division errs by a few `2⁻⁵³` in angle, and each
/// dot product by a few `2⁻⁵³` of its terms), sixteen times over.
const PLANE_ROUNDING: f64 = 1.0 / (1u64 << 46) as f64;

impl Beam {
    /// The pyramid from a point light at `light` through `points`: the rays' origins, or
    /// any points whose convex hull holds them (the corners of their bounding box), and
    /// `rho` the farthest any ray's end `q = o + D` (the light, as the run's rounded `D`
    /// reaches it) lies from the light. Its axis `a` is the mean direction from the light
    /// to the points; each point `w = x − ℓ` has `A = w·b₁/w·a` and `B = w·b₂/w·a` across
    /// it, and the four sides bound `A` and `B` to their least and greatest, the caps `w·a`
    /// to `[0, max]`. A point of the hull has `A`, `B` and `w·a` within those of the points
    /// (`A` and `B`, ratios of linear functions with `w·a > 0`, have their extremes over a
    /// polytope at its vertices; `w·a` is linear), so the pyramid holds every origin.
    /// `None` when a point lies more than about 75° off the axis (the pyramid would be too
    /// wide to cull) or is the light itself: the caller walks those rays one at a time.
    pub fn towards_point(light: [f64; 3], points: &[[f64; 3]], rho: f64) -> Option<Beam> {
        // The axis: the sum of the `w`, which for a tile's points (neighbours, seen from
        // the light within a few degrees of each other) is as good as the mean of the unit
        // `w` and costs no square root a point.
        let mut axis = [0.0; 3];
        for o in points {
            let w = sub(*o, light);
            axis = std::array::from_fn(|k| axis[k] + w[k]);
        }
        let a = unit(axis);
        if a.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let (b1, b2) = across(a);
        let (mut A, mut B, mut far) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
            0.0f64,
        );
        for o in points {
            let w = sub(*o, light);
            let z = dot(w, a);
            // z > |w|/4, squared: within arccos(1/4) ≈ 75.5° of the axis (an origin at
            // the light fails it).
            if !(z > 0.0 && 16.0 * z * z > dot(w, w)) {
                return None;
            }
            let inv_z = 1.0 / z;
            let (x, y) = (dot(w, b1) * inv_z, dot(w, b2) * inv_z);
            A = (A.0.min(x), A.1.max(x));
            B = (B.0.min(y), B.1.max(y));
            far = far.max(z);
        }
        let side =
            |b: [f64; 3], k: f64, s: f64| unit(std::array::from_fn(|i| s * (b[i] - k * a[i])));
        let planes = [
            (side(b1, A.0, 1.0), 0.0),
            (side(b1, A.1, -1.0), 0.0),
            (side(b2, B.0, 1.0), 0.0),
            (side(b2, B.1, -1.0), 0.0),
            (a, 0.0),
            (a.map(|x| -x), -far),
        ];
        if planes.iter().any(|(n, _)| n.iter().any(|x| !x.is_finite())) {
            return None;
        }
        let norm_inf = |p: [f64; 3]| p.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        Some(Beam {
            r: light,
            planes,
            count: PLANES,
            slack: (rho + PLANE_ROUNDING * (far + 3.0 * norm_inf(light))) * ROUND_UP,
        })
    }

    /// The prism along `D` (towards a directional light, the rounded direction all the
    /// tile's shadow rays share) through the rays' `origins` (or points whose convex hull
    /// holds them: each plane's distance is linear, so its extremes are at the points):
    /// two pairs of sides parallel to `D` bounding the points across it, and a near cap
    /// behind the nearest along it. `None` for no points or a `D` of zero or non-finite
    /// length.
    pub fn towards_direction(D: [f64; 3], origins: &[[f64; 3]]) -> Option<Beam> {
        let r = *origins.first()?;
        let d = unit(D);
        if d.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let (b1, b2) = across(d);
        let (mut x, mut y, mut z) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for o in origins {
            let w = sub(*o, r);
            let (p, q, s) = (dot(w, b1), dot(w, b2), dot(w, d));
            x = (x.0.min(p), x.1.max(p));
            y = (y.0.min(q), y.1.max(q));
            z = (z.0.min(s), z.1.max(s));
        }
        let neg = |v: [f64; 3]| v.map(|c| -c);
        let mut planes = [([0.0; 3], 0.0); PLANES];
        planes[..5].copy_from_slice(&[
            (b1, x.0),
            (neg(b1), -x.1),
            (b2, y.0),
            (neg(b2), -y.1),
            (d, z.0),
        ]);
        let norm_inf = |p: [f64; 3]| p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let width = (x.1 - x.0).max(y.1 - y.0).max(z.1 - z.0);
        Some(Beam {
            r,
            planes,
            count: 5,
            slack: PLANE_ROUNDING * (width + 3.0 * norm_inf(r)) * ROUND_UP,
        })
    }

    /// The ball `|x − c| ≤ R` lies outside one plane by more than `margin`.
    #[inline]
    fn excludes_ball(&self, c: [f64; 3], R: f64, margin: f64) -> bool {
        let to_c = sub(c, self.r);
        self.planes[..self.count]
            .iter()
            .any(|(n, h)| dot(*n, to_c) < h - (R + margin))
    }

    /// The box `[lo, hi]` lies outside one plane by more than `margin`.
    #[inline]
    fn excludes_box(&self, lo: [f64; 3], hi: [f64; 3], margin: f64) -> bool {
        self.planes[..self.count].iter().any(|(n, h)| {
            // The corner farthest along the inward normal, relative to `r`.
            let p: [f64; 3] = std::array::from_fn(|k| if n[k] >= 0.0 { hi[k] } else { lo[k] });
            dot(*n, sub(p, self.r)) < h - margin
        })
    }
}

/// Two unit vectors across the unit `a`, and `a`, make a right-handed orthonormal frame.
fn across(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    // The axis `a` is least along: a cross product with it is far from zero.
    let k = (0..3)
        .min_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(0);
    let mut e = [0.0; 3];
    e[k] = 1.0;
    let b1 = unit(cross(a, e));
    (b1, cross(a, b1))
}

impl Bvh {
    /// The objects that may block a shadow ray of `beam` from an origin in the convex hull
    /// of `origins`: those whose bound, grown by the margin of [`Bvh::along_ray_from`] for
    /// the worst of the points (its origin term `|e − o| + |o|` is convex in `o`, so no
    /// point of the hull is worse than the worst vertex) and by the beam's slack, is inside every plane of the beam (the module
    /// docs derive why no blocker is left out), into `out` in the walk's order. `stack` is
    /// scratch space.
    pub fn in_beam(
        &self,
        beam: &Beam,
        origins: &[[f64; 3]],
        out: &mut Vec<u32>,
        stack: &mut Vec<u32>,
    ) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        let norm = |a: [f64; 3]| dot(a, a).sqrt();
        let from_o = origins
            .iter()
            .fold(0.0f64, |m, o| m.max(norm(sub(self.e, *o)) + norm(*o)));
        let from_o = self.eps_kappa * from_o * ROUND_UP;
        let grow = (1.0 + self.kappa) * ROUND_UP;
        let extra = from_o + beam.slack + PLANE_ROUNDING * norm(sub(self.e, beam.r));
        stack.clear();
        stack.push(0);
        while let Some(k) = stack.pop() {
            let node = self.nodes[k as usize];
            if beam.excludes_box(node.lo, node.hi, node.margin * grow + extra) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for b in &self.objects[first..first + node.count as usize] {
                    let m = b.margin * grow + extra;
                    let out_of_beam = if b.sphere {
                        beam.excludes_ball(b.centre, b.radius, m)
                    } else {
                        beam.excludes_box(b.lo, b.hi, m)
                    };
                    if !out_of_beam {
                        out.push(b.id);
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(k + 1);
            }
        }
    }
}
