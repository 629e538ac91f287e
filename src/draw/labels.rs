//! Label placement: a label names a point of a drawing (an eye, a root, an arrow's tip)
//! and goes where it is read best — beside its point, off every other label and the
//! canvas edge, and over as few lines and markers as can be had.
//!
//! The method is the classic one of cartography (candidate positions, then a cost):
//!
//! 1. Candidates: the preferred side first, then the other 15 of 16 compass directions,
//!    each on rings of growing distance from the point.
//! 2. A candidate is *allowed* when its box lies inside the canvas and clear of every
//!    text box placed so far (fixed text, such as titles and legends, and earlier
//!    labels). Among the allowed ones the cheapest wins: distance from the point, the
//!    turn from the preferred side, and a charge for every line, arrow or marker under
//!    the text.
//! 3. No allowed candidate near the point: the whole canvas is searched on a grid.
//! 4. A label that had to move away from its point gets a thin leader line back to it.
//!
//! Labels are placed when the drawing is finished, after every line and fixed text is
//! known, in the order they were asked for (so the first asked is placed best).

use super::canvas::{Pt, Rgb};
use super::text;

/// The box a line of text covers: from the font's ascender above the baseline to its
/// descender below, over the advance widths. It holds every glyph of DejaVu Sans but
/// accents stacked above capitals, so boxes that do not overlap have text that does not
/// touch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextBox {
    /// Left edge.
    pub x0: f32,
    /// Top edge (y grows downwards).
    pub y0: f32,
    /// Right edge.
    pub x1: f32,
    /// Bottom edge.
    pub y1: f32,
}

impl TextBox {
    /// The box of `s` set at `size` with its baseline starting at `(x0, baseline)`.
    pub fn of(x0: f32, baseline: f32, size: f32, s: &str) -> TextBox {
        let (ascent, descent) = text::vertical_extent(size);
        TextBox {
            x0,
            y0: baseline - ascent,
            x1: x0 + text::text_width(s, size),
            y1: baseline + descent,
        }
    }

    /// Whether the two boxes share more than a hairline, each grown by `pad`.
    pub fn overlaps(&self, other: &TextBox, pad: f32) -> bool {
        self.x0 - pad < other.x1
            && other.x0 - pad < self.x1
            && self.y0 - pad < other.y1
            && other.y0 - pad < self.y1
    }

    /// Whether the box lies within `[margin, width − margin] × [margin, height − margin]`.
    pub fn inside(&self, width: f32, height: f32, margin: f32) -> bool {
        self.within(
            &TextBox {
                x0: 0.0,
                y0: 0.0,
                x1: width,
                y1: height,
            },
            margin,
        )
    }

    /// Whether the box lies within `region` shrunk by `margin` on every side.
    pub fn within(&self, region: &TextBox, margin: f32) -> bool {
        self.x0 >= region.x0 + margin
            && self.y0 >= region.y0 + margin
            && self.x1 <= region.x1 - margin
            && self.y1 <= region.y1 - margin
    }

