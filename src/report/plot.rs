//! `report.speed_error.svg` / `.png`: error against speed, one panel per family of cases,
//! one point per form × precision, the Pareto front drawn — with the project's own
//! canvas, which writes the same drawing as PNG and as SVG.

use super::{Family, Report};
use crate::draw::{Align, Canvas, Rgb, palette, text_width};

/// Panel size and grid.
const PANEL_W: f32 = 380.0;
const PANEL_H: f32 = 270.0;
const COLUMNS: usize = 3;
/// Plot area inside a panel.
const LEFT: f32 = 58.0;
const RIGHT: f32 = 14.0;
const TOP: f32 = 44.0;
const BOTTOM: f32 = 40.0;
/// Points closer than this many pixels (on both axes) share one label.
const LABEL_MERGE: f32 = 9.0;
/// Errors below this are drawn at it (an exact form has no place on a log axis).
const FLOOR: f64 = 1e-18;

/// A colour per form, by the order a family lists them.
const FORM_COLORS: [Rgb; 4] = [palette::BAD, palette::UP, palette::RAY, palette::GOOD];

/// The figure, as a PNG image and as SVG text.
pub fn speed_error(report: &Report) -> (image::RgbImage, String) {
    let families = &report.families;
    let rows = families.len().div_ceil(COLUMNS).max(1);
    let (w, h) = (PANEL_W * COLUMNS as f32, 90.0 + PANEL_H * rows as f32);
    let mut c = Canvas::with_svg(w as u32, h as u32);
    c.title(
        "Speed against error: every form, f32 (open) and f64 (filled)",
        "x: p99 error (relative t, or pixel pitches for ray directions), log · y: million tests per second, log · \
         dashed: the Pareto front · red ring: false hits or misses",
    );
    for (k, f) in families.iter().enumerate() {
        let x0 = (k % COLUMNS) as f32 * PANEL_W;
        let y0 = 70.0 + (k / COLUMNS) as f32 * PANEL_H;
        panel(&mut c, f, x0, y0);
    }
    let svg = c.to_svg();
    (c.into_rgb(), svg)
}

/// Round `lo .. hi` outwards to whole decades, at least one decade wide.
fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let (mut a, mut b) = (lo.log10().floor(), hi.log10().ceil());
    if b <= a {
        b = a + 1.0;
    }
    if !a.is_finite() || !b.is_finite() {
        a = -1.0;
        b = 1.0;
    }
    (a, b)
}

