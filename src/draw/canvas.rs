//! A white drawing surface with the few primitives the diagrams need.
//!
//! Coordinates are image pixels, `(0, 0)` at the top left, y down. Every primitive is
//! anti-aliased. Colours are 8-bit sRGB triples (diagrams are illustrations, not
//! radiometric data).
//!
//! Every primitive is drawn twice: into the pixmap (tiny-skia) and as an SVG element, so
//! one drawing gives both a PNG and a vector figure ([`Canvas::to_svg`]) whose text stays
//! text (`<text>` in DejaVu Sans, the embedded font, with fallbacks).

use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

use super::labels::{self, Label, Layout, TextBox};
use super::{palette, text};

/// An sRGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// A point in image pixels.
pub type Pt = (f32, f32);

/// Horizontal placement of a text label relative to its anchor point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    /// The anchor is the left end of the baseline.
    Left,
    /// The anchor is the middle of the baseline.
    Center,
    /// The anchor is the right end of the baseline.
    Right,
}

/// Every figure's scale factor, set once per run (`--figure-scale`): a canvas of
/// `w × h` figure units becomes a pixmap of `k·w × k·h` pixels, every line, glyph and
/// enlarged image drawn `k` times as large, so a figure for a slide (`k = 2`) is the same
/// drawing at twice the resolution, not a blurred enlargement.
static FIGURE_SCALE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(1);

/// The largest `--figure-scale`: 4 makes the widest figure (1620 units) 6480 px wide.
pub const MAX_FIGURE_SCALE: u32 = 4;

/// Set the scale of every figure drawn from now on (clamped to `1..=MAX_FIGURE_SCALE`).
pub fn set_figure_scale(k: u32) {
    FIGURE_SCALE.store(
        k.clamp(1, MAX_FIGURE_SCALE),
        std::sync::atomic::Ordering::Relaxed,
    );
}

/// The scale figures are drawn at.
pub fn figure_scale() -> u32 {
    FIGURE_SCALE.load(std::sync::atomic::Ordering::Relaxed)
}

/// A diagram being drawn.
pub struct Canvas {
    pixmap: Pixmap,
    /// Pixels per figure unit (the figure scale when the canvas was made).
    k: u32,
    /// Whether the drawing is recorded as SVG.
    record: bool,
    /// The SVG elements drawn so far.
    svg: Vec<String>,
    /// What label placement must know of the drawing so far.
    layout: Layout,
    /// Labels to place when the drawing is finished ([`Canvas::label`]).
    pending: Vec<Label>,
    /// Where labels asked for now must stay (a panel), if not the whole canvas.
    region: Option<TextBox>,
}

/// Whether canvases made from now on also record their drawing as SVG (`--figures`
/// with `svg`); off, they cost nothing for it.
static RECORD_SVG: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Record every figure drawn from now on as SVG too (or not).
pub fn set_svg_figures(on: bool) {
    RECORD_SVG.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// A finished diagram: the PNG's pixels and, when recorded, the same drawing as SVG.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The drawing rasterised, at the figure scale.
    pub png: image::RgbImage,
    /// The drawing as an SVG document (per-pixel images embedded as PNG data), if the
    /// canvas recorded it.
    pub svg: Option<String>,
}