    /// Whether the segment `a`–`b` passes through the box (Liang–Barsky clipping).
    pub fn crosses(&self, a: Pt, b: Pt) -> bool {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (p, q) in [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }

    /// Whether the circle of centre `c` and radius `r` passes through the box: its
    /// nearest point is inside the circle and its farthest outside.
    pub fn on_circle(&self, c: Pt, r: f32) -> bool {
        let near = self.nearest(c);
        let far = (
            if c.0 - self.x0 > self.x1 - c.0 {
                self.x0
            } else {
                self.x1
            },
            if c.1 - self.y0 > self.y1 - c.1 {
                self.y0
            } else {
                self.y1
            },
        );
        let d = |p: Pt| (p.0 - c.0).hypot(p.1 - c.1);
        d(near) <= r && d(far) >= r
    }

    /// The point of the box nearest to `p`.
    fn nearest(&self, p: Pt) -> Pt {
        (p.0.clamp(self.x0, self.x1), p.1.clamp(self.y0, self.y1))
    }

    /// The box moved by `(dx, dy)`.
    fn shifted(&self, dx: f32, dy: f32) -> TextBox {
        TextBox {
            x0: self.x0 + dx,
            y0: self.y0 + dy,
            x1: self.x1 + dx,
            y1: self.y1 + dy,
        }
    }
}

/// A label waiting to be placed.
#[derive(Clone, Debug)]
pub struct Label {
    /// The point it names.
    pub anchor: Pt,
    /// The preferred side, a direction in image pixels (y down); `(0, 0)` asks for the
    /// label centred on the point (a name inside an outline) before any side.
    pub side: Pt,
    /// The clear space between the point and the nearest edge of the text.
    pub gap: f32,
    /// Font size.
    pub size: f32,
    /// Text colour.
    pub color: Rgb,
    /// The text.
    pub text: String,
    /// Where the label must stay: the canvas, or its panel.
    pub region: TextBox,
}

/// A label's final place: its box (the text starts at `x0`, baseline at
/// `y1 − descent`) and, if it moved away from its point, the leader's two ends.
#[derive(Clone, Copy, Debug)]
pub struct Placed {
    /// Where the text goes.
    pub at: TextBox,
    /// From the point to the nearest point of the box, when the label moved away.
    pub leader: Option<(Pt, Pt)>,
}

/// What is drawn, as far as placement cares: text boxes (never covered) and the lines
/// and markers under the labels (covered only at a price).
#[derive(Clone, Debug, Default)]
pub struct Layout {
    /// Every text box drawn or placed.
    pub boxes: Vec<TextBox>,
    /// Line segments: outlines, arrows, frame edges.
    pub segments: Vec<(Pt, Pt)>,
    /// Small opaque things a label should not hide: markers, arrowheads, swatches,
    /// per-pixel images.
    pub areas: Vec<TextBox>,
    /// Circle outlines (centre, radius): a sphere's is crossed where a box is neither
    /// wholly inside nor wholly outside it.
    pub circles: Vec<(Pt, f32)>,
}

/// The charge for a line under a label, in units of one ring step: a label one ring
/// farther out is preferred to one across a line.
const LINE_COST: f32 = 1.5;
/// The charge for covering a marker, an arrowhead or an image.
const AREA_COST: f32 = 6.0;
/// The charge per step of the 16 directions away from the preferred side.
const TURN_COST: f32 = 0.15;
/// Rings of candidates around the point; beyond them, the grid search.
const RINGS: usize = 6;
/// A label placed farther than this many ring steps from its gap gets a leader: any
/// label off the first ring, which may sit as near to another point as to its own.
const LEADER_AFTER: f32 = 0.5;
/// Lines closer to a label than this count as under it, pixels: text that touches a
/// line reads as if struck through.
const CLEARANCE: f32 = 2.0;
/// Clear space kept between two text boxes and from the canvas edge, pixels.
const PAD: f32 = 1.5;

impl Layout {
    /// The cost of the box `b` over the lines and areas, or `None` when it is not
    /// allowed (off the canvas, or on another text).
    fn cost(&self, b: &TextBox, region: &TextBox) -> Option<f32> {
        if !b.within(region, PAD) || self.boxes.iter().any(|o| o.overlaps(b, PAD)) {
            return None;
        }
        let near = TextBox {
            x0: b.x0 - CLEARANCE,
            y0: b.y0 - CLEARANCE,
            x1: b.x1 + CLEARANCE,
            y1: b.y1 + CLEARANCE,
        };
        let lines = self
            .segments
            .iter()
            .filter(|(p, q)| near.crosses(*p, *q))
            .count() as f32;
        let circles = self
            .circles
            .iter()
            .filter(|(c, r)| near.on_circle(*c, *r))
            .count() as f32;
        let areas = self.areas.iter().filter(|a| a.overlaps(b, 0.0)).count() as f32;
        Some((lines + circles) * LINE_COST + areas * AREA_COST)
    }

