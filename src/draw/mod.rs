//! Diagram helpers on top of `tiny-skia`: a canvas with arrows, dashed lines and glyph
//! labels, an orthographic projection, a shared palette and legends.
//!
//! Stage modules compose their figures from these; nothing here knows about rays.

pub mod canvas;
pub mod labels;
pub mod projection;
pub mod scale;
mod text;

pub use canvas::{Align, Canvas, Figure, Pt, Rgb, fit, text_width};
pub use labels::TextBox;
pub use projection::View;

/// The colours every diagram uses for the same things.
pub mod palette {
    use super::Rgb;

    /// Body text and outlines.
    pub const INK: Rgb = [30, 30, 35];
    /// Secondary lines (grids, frustum edges).
    pub const GREY: Rgb = [150, 150, 158];
    /// Light fills.
    pub const LIGHT: Rgb = [225, 228, 235];
    /// The `u` axis (and world X).
    pub const U: Rgb = [210, 45, 45];
    /// The `v` axis (and world Y).
    pub const V: Rgb = [30, 150, 60];
    /// The `n` axis (and world Z).
    pub const N: Rgb = [40, 90, 220];
    /// The view-up vector.
    pub const UP: Rgb = [150, 60, 180];
    /// A ray.
    pub const RAY: Rgb = [235, 130, 20];
    /// Points of interest (eye, C, L).
    pub const POINT: Rgb = [20, 20, 20];
    /// Objects of the scene.
    pub const OBJECT: Rgb = [95, 95, 105];
    /// "Hit", "inside the interval", "overlap".
    pub const GOOD: Rgb = [30, 160, 80];
    /// "Miss", "gap".
    pub const BAD: Rgb = [215, 40, 40];
}

/// Draw a legend of colour swatches and labels, one per line, from the top-left corner
/// `(x, y)`; returns the height used.
pub fn legend(canvas: &mut Canvas, x: f32, y: f32, size: f32, entries: &[(Rgb, String)]) -> f32 {
    let step = size * 1.5;
    for (k, (color, label)) in entries.iter().enumerate() {
        let top = y + k as f32 * step;
        canvas.fill_rect(x, top, size, size, *color, 255);
        canvas.stroke_rect(x, top, size, size, palette::INK, 1.0);
        canvas.text_mid(
            x + size * 1.5,
            top + size / 2.0,
            size,
            palette::INK,
            Align::Left,
            label,
        );
    }
    entries.len() as f32 * step
}

/// A per-pixel image (a case map, a depth map) framed for reading: a title line above,
/// the image enlarged by a whole factor when small (so an 8 × 6 image is not a speck),
/// and a sidebar of `sidebar_width` pixels on the right that `sidebar` fills (legend,
/// colour bar) given its top-left corner.
pub fn framed_image(
    img: &image::RgbImage,
    title: &str,
    sidebar_width: u32,
    sidebar: impl FnOnce(&mut Canvas, f32, f32),
) -> crate::draw::Figure {
    framed_image_tall(img, title, (sidebar_width, 320), sidebar)
}

/// [`framed_image`] with a sidebar of `(width, height)`: the figure is at least as tall
/// as the sidebar needs, whatever the image's size.
pub fn framed_image_tall(
    img: &image::RgbImage,
    title: &str,
    (sidebar_width, sidebar_height): (u32, u32),
    sidebar: impl FnOnce(&mut Canvas, f32, f32),
) -> crate::draw::Figure {
    const TITLE: u32 = 44;
    let longest = img.width().max(img.height()).max(1);
    let scale = (480 / longest).clamp(1, 64);
    let (w, h) = (img.width() * scale, img.height() * scale);
    // Wide enough for the title too (a 1 × 1 image is narrower than its title).
    let title_w = text_width(title, 17.0).ceil() as u32 + 24;
    let mut c = Canvas::new(
        (w + sidebar_width + 20).max(title_w),
        (h + TITLE).max(TITLE + sidebar_height),
    );
    c.text(10.0, 28.0, 17.0, palette::INK, Align::Left, title);
    c.blit(0, TITLE, img, scale);
    sidebar(&mut c, (w + 14) as f32, TITLE as f32 + 4.0);
    c.into_figure()
}

