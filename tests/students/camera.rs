//! Assignments 1 and 2: the camera frame, the image plane and each pixel's ray.

use super::Mistake;
use super::scene::CameraSpec;
use super::vec3::{V3, add, cross, normalise, scale, sub};

pub struct Camera {
    pub eye: V3,
    pub big_n: V3,
    pub n: V3,
    pub big_u: V3,
    pub u: V3,
    pub v: V3,
    pub h: f64,
    pub w: f64,
    pub c: V3,
    pub l: V3,
    pub x: usize,
    pub y: usize,
}

/// A pixel's ray: p(t) = e + t·D, with D = s − e.
pub struct Ray {
    pub s: V3,
    pub origin: V3,
    pub dir: V3,
}

impl Camera {
    pub fn new(spec: &CameraSpec, mistakes: &[Mistake]) -> Camera {
        let has = |m| mistakes.contains(&m);
        let e = spec.eye;
        // N = e − COI, n = N/|N|: n points from the scene to the eye
        let big_n = if has(Mistake::NFlipped) {
            sub(spec.coi, e)
        } else {
            sub(e, spec.coi)
        };
        let n = normalise(big_n);
        // U = V_up × n, u = U/|U|
        let big_u = if has(Mistake::CrossOrder) {
            cross(n, spec.up)
        } else {
            cross(spec.up, n)
        };
        let mut u = if has(Mistake::UNotNormalised) {
            big_u
        } else {
            normalise(big_u)
        };
        // v = n × u
        let mut v = cross(n, u);
        if has(Mistake::UvSwapped) {
            std::mem::swap(&mut u, &mut v);
        }
        // H = 2·d·tan(θv/2), W = aspect·H
        let d = spec.distance;
        let h = 2.0 * d * (spec.fov_y.to_radians() / 2.0).tan();
        let w = spec.aspect * h;
        // C = e − d·n, the image plane's centre; L = C − u·W/2 − v·H/2, its lower-left corner
        let c = sub(e, scale(n, d));
        let l = sub(sub(c, scale(u, w / 2.0)), scale(v, h / 2.0));
        let [x, y] = spec.resolution;
        Camera {
            eye: e,
            big_n,
            n,
            big_u,
            u,
            v,
            h,
            w,
            c,
            l,
            x,
            y,
        }
    }

    /// The ray of pixel (i, j), j = 0 the bottom row (unless the student counts from the top).
    pub fn ray(&self, i: usize, j: usize, mistakes: &[Mistake]) -> Ray {
        let row = if mistakes.contains(&Mistake::RowsFromTop) {
            self.y - 1 - j
        } else {
            j
        };
        // the pixel's centre, (i+½, j+½); the corner without the ½
        let half = if mistakes.contains(&Mistake::HalfPixel) {
            0.0
        } else {
            0.5
        };
        let fx = (i as f64 + half) * self.w / self.x as f64;
        let fy = (row as f64 + half) * self.h / self.y as f64;
        // s = L + u·(i+½)·W/X + v·(j+½)·H/Y
        let s = add(add(self.l, scale(self.u, fx)), scale(self.v, fy));
        Ray {
            s,
            origin: self.eye,
            dir: sub(s, self.eye),
        }
    }

    /// Every pixel once, rows from the bottom.
    pub fn pixels(&self) -> Vec<(usize, usize)> {
        let mut all = Vec::with_capacity(self.x * self.y);
        for j in 0..self.y {
            for i in 0..self.x {
                all.push((i, j));
            }
        }
        all
    }
}