fn panel(c: &mut Canvas, f: &Family, x0: f32, y0: f32) {
    let (pw, ph) = (PANEL_W - LEFT - RIGHT, PANEL_H - TOP - BOTTOM);
    let (px, py) = (x0 + LEFT, y0 + TOP);
    c.text(
        x0 + 8.0,
        y0 + 18.0,
        13.0,
        palette::INK,
        Align::Left,
        &format!("{} · {}", f.stage, f.name),
    );
    let points: Vec<(f64, f64, &super::Row, usize)> = f
        .rows
        .iter()
        .map(|r| {
            let form_index = f.rows.iter().position(|o| o.form == r.form).unwrap_or(0);
            (
                r.accuracy.headline().max(FLOOR),
                r.speed.mtests_per_second.max(1e-6),
                r,
                form_index,
            )
        })
        .collect();
    if points.is_empty() {
        return;
    }
    let (ex0, ex1) = decades(
        points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
        points.iter().map(|p| p.0).fold(0.0, f64::max),
    );
    let (sy0, sy1) = decades(
        points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
        points.iter().map(|p| p.1).fold(0.0, f64::max),
    );
    let to_x = |e: f64| px + ((e.log10() - ex0) / (ex1 - ex0)) as f32 * pw;
    let to_y = |s: f64| py + ph - ((s.log10() - sy0) / (sy1 - sy0)) as f32 * ph;
    c.stroke_rect(px, py, pw, ph, palette::GREY, 1.0);
    // Decade ticks: every decade when there are few, else every other.
    let step_x = if ex1 - ex0 > 8.0 { 2 } else { 1 };
    let mut d = ex0 as i32;
    while d <= ex1 as i32 {
        let x = to_x(10f64.powi(d));
        c.line((x, py + ph), (x, py + ph + 4.0), palette::GREY, 1.0);
        c.text(
            x,
            py + ph + 16.0,
            10.0,
            palette::GREY,
            Align::Center,
            &format!("1e{d}"),
        );
        d += step_x;
    }
    for d in sy0 as i32..=sy1 as i32 {
        let y = to_y(10f64.powi(d));
        c.line((px - 4.0, y), (px, y), palette::GREY, 1.0);
        c.text(
            px - 6.0,
            y + 4.0,
            10.0,
            palette::GREY,
            Align::Right,
            &format!("1e{d}"),
        );
    }
    // The Pareto front: by increasing error, each point faster than every one before.
    let mut sorted: Vec<&(f64, f64, &super::Row, usize)> = points.iter().collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    let mut front: Vec<(f32, f32)> = Vec::new();
    let mut fastest = f64::NEG_INFINITY;
    for p in sorted {
        if p.1 > fastest {
            fastest = p.1;
            front.push((to_x(p.0), to_y(p.1)));
        }
    }
    if front.len() > 1 {
        c.polyline(&front, false, palette::GREY, 1.2, Some(4.0));
    }
    // Points that fall within a few pixels of an earlier one share its label
    // ("lecture, press f32"), so coincident forms do not print over each other.
    let mut labels: Vec<(f32, f32, Rgb, Vec<&str>, &str)> = Vec::new();
    for (e, s, r, form) in &points {
        let (x, y) = (to_x(*e), to_y(*s));
        let color = FORM_COLORS[form % FORM_COLORS.len()];
        if r.precision == "f64" {
            c.disc((x, y), 5.0, color, 255);
        } else {
            c.disc((x, y), 5.0, [255, 255, 255], 255);
            c.circle((x, y), 5.0, color, 2.0, None);
        }
        if r.accuracy.wrong_verdicts() > 0 {
            c.circle((x, y), 8.5, palette::BAD, 1.5, None);
        }
        let near = labels.iter_mut().find(|l| {
            l.4 == r.precision && (l.0 - x).abs() < LABEL_MERGE && (l.1 - y).abs() < LABEL_MERGE
        });
        match near {
            Some(l) => l.3.push(&r.form),
            None => labels.push((x, y, color, vec![&r.form], r.precision)),
        }
    }
    // Each label goes to the first of a few places beside its point (above, below, then
    // further out) where it overlaps no label placed before it and stays in the panel.
    let mut placed: Vec<[f32; 4]> = Vec::new();
    if points.iter().all(|p| p.0 <= FLOOR) {
        let note = "every form exact here: error 0";
        let (nx, ny) = (px + pw * 0.7, py + ph - 12.0);
        let half = text_width(note, 11.0) / 2.0;
        placed.push([nx - half, ny - 10.0, nx + half, ny + 3.0]);
        c.text(nx, ny, 11.0, palette::GREY, Align::Center, note);
    }
    for (x, y, color, forms, precision) in &labels {
        let label = format!("{} {precision}", forms.join(", "));
        let width = text_width(&label, 10.0);
        let align = if *x > px + pw * 0.6 {
            Align::Right
        } else {
            Align::Left
        };
        let left = if align == Align::Right {
            x - 7.0 - width
        } else {
            x + 7.0
        };
        let boxed = |baseline: f32| [left, baseline - 10.0, left + width, baseline + 3.0];
        let overlaps = |b: &[f32; 4]| {
            placed
                .iter()
                .any(|p| b[0] < p[2] && p[0] < b[2] && b[1] < p[3] && p[1] < b[3])
        };
        // Within the plot area, or into the top margin below the panel title.
        let inside = |b: &[f32; 4]| b[1] >= py - 14.0 && b[3] <= py + ph;
        let baseline = [-9.0, 17.0, -21.0, 29.0, -33.0, 41.0]
            .iter()
            .map(|dy| y + dy)
            .find(|&yb| !overlaps(&boxed(yb)) && inside(&boxed(yb)))
            .unwrap_or(y - 9.0);
        placed.push(boxed(baseline));
        let anchor = if align == Align::Right {
            x - 7.0
        } else {
            x + 7.0
        };
        c.text(anchor, baseline, 10.0, *color, align, &label);
    }
}