/// `bytes` as the data of a `data:` URL, percent-encoded (RFC 2397 allows it beside
/// base64; every SVG reader decodes both). Unreserved characters stay, everything else
/// becomes `%XX`: three bytes for most of a PNG's, which for the small per-pixel images
/// of the diagrams (a few kilobytes compressed) costs less than a dependency.
fn percent_encode(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len() * 3);
    for &b in bytes {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// `rgb(r,g,b)`.
fn svg_color(c: Rgb) -> String {
    format!("rgb({},{},{})", c[0], c[1], c[2])
}

/// The points of a polyline, 2 decimals.
fn svg_points(points: &[Pt]) -> String {
    points
        .iter()
        .map(|p| format!("{:.2},{:.2}", p.0, p.1))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `s` with the five XML specials escaped.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The SVG stroke attributes of [`stroke`].
fn svg_stroke(color: Rgb, width: f32, dash: Option<f32>) -> String {
    let dash = dash.map_or(String::new(), |d| {
        format!(" stroke-dasharray=\"{:.2} {:.2}\"", d, d * 0.8)
    });
    format!(
        "fill=\"none\" stroke=\"{}\" stroke-width=\"{width:.2}\" stroke-linecap=\"round\" stroke-linejoin=\"round\"{dash}",
        svg_color(color)
    )
}

fn paint(color: Rgb, alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(color[0], color[1], color[2], alpha);
    p.anti_alias = true;
    p
}

fn stroke(width: f32, dash: Option<f32>) -> Stroke {
    Stroke {
        width,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        dash: dash.and_then(|d| StrokeDash::new(vec![d, d * 0.8], 0.0)),
        ..Stroke::default()
    }
}

impl Canvas {
    /// A white canvas of `width × height` figure units (each clamped to at least 1),
    /// drawn at the [`figure_scale`] in force: `k·width × k·height` pixels.
    pub fn new(width: u32, height: u32) -> Canvas {
        let record = RECORD_SVG.load(std::sync::atomic::Ordering::Relaxed);
        Canvas::make(width, height, record)
    }

    /// A canvas that records its drawing as SVG whatever the run asked (the report's
    /// plot always writes both).
    pub fn with_svg(width: u32, height: u32) -> Canvas {
        Canvas::make(width, height, true)
    }

    fn make(width: u32, height: u32, record: bool) -> Canvas {
        let k = figure_scale();
        let mut pixmap = Pixmap::new(width.max(1) * k, height.max(1) * k)
            .expect("a non-zero canvas size that fits in memory");
        pixmap.fill(tiny_skia::Color::WHITE);
        Canvas {
            pixmap,
            k,
            record,
            svg: Vec::new(),
            layout: Layout::default(),
            pending: Vec::new(),
            region: None,
        }
    }

    /// Record one SVG element, if the canvas records SVG (the text is only built then).
    fn element(&mut self, element: impl FnOnce() -> String) {
        if self.record {
            self.svg.push(element());
        }
    }

    /// Figure units to pixels.
    fn transform(&self) -> Transform {
        Transform::from_scale(self.k as f32, self.k as f32)
    }

    /// The drawing as an SVG document of the same size.
    pub fn to_svg(&self) -> String {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let (vw, vh) = (w / self.k, h / self.k);
        let mut out = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {vw} {vh}\">\n<rect width=\"{vw}\" height=\"{vh}\" fill=\"white\"/>\n"
        );
        for element in &self.svg {
            out.push_str(element);
            out.push('\n');
        }
        out.push_str("</svg>\n");
        out
    }

    /// The finished drawing, as PNG pixels and (if recorded) as SVG: the labels are
    /// placed now.
    pub fn into_figure(mut self) -> Figure {
        self.place_labels();
        let svg = self.record.then(|| self.to_svg());
        Figure {
            png: self.into_rgb(),
            svg,
        }
    }

    /// Width in figure units.
    pub fn width(&self) -> f32 {
        (self.pixmap.width() / self.k) as f32
    }

    /// Height in figure units.
    pub fn height(&self) -> f32 {
        (self.pixmap.height() / self.k) as f32
    }

    /// A polyline through `points` (closed back to the first if `closed`), solid or
    /// dashed with dashes `dash` pixels long.
    pub fn polyline(
        &mut self,
        points: &[Pt],
        closed: bool,
        color: Rgb,
        width: f32,
        dash: Option<f32>,
    ) {
        let mut pb = PathBuilder::new();
        let Some((&first, rest)) = points.split_first() else {
            return;
        };
        pb.move_to(first.0, first.1);
        for p in rest {
            pb.line_to(p.0, p.1);
        }
        if closed {
            pb.close();
        }
        if let Some(path) = pb.finish() {
            self.stroke(&path, color, width, dash);
        }
        self.layout
            .segments
            .extend(points.windows(2).map(|w| (w[0], w[1])));
        if closed && points.len() > 2 {
            self.layout.segments.push((points[points.len() - 1], first));
        }
        let tag = if closed { "polygon" } else { "polyline" };
        self.element(|| {
            format!(
                "<{tag} points=\"{}\" {}/>",
                svg_points(points),
                svg_stroke(color, width, dash)
            )
        });
    }

    /// Stroke `path` opaquely, solid or dashed.
    fn stroke(&mut self, path: &tiny_skia::Path, color: Rgb, width: f32, dash: Option<f32>) {
        self.pixmap.stroke_path(
            path,
            &paint(color, 255),
            &stroke(width, dash),
            self.transform(),
            None,
        );
    }

    /// A straight segment.
    pub fn line(&mut self, a: Pt, b: Pt, color: Rgb, width: f32) {
        self.polyline(&[a, b], false, color, width, None);
    }

    /// A dashed segment.
    pub fn dashed(&mut self, a: Pt, b: Pt, color: Rgb, width: f32) {
        self.polyline(&[a, b], false, color, width, Some(6.0));
    }

    /// A filled polygon with opacity `alpha` (0–255).
    pub fn fill_polygon(&mut self, points: &[Pt], color: Rgb, alpha: u8) {
        let mut pb = PathBuilder::new();
        let Some((&first, rest)) = points.split_first() else {
            return;
        };
        pb.move_to(first.0, first.1);
        for p in rest {
            pb.line_to(p.0, p.1);
        }
        pb.close();
        if let Some(path) = pb.finish() {
            let b = path.bounds();
            // An opaque small shape (an arrowhead) is kept clear of labels; light fills
            // (the image plane) may carry them.
            if alpha == 255 && b.width() * b.height() <= SMALL_AREA {
                self.layout.areas.push(TextBox {
                    x0: b.left(),
                    y0: b.top(),
                    x1: b.right(),
                    y1: b.bottom(),
                });
            }
            self.pixmap.fill_path(
                &path,
                &paint(color, alpha),
                FillRule::Winding,
                self.transform(),
                None,
            );
        }
        self.element(|| {
            format!(
                "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{:.3}\"/>",
                svg_points(points),
                svg_color(color),
                f32::from(alpha) / 255.0
            )
        });
    }

    /// An arrow from `a` to `b` with a filled head at `b`.
    pub fn arrow(&mut self, a: Pt, b: Pt, color: Rgb, width: f32) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-3 {
            return;
        }
        let (ux, uy) = (dx / len, dy / len);
        let head = (8.0 + 2.5 * width).min(len * 0.6);
        let base = (b.0 - ux * head, b.1 - uy * head);
        self.line(a, base, color, width);
        let half = head * 0.45;
        self.fill_polygon(
            &[
                b,
                (base.0 - uy * half, base.1 + ux * half),
                (base.0 + uy * half, base.1 - ux * half),
            ],
            color,
            255,
        );
    }

    /// A circle outline (dashed if `dash`).
    pub fn circle(&mut self, c: Pt, r: f32, color: Rgb, width: f32, dash: Option<f32>) {
        if let Some(path) = PathBuilder::from_circle(c.0, c.1, r.max(0.5)) {
            self.stroke(&path, color, width, dash);
        }
        self.layout.circles.push((c, r.max(0.5)));
        self.element(|| {
            format!(
                "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" {}/>",
                c.0,
                c.1,
                r.max(0.5),
                svg_stroke(color, width, dash)
            )
        });
    }

    /// A filled disc with opacity `alpha`.
    pub fn disc(&mut self, c: Pt, r: f32, color: Rgb, alpha: u8) {
        // A marker (a point of the lecture) is kept clear of labels.
        if r * r * 4.0 <= SMALL_AREA {
            self.layout.areas.push(TextBox {
                x0: c.0 - r,
                y0: c.1 - r,
                x1: c.0 + r,
                y1: c.1 + r,
            });
        }
        if let Some(path) = PathBuilder::from_circle(c.0, c.1, r.max(0.5)) {
            self.pixmap.fill_path(
                &path,
                &paint(color, alpha),
                FillRule::Winding,
                self.transform(),
                None,
            );
        }
        self.element(|| format!(
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"{}\" fill-opacity=\"{:.3}\"/>",
            c.0,
            c.1,
            r.max(0.5),
            svg_color(color),
            f32::from(alpha) / 255.0
        ));
    }

    /// A filled axis-aligned rectangle with opacity `alpha`.
    pub fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb, alpha: u8) {
        // A swatch or a colour bar step is kept clear of labels; a panel's background
        // is not.
        if alpha == 255 && w * h <= SMALL_AREA {
            self.layout.areas.push(TextBox {
                x0: x,
                y0: y,
                x1: x + w,
                y1: y + h,
            });
        }
        if let Some(rect) = Rect::from_xywh(x, y, w.max(0.5), h.max(0.5)) {
            self.pixmap
                .fill_rect(rect, &paint(color, alpha), self.transform(), None);
        }
        self.element(|| format!(
            "<rect x=\"{x:.2}\" y=\"{y:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\" fill-opacity=\"{:.3}\"/>",
            w.max(0.5),
            h.max(0.5),
            svg_color(color),
            f32::from(alpha) / 255.0
        ));
    }

    /// An axis-aligned rectangle outline.
    pub fn stroke_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb, width: f32) {
        self.polyline(
            &[(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            true,
            color,
            width,
            None,
        );
    }

    /// Text of `size` px with its baseline at `y`, placed by `align` around `x`, drawn
    /// over a thin white halo so that it stays legible on top of lines.
    pub fn text(&mut self, x: f32, y: f32, size: f32, color: Rgb, align: Align, s: &str) {
        // A blank line (a paragraph's spacer) draws nothing, and has no element.
        if s.trim().is_empty() {
            return;
        }
        let shown = drawable_text(s);
        let s = shown.as_ref();
        let w = text::text_width(s, size);
        let x0 = match align {
            Align::Left => x,
            Align::Center => x - w / 2.0,
            Align::Right => x - w,
        };
        // Never across the canvas edge: a label placed too near it (an eye at the edge
        // of the view, `e (eye)` right-aligned to its left) is moved in until it fits;
        // only a label wider than the canvas still overflows, on the right.
        let margin = 2.0;
        let x0 = x0.min(self.width() - w - margin).max(margin);
        let (ascent, descent) = text::vertical_extent(size);
        let y = y.clamp(
            ascent + margin,
            (self.height() - descent - margin).max(ascent),
        );
        self.layout.boxes.push(TextBox::of(x0, y, size, s));
        self.draw_text(x0, y, size, color, s);
    }

    /// A label naming the point `anchor`, placed when the drawing is finished: on its
    /// preferred `side` (a direction, y down; `(0, 0)` for centred on the point) with
    /// `gap` pixels of clear space, or wherever nearest that is off every text, the
    /// canvas edge and as many lines and markers as can be; a label that had to move
    /// gets a leader line back to its point. See [`labels`].
    pub fn label(&mut self, anchor: Pt, side: Pt, gap: f32, size: f32, color: Rgb, s: &str) {
        let text = drawable_text(s).into_owned();
        let region = self.region.unwrap_or(TextBox {
            x0: 0.0,
            y0: 0.0,
            x1: self.width(),
            y1: self.height(),
        });
        self.pending.push(Label {
            region,
            anchor,
            side,
            gap,
            size,
            color,
            text,
        });
    }

    /// Keep labels off the rectangle `(x, y, w, h)` where they can be (a highlighted
    /// cell whose colour is the label's own).
    pub fn keep_clear(&mut self, x: f32, y: f32, w: f32, h: f32) {
        self.layout.areas.push(TextBox {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        });
    }

    /// Keep the labels asked for from now on inside the rectangle `(x, y, w, h)` (a
    /// panel of a figure of several), or, with `None`, inside the canvas.
    pub fn label_region(&mut self, area: Option<(f32, f32, f32, f32)>) {
        self.region = area.map(|(x, y, w, h)| TextBox {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        });
    }

    /// Place the pending labels, in the order asked, and draw them.
    fn place_labels(&mut self) {
        for label in std::mem::take(&mut self.pending) {
            let placed = self.layout.place(&label);
            if let Some((a, b)) = placed.leader {
                self.polyline(&[a, b], false, palette::GREY, 0.8, None);
            }
            let y = labels::baseline(&placed.at, label.size);
            self.draw_text(placed.at.x0, y, label.size, label.color, &label.text);
        }
    }

    /// Draw `s` (already sanitised) with its baseline starting at `(x0, y)`.
    fn draw_text(&mut self, x0: f32, y: f32, size: f32, color: Rgb, s: &str) {
        // In SVG: real text, anchored where the PNG's starts, with the same white halo.
        self.element(|| format!(
            "<text x=\"{x0:.2}\" y=\"{y:.2}\" font-family=\"DejaVu Sans, Verdana, sans-serif\" font-size=\"{size:.2}\" fill=\"{}\" stroke=\"white\" stroke-opacity=\"0.9\" stroke-width=\"{:.2}\" stroke-linejoin=\"round\" paint-order=\"stroke\">{}</text>",
            svg_color(color),
            (size * 0.18).max(2.0),
            xml_escape(s)
        ));
        let Some(path) = text::text_path(s, size, x0, y, self.width(), self.height()) else {
            return;
        };
        let halo = Stroke {
            width: (size * 0.18).max(2.0),
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        self.pixmap.stroke_path(
            &path,
            &paint([255, 255, 255], 230),
            &halo,
            self.transform(),
            None,
        );
        self.pixmap.fill_path(
            &path,
            &paint(color, 255),
            FillRule::Winding,
            self.transform(),
            None,
        );
    }

    /// Text vertically centred on `y` (for labels next to markers).
    pub fn text_mid(&mut self, x: f32, y: f32, size: f32, color: Rgb, align: Align, s: &str) {
        self.text(x, y + text::cap_height(size) / 2.0, size, color, align, s);
    }

    /// The figure's title (20 px) and, under it, a grey subtitle (13 px) at the top left —
    /// the same place in every diagram — each cut to the canvas width.
    pub fn title(&mut self, title: &str, subtitle: &str) {
        self.title_within(title, subtitle, self.width() - 36.0);
    }

    /// [`Canvas::title`] with both lines cut to `width` (a figure whose right part is
    /// a panel of its own).
    pub fn title_within(&mut self, title: &str, subtitle: &str, width: f32) {
        let title = fit(title, 20.0, width);
        let subtitle = fit(subtitle, 13.0, width);
        self.text(18.0, 30.0, 20.0, palette::INK, Align::Left, &title);
        self.text(18.0, 52.0, 13.0, palette::GREY, Align::Left, &subtitle);
    }

    /// Several lines of text from a top-left corner, `size * 1.35` apart; returns the
    /// y just below the last line.
    pub fn paragraph(&mut self, x: f32, top: f32, size: f32, color: Rgb, lines: &[String]) -> f32 {
        let step = size * 1.35;
        let mut y = top + size;
        let room = self.width() - x - 2.0;
        for line in lines {
            self.text(x, y, size, color, Align::Left, &fit(line, size, room));
            y += step;
        }
        y - size + step * 0.25
    }

    /// Copy `img` with its top-left corner at `(x, y)`, each pixel enlarged to a
    /// `scale × scale` block of figure units (nearest neighbour: per-pixel data stays
    /// crisp). Parts outside the canvas are clipped.
    pub fn blit(&mut self, x: u32, y: u32, img: &image::RgbImage, scale: u32) {
        // Per-pixel data is never covered by a label.
        self.layout.areas.push(TextBox {
            x0: x as f32,
            y0: y as f32,
            x1: (x + img.width() * scale) as f32,
            y1: (y + img.height() * scale) as f32,
        });
        // In SVG: the image itself, as PNG data, enlarged without smoothing.
        let mut png = Vec::new();
        if self.record {
            use image::ImageEncoder;
            let encoded = image::codecs::png::PngEncoder::new(&mut png).write_image(
                img.as_raw(),
                img.width(),
                img.height(),
                image::ExtendedColorType::Rgb8,
            );
            // Encoding into memory fails only on a zero-sized image, which draws nothing.
            if encoded.is_ok() {
                self.element(|| format!(
                    "<image x=\"{x}\" y=\"{y}\" width=\"{}\" height=\"{}\" image-rendering=\"optimizeSpeed\" style=\"image-rendering:pixelated\" href=\"data:image/png,{}\"/>",
                    img.width() * scale,
                    img.height() * scale,
                    percent_encode(&png)
                ));
            }
        }
        let (x, y, scale) = (x * self.k, y * self.k, scale * self.k);
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let data = self.pixmap.data_mut();
        for (px, py, p) in img.enumerate_pixels() {
            for dy in 0..scale {
                let ty = y + py * scale + dy;
                if ty >= h {
                    break;
                }
                for dx in 0..scale {
                    let tx = x + px * scale + dx;
                    if tx >= w {
                        break;
                    }
                    let k = ((ty * w + tx) * 4) as usize;
                    data[k..k + 4].copy_from_slice(&[p[0], p[1], p[2], 255]);
                }
            }
        }
    }

    /// The finished picture as an 8-bit RGB image (the canvas is opaque, so dropping
    /// alpha loses nothing).
    pub fn into_rgb(mut self) -> image::RgbImage {
        self.place_labels();
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let rgb: Vec<u8> = self
            .pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        image::RgbImage::from_raw(w, h, rgb).expect("buffer size matches the canvas")
    }
}

/// `s` as it may be drawn. Scene strings are checked at parse time (length, drawable
/// characters); file names are not, and a control character has no glyph and is not
/// allowed in SVG. At most 400 characters, which bounds the SVG: scene labels have at
/// most MAX_LABEL_CHARS; only a file name can be longer, and no title shows 400.
fn drawable_text(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().all(crate::text::drawable) || s.len() > 400 {
        std::borrow::Cow::Owned(crate::text::printable(s, 400))
    } else {
        std::borrow::Cow::Borrowed(s)
    }
}

/// The largest opaque shape kept clear of labels, square pixels (a 24 × 24 marker):
/// markers, arrowheads and swatches are smaller, panels and planes larger.
const SMALL_AREA: f32 = 24.0 * 24.0;

/// `s` cut with a final `…` to fit in `width` at `size` (whole, when it fits): a
/// scene's path or a ray's label can be longer than its place.
pub fn fit(s: &str, size: f32, width: f32) -> String {
    if text::text_width(s, size) <= width {
        return s.to_string();
    }
    let chars: Vec<char> = s.chars().collect();
    // The longest prefix that fits with the ellipsis: widths grow with the prefix.
    let (mut lo, mut hi) = (0, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let candidate: String = chars[..mid].iter().chain(['…'].iter()).collect();
        if text::text_width(&candidate, size) <= width {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    chars[..lo].iter().chain(['…'].iter()).collect()
}

/// Width of `s` in pixels at `size`.
pub fn text_width(s: &str, size: f32) -> f32 {
    text::text_width(s, size)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_kept_inside_the_canvas() {
        let mut c = Canvas::with_svg(200, 100);
        c.text(5.0, 50.0, 12.0, palette::INK, Align::Right, "e (eye)");
        c.text(195.0, 50.0, 12.0, palette::INK, Align::Left, "far right");
        c.text(100.0, 2.0, 12.0, palette::INK, Align::Center, "top");
        let svg = c.to_svg();
        for (label, x, y) in [
            ("e (eye)", 5.0, 50.0),
            ("far right", 195.0, 50.0),
            ("top", 100.0, 2.0),
        ] {
            let at = svg.find(&format!(">{label}<")).unwrap();
            let tag = &svg[svg[..at].rfind("<text").unwrap()..at];
            let attr = |name: &str| -> f32 {
                let i = tag.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                tag[i..].split('"').next().unwrap().parse().unwrap()
            };
            let (x0, baseline) = (attr("x"), attr("y"));
            let w = text_width(label, 12.0);
            assert!(
                x0 >= 2.0 && x0 + w <= 198.01,
                "{label}: x {x0}, width {w} (asked {x})"
            );
            assert!(baseline >= 12.0, "{label}: baseline {baseline} (asked {y})");
        }
    }

    #[test]
    fn the_svg_has_every_primitive_and_real_text() {
        let mut c = Canvas::with_svg(200, 100);
        c.line((0.0, 0.0), (10.0, 10.0), palette::INK, 1.0);
        c.dashed((0.0, 5.0), (10.0, 5.0), palette::GREY, 1.0);
        c.arrow((0.0, 0.0), (50.0, 0.0), palette::RAY, 2.0);
        c.circle((20.0, 20.0), 5.0, palette::U, 1.0, None);
        c.disc((30.0, 30.0), 3.0, palette::V, 128);
        c.fill_rect(1.0, 2.0, 3.0, 4.0, palette::N, 255);
        c.text(5.0, 50.0, 12.0, palette::INK, Align::Left, "t < 1 & \"x\"");
        let svg = c.to_svg();
        for tag in [
            "<polyline",
            "stroke-dasharray",
            "<polygon",
            "<circle",
            "<rect x=",
            "<text",
        ] {
            assert!(svg.contains(tag), "{tag} missing:\n{svg}");
        }
        assert!(
            svg.contains(">t &lt; 1 &amp; &quot;x&quot;</text>"),
            "{svg}"
        );
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\""));
        c.blit(0, 0, &image::RgbImage::new(2, 2), 1);
        let svg = c.to_svg();
        assert!(
            svg.contains("<image x=\"0\" y=\"0\" width=\"2\" height=\"2\"")
                && svg.contains("href=\"data:image/png,%89PNG"),
            "a raster image is carried into SVG as PNG data"
        );
    }
}