    /// Find the place of `label` in its region, and reserve it.
    pub fn place(&mut self, label: &Label) -> Placed {
        let region = label.region;
        let size = label.size;
        let (ascent, descent) = text::vertical_extent(size);
        let w = text::text_width(&label.text, size);
        let h = ascent + descent;
        let (ax, ay) = label.anchor;
        // The box centred on `(cx, cy)`.
        let centred = |cx: f32, cy: f32| TextBox {
            x0: cx - w / 2.0,
            y0: cy - h / 2.0,
            x1: cx + w / 2.0,
            y1: cy + h / 2.0,
        };
        let step = 0.9 * size;
        let preferred = {
            let (sx, sy) = label.side;
            if sx == 0.0 && sy == 0.0 {
                -std::f32::consts::FRAC_PI_2
            } else {
                sy.atan2(sx)
            }
        };
        let mut best: Option<(f32, TextBox, f32)> = None;
        type Best = Option<(f32, TextBox, f32)>;
        let consider = |best: &mut Best, b: TextBox, extra: f32, distance: f32, layout: &Layout| {
            if best.as_ref().is_some_and(|(c, _, _)| *c <= extra) {
                return;
            }
            if let Some(cost) = layout.cost(&b, &region) {
                let total = cost + extra;
                if best.as_ref().is_none_or(|(c, _, _)| total < *c) {
                    *best = Some((total, b, distance));
                }
            }
        };
        if label.side == (0.0, 0.0) {
            consider(&mut best, centred(ax, ay), 0.0, 0.0, self);
        }
        for ring in 0..RINGS {
            let r = label.gap + ring as f32 * step;
            for k in 0..16i32 {
                // 0, +1, −1, +2, −2, … steps of 22.5° from the preferred side.
                let turn = if k % 2 == 0 { k / 2 } else { -(k + 1) / 2 };
                let angle = preferred + turn as f32 * std::f32::consts::PI / 8.0;
                let (dx, dy) = (angle.cos(), angle.sin());
                // The box's centre goes out along `angle` until the box is r clear of
                // the point, across or along (whichever it reaches first).
                let t =
                    ((r + w / 2.0) / dx.abs().max(1e-6)).min((r + h / 2.0) / dy.abs().max(1e-6));
                let b = centred(ax + dx * t, ay + dy * t);
                let extra = ring as f32 + turn.unsigned_abs() as f32 * TURN_COST;
                consider(&mut best, b, extra, ring as f32, self);
            }
        }
        // Nowhere near the point: anywhere on the canvas, nearest first.
        if best.is_none() {
            let mut y = region.y0 + PAD + h / 2.0;
            while y < region.y1 {
                let mut x = region.x0 + PAD + w / 2.0;
                while x < region.x1 {
                    let b = centred(x, y);
                    // Never over its own point (that would hide what it names).
                    let own = TextBox {
                        x0: ax - label.gap,
                        y0: ay - label.gap,
                        x1: ax + label.gap,
                        y1: ay + label.gap,
                    };
                    if !b.overlaps(&own, 0.0) {
                        let distance = ((x - ax).hypot(y - ay) - label.gap).max(0.0) / step;
                        consider(&mut best, b, distance, distance, self);
                    }
                    x += step;
                }
                y += step;
            }
        }
        let (at, distance) = match best {
            Some((_, b, d)) => (b, d),
            // A canvas full of text: the preferred place, over what is there.
            None => (
                centred(
                    ax + preferred.cos() * (label.gap + w / 2.0),
                    ay + preferred.sin() * (label.gap + h / 2.0),
                ),
                0.0,
            ),
        };
        self.boxes.push(at);
        let leader = (distance > LEADER_AFTER).then(|| {
            let end = at.nearest(label.anchor);
            self.segments.push((label.anchor, end));
            (label.anchor, end)
        });
        Placed { at, leader }
    }
}

/// The baseline of text whose box is `b` at `size`.
pub fn baseline(b: &TextBox, size: f32) -> f32 {
    b.y1 - text::vertical_extent(size).1
}

/// The box of `b` moved so that it starts at `x0` (for right- or centre-aligned text).
pub fn at_x(b: &TextBox, x0: f32) -> TextBox {
    b.shifted(x0 - b.x0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(anchor: Pt, side: Pt, text: &str) -> Label {
        Label {
            anchor,
            side,
            gap: 6.0,
            size: 14.0,
            color: [0, 0, 0],
            text: text.to_string(),
            region: TextBox {
                x0: 0.0,
                y0: 0.0,
                x1: 400.0,
                y1: 300.0,
            },
        }
    }

    #[test]
    fn a_label_goes_on_its_preferred_side_when_free() {
        let mut layout = Layout::default();
        let p = layout.place(&label((100.0, 100.0), (1.0, 0.0), "COI"));
        assert!((p.at.x0 - 106.0).abs() < 0.01, "{p:?}");
        assert!(p.at.y0 < 100.0 && p.at.y1 > 100.0, "{p:?}");
        assert!(p.leader.is_none());
    }

    #[test]
    fn labels_on_one_point_never_overlap() {
        // Ten labels on one point (coincident vectors): each finds its own place.
        let mut layout = Layout::default();
        let placed: Vec<Placed> = (0..10)
            .map(|k| layout.place(&label((200.0, 150.0), (0.0, -1.0), &format!("label {k}"))))
            .collect();
        for (i, a) in placed.iter().enumerate() {
            assert!(a.at.inside(400.0, 300.0, 0.0));
            for b in &placed[i + 1..] {
                assert!(!a.at.overlaps(&b.at, 0.0), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn a_label_avoids_a_line_and_the_edge() {
        let mut layout = Layout::default();
        // A vertical line just right of the point, and the point near the top edge.
        layout.segments.push(((110.0, 0.0), (110.0, 300.0)));
        let p = layout.place(&label((100.0, 4.0), (1.0, 0.0), "name"));
        assert!(p.at.inside(400.0, 300.0, 1.0), "{p:?}");
        assert!(!p.at.crosses((110.0, 0.0), (110.0, 300.0)), "{p:?}");
    }

    #[test]
    fn a_crowded_label_moves_away_with_a_leader() {
        let mut layout = Layout::default();
        // Text all around the point.
        for dy in [-40.0, -20.0, 0.0, 20.0, 40.0] {
            layout.boxes.push(TextBox {
                x0: 50.0,
                y0: 100.0 + dy - 9.0,
                x1: 350.0,
                y1: 100.0 + dy + 9.0,
            });
        }
        let p = layout.place(&label((200.0, 100.0), (1.0, 0.0), "far"));
        assert!(p.leader.is_some(), "{p:?}");
        assert!(layout.boxes[..5].iter().all(|b| !b.overlaps(&p.at, 0.0)));
    }

    #[test]
    fn segments_cross_boxes() {
        let b = TextBox {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        assert!(b.crosses((-5.0, 5.0), (15.0, 5.0)));
        assert!(b.crosses((5.0, 5.0), (6.0, 6.0)));
        assert!(!b.crosses((-5.0, -1.0), (15.0, -1.0)));
        assert!(!b.crosses((11.0, -5.0), (20.0, 20.0)));
    }
}