/// A vertical viridis colour bar from the top-left corner `at`: `title` above, the
/// bar (its low end at the bottom) with round ticks of `scale` — or `empty` beside it
/// when there is no scale — and optionally a swatch below for values off the scale (a
/// miss).
pub fn colour_bar(
    c: &mut Canvas,
    at: (f32, f32),
    title: &str,
    scale: Option<scale::Scale>,
    empty: &str,
    off_scale: Option<(Rgb, &str)>,
) {
    let (x, y) = at;
    let (w, h) = (24.0, 240.0);
    c.text(x, y + 12.0, 13.0, palette::INK, Align::Left, title);
    let top = y + 26.0;
    let steps = 120;
    for k in 0..steps {
        let frac = 1.0 - (k as f64 + 0.5) / f64::from(steps);
        let color = crate::output::colormap::viridis(frac);
        c.fill_rect(
            x,
            top + h * k as f32 / steps as f32,
            w,
            h / steps as f32 + 0.6,
            color,
            255,
        );
    }
    c.stroke_rect(x, top, w, h, palette::INK, 1.0);
    if let Some(scale) = scale {
        // Round values where they fall; the exact ends are in the numbers beside.
        for (value, label) in scale.ticks(6) {
            let yy = top + h * (1.0 - scale.frac(value) as f32);
            c.line((x + w, yy), (x + w + 5.0, yy), palette::INK, 1.0);
            c.text_mid(x + w + 8.0, yy, 12.0, palette::INK, Align::Left, &label);
        }
    } else {
        c.text_mid(
            x + w + 8.0,
            top + h / 2.0,
            12.0,
            palette::INK,
            Align::Left,
            empty,
        );
    }
    if let Some((color, label)) = off_scale {
        c.fill_rect(x, top + h + 16.0, w, 14.0, color, 255);
        c.text_mid(
            x + w + 8.0,
            top + h + 23.0,
            12.0,
            palette::INK,
            Align::Left,
            label,
        );
    }
}

/// A number with four significant digits, for labels (`1.000`, `−12.35`, `1.000e5`),
/// its minus signs the typographic `−` (U+2212) of `−∞` and of the formulas beside it.
pub fn fmt_num(x: f64) -> String {
    typographic_minus(fmt_num_ascii(x))
}

/// `-` → `−` (U+2212): in a number's text every hyphen is a minus sign.
pub fn typographic_minus(s: String) -> String {
    if s.contains('-') {
        s.replace('-', "−")
    } else {
        s
    }
}

/// [`fmt_num`] with ASCII hyphens.
fn fmt_num_ascii(x: f64) -> String {
    let decimals = |a: f64| (3 - a.log10().floor() as i32).max(0) as usize;
    if x == 0.0 {
        "0".to_string()
    } else if !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e5).contains(&x.abs()) {
        let digits = decimals(x.abs());
        let s = format!("{x:.digits$}");
        // Rounding can carry into the next decade (0.99999 → 1.0000): four significant
        // digits of the rounded value, then.
        let rounded: f64 = s.parse().unwrap_or(x);
        let again = decimals(rounded.abs());
        if again < digits && rounded.abs() < 1e5 {
            format!("{rounded:.again$}")
        } else if rounded.abs() >= 1e5 {
            format!("{rounded:.3e}")
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
    }
}

/// A ray parameter `t` for interval labels: `∞` / `−∞`, else [`fmt_num`] without
/// trailing zeros (`1.25`, `3`, `7.126`).
pub fn fmt_t(t: f64) -> String {
    if t == f64::INFINITY {
        "∞".to_string()
    } else if t == f64::NEG_INFINITY {
        "−∞".to_string()
    } else {
        let s = fmt_num(t);
        if s.contains('.') && !s.contains('e') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// A vector with [`fmt_num`] components: `(1.000, 0, -2.500)`.
pub fn fmt_vec(v: glam::DVec3) -> String {
    format!("({}, {}, {})", fmt_num(v.x), fmt_num(v.y), fmt_num(v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_format_for_labels() {
        assert_eq!(fmt_num(1.0), "1.000");
        // tan 45° in floating point once printed as 1.0000, five digits.
        assert_eq!(fmt_num(0.9999999999999999), "1.000");
        assert_eq!(fmt_num(-0.9999999999999999), "−1.000");
        assert_eq!(fmt_num(99999.9), "1.000e5");
        assert_eq!(fmt_num(0.0099996), "0.01000");
        assert_eq!(fmt_num(-12.34567), "−12.35");
        assert_eq!(fmt_num(-1.5e-7), "−1.500e−7");
        assert_eq!(fmt_num(1e5), "1.000e5");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(f64::INFINITY), "inf");
        assert_eq!(
            (
                fmt_t(1.25),
                fmt_t(3.0),
                fmt_t(-0.0),
                fmt_t(f64::NEG_INFINITY)
            ),
            ("1.25".into(), "3".into(), "0".into(), "−∞".into())
        );
        assert_eq!(fmt_t(1e5), "1.000e5");
    }
}
