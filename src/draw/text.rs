//! Text labels as real glyph outlines from the embedded DejaVu Sans font.
//!
//! The font is compiled into the binary (the `dejavu` crate), so diagrams look the same
//! on every machine and never depend on system fonts. Glyph outlines from `ttf-parser`
//! become `tiny-skia` paths; layout is left to right with the font's advance widths
//! (no kerning, no shaping — enough for labels and numbers).

use std::sync::OnceLock;

use tiny_skia::{Path, PathBuilder};
use ttf_parser::{Face, GlyphId, OutlineBuilder};

/// The embedded face, parsed once.
fn face() -> &'static Face<'static> {
    static FACE: OnceLock<Face<'static>> = OnceLock::new();
    // The bytes are a fixed, known-good TTF compiled into the binary; the unit test
    // `embedded_font_parses` keeps this from ever failing at run time.
    FACE.get_or_init(|| {
        Face::parse(dejavu::sans::regular(), 0).expect("embedded DejaVu Sans parses")
    })
}

/// The glyph for `c`, or the font's `?` when it has none.
fn glyph(face: &Face<'_>, c: char) -> GlyphId {
    face.glyph_index(c)
        .or_else(|| face.glyph_index('?'))
        .unwrap_or(GlyphId(0))
}

/// Width in pixels of `text` set at `size` pixels per em.
pub fn text_width(text: &str, size: f32) -> f32 {
    let face = face();
    let scale = size / f32::from(face.units_per_em());
    text.chars()
        .map(|c| f32::from(face.glyph_hor_advance(glyph(face, c)).unwrap_or(0)) * scale)
        .sum()
}

/// How far text at `size` reaches above its baseline and below it: the font's ascender
/// and descender (DejaVu Sans: 0.928 and 0.236 em), the extent of every glyph but
/// stacked accents.
pub fn vertical_extent(size: f32) -> (f32, f32) {
    let face = face();
    let em = f32::from(face.units_per_em());
    (
        f32::from(face.ascender()) * size / em,
        -f32::from(face.descender()) * size / em,
    )
}

/// Height above the baseline of capital letters at `size` (for vertical centring).
pub fn cap_height(size: f32) -> f32 {
    let face = face();
    let units = face.capital_height().unwrap_or(face.ascender());
    f32::from(units) * size / f32::from(face.units_per_em())
}

/// The outline of `text` with its baseline starting at `(x, y)` (y grows downwards, as
/// in the image), keeping only the glyphs that can touch the canvas `[0, width] ×
/// [0, height]`: the cost of a label is bounded by what is visible, however long it is.
/// `None` for text with no visible glyphs.
pub fn text_path(text: &str, size: f32, x: f32, y: f32, width: f32, height: f32) -> Option<Path> {
    let face = face();
    let scale = size / f32::from(face.units_per_em());
    // A glyph lies within one em above and half an em below its baseline (DejaVu's
    // ascender is 0.93 em, its descender 0.24 em), plus the halo; a line that far off
    // the canvas draws nothing.
    if y + size < 0.0 || y - 1.5 * size > height {
        return None;
    }
    let mut builder = PathBuilder::new();
    let mut pen_x = x;
    for c in text.chars() {
        if pen_x > width + size {
            break;
        }
        let id = glyph(face, c);
        let advance = f32::from(face.glyph_hor_advance(id).unwrap_or(0)) * scale;
        // Outlines stay within the advance but for a slight overhang; one em of slack.
        if pen_x + advance + size >= 0.0 {
            let mut outline = GlyphOutline {
                path: &mut builder,
                scale,
                x: pen_x,
                y,
            };
            face.outline_glyph(id, &mut outline);
        }
        pen_x += advance;
    }
    builder.finish()
}

/// Maps font units (y up) to image pixels (y down) at one pen position.
struct GlyphOutline<'a> {
    path: &'a mut PathBuilder,
    scale: f32,
    x: f32,
    y: f32,
}

impl GlyphOutline<'_> {
    fn map(&self, x: f32, y: f32) -> (f32, f32) {
        (self.x + x * self.scale, self.y - y * self.scale)
    }
}

impl OutlineBuilder for GlyphOutline<'_> {
    fn move_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.map(x, y);
        self.path.move_to(x, y);
    }
    fn line_to(&mut self, x: f32, y: f32) {
        let (x, y) = self.map(x, y);
        self.path.line_to(x, y);
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        let (x1, y1) = self.map(x1, y1);
        let (x, y) = self.map(x, y);
        self.path.quad_to(x1, y1, x, y);
    }
    fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        let (x1, y1) = self.map(x1, y1);
        let (x2, y2) = self.map(x2, y2);
        let (x, y) = self.map(x, y);
        self.path.cubic_to(x1, y1, x2, y2, x, y);
    }
    fn close(&mut self) {
        self.path.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_parses() {
        assert!(face().units_per_em() > 0);
    }

    #[test]
    fn the_lecture_symbols_have_glyphs() {
        // Labels use these; a missing glyph would silently print '?'.
        for c in "θ·−×²½√∓≤≥∞ₓᵧ→←↑".chars() {
            assert!(face().glyph_index(c).is_some(), "no glyph for {c:?}");
        }
    }

    #[test]
    fn text_has_width_and_outline() {
        assert!(text_width("u", 20.0) > 5.0);
        assert!(text_width("uv", 20.0) > text_width("u", 20.0));
        let p = text_path("n", 20.0, 10.0, 30.0, 100.0, 100.0).unwrap();
        let b = p.bounds();
        assert!(b.left() >= 10.0 && b.bottom() <= 30.5 && b.top() < 30.0);
        assert!(text_path(" ", 20.0, 0.0, 0.0, 100.0, 100.0).is_none());
    }

    #[test]
    fn glyphs_off_the_canvas_are_not_outlined() {
        // A million characters cost no more than the few that fit.
        let long = "W".repeat(1_000_000);
        let p = text_path(&long, 20.0, 10.0, 30.0, 200.0, 100.0).unwrap();
        assert!(
            p.bounds().right() < 200.0 + 2.0 * 20.0 + 20.0,
            "{:?}",
            p.bounds()
        );
        assert!(p.len() < 2000, "{} path points", p.len());
        // Text that starts far to the left keeps only its visible end.
        let p = text_path(&long, 20.0, -1e6, 30.0, 200.0, 100.0);
        assert!(p.is_none_or(|p| p.bounds().left() > -60.0));
        assert!(text_path("n", 20.0, 10.0, 500.0, 100.0, 100.0).is_none());
    }
}
