//! Orthographic projection from world space onto a diagram.

use glam::DVec3;

use super::canvas::Pt;

/// An orthographic view: world points are projected onto the plane spanned by `right`
/// and `up` (unit, orthogonal) and scaled uniformly into a pixel rectangle, y down.
#[derive(Clone, Copy, Debug)]
pub struct View {
    right: DVec3,
    up: DVec3,
    /// Pixels per world unit.
    scale: f64,
    /// World-plane coordinates of the rectangle's centre.
    center: (f64, f64),
    /// Pixel centre of the rectangle.
    pixel_center: (f64, f64),
}

impl View {
    /// The view along `right × up` that fits every point of `points` into the pixel
    /// rectangle `(x, y, w, h)` with uniform scale (the same scale on both axes, so
    /// circles stay circles and angles stay angles).
    pub fn fit(right: DVec3, up: DVec3, points: &[DVec3], rect: (f32, f32, f32, f32)) -> View {
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in points {
            let (a, b) = (p.dot(right), p.dot(up));
            lo = (lo.0.min(a), lo.1.min(b));
            hi = (hi.0.max(a), hi.1.max(b));
        }
        if !lo.0.is_finite() {
            lo = (-1.0, -1.0);
            hi = (1.0, 1.0);
        }
        // A degenerate extent (one point, or a line) still gets a finite scale.
        let span = (hi.0 - lo.0)
            .max(1e-9 * (1.0 + hi.0.abs()))
            .max(f64::MIN_POSITIVE);
        let span_y = (hi.1 - lo.1)
            .max(1e-9 * (1.0 + hi.1.abs()))
            .max(f64::MIN_POSITIVE);
        let (x, y, w, h) = (
            f64::from(rect.0),
            f64::from(rect.1),
            f64::from(rect.2),
            f64::from(rect.3),
        );
        let scale = (w / span).min(h / span_y);
        View {
            right,
            up,
            scale,
            center: ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0),
            pixel_center: (x + w / 2.0, y + h / 2.0),
        }
    }

    /// The pixel position of world point `p`.
    pub fn project(&self, p: DVec3) -> Pt {
        let a = p.dot(self.right) - self.center.0;
        let b = p.dot(self.up) - self.center.1;
        (
            (self.pixel_center.0 + a * self.scale) as f32,
            (self.pixel_center.1 - b * self.scale) as f32,
        )
    }

    /// Pixels per world unit.
    pub fn scale(&self) -> f32 {
        self.scale as f32
    }

    /// The on-screen direction (pixels, y down) of a world vector, not normalised.
    pub fn project_vector(&self, v: DVec3) -> Pt {
        (
            (v.dot(self.right) * self.scale) as f32,
            (-v.dot(self.up) * self.scale) as f32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_puts_the_extremes_inside_the_rectangle() {
        let pts = [DVec3::new(-3.0, 1.0, 0.0), DVec3::new(5.0, 2.0, 0.0)];
        let v = View::fit(DVec3::X, DVec3::Y, &pts, (10.0, 20.0, 400.0, 100.0));
        let a = v.project(pts[0]);
        let b = v.project(pts[1]);
        assert!((a.0 - 10.0).abs() < 1e-3 && (b.0 - 410.0).abs() < 1e-3);
        // y grows downwards: the higher point is nearer the top.
        assert!(b.1 < a.1);
        assert!(a.1 <= 120.0 && b.1 >= 20.0);
    }
}
