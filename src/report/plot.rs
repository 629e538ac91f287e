//! `report.speed_error.svg` / `.png`: error against speed, one panel per family of cases,
//! one point per form × precision, the Pareto front drawn — with the project's own
//! canvas, which writes the same drawing as PNG and as SVG.

use super::{Family, Report};
use crate::draw::{Align, Canvas, Rgb, palette};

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
    // The shadow families have no error along an axis, only wrong verdicts (acne and
    // leaks), which their table in `report.md` gives: they are not plotted.
    let families: Vec<_> = report
        .families
        .iter()
        .filter(|f| f.stage != "shadow")
        .collect();
    let rows = families.len().div_ceil(COLUMNS).max(1);
    let (w, h) = (PANEL_W * COLUMNS as f32, 110.0 + PANEL_H * rows as f32);
    let mut c = Canvas::with_svg(w as u32, h as u32);
    c.title(
        "Speed against error: every form, f32 (open) and f64 (filled)",
        if report.quick {
            "x: p99 error (relative t, or pixel pitches for rays), log · y: million tests a second (indicative: --quick), log"
        } else {
            "x: p99 error (relative t, or pixel pitches for rays), log · y: million tests a second, log"
        },
    );
    c.text(
        18.0,
        72.0,
        13.0,
        palette::GREY,
        Align::Left,
        "dashed: the Pareto front of the forms without a wrong verdict · red ring: false hits or misses (for boxes, misses on edges)",
    );
    for (k, f) in families.iter().enumerate() {
        let x0 = (k % COLUMNS) as f32 * PANEL_W;
        let y0 = 90.0 + (k / COLUMNS) as f32 * PANEL_H;
        panel(&mut c, f, x0, y0);
    }
    // Labels are placed once every point, line and tick is drawn.
    let figure = c.into_figure();
    let svg = figure.svg.expect("the plot's canvas records SVG");
    (figure.png, svg)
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

/// The Pareto front of a family: by increasing error, each row faster than every one
/// before — of the rows that decide every case right (a form with false hits or misses
/// is no trade-off, whatever its speed).
pub fn pareto_front(f: &Family) -> Vec<&super::Row> {
    let mut sorted: Vec<&super::Row> = f
        .rows
        .iter()
        .filter(|r| super::advice::decides_right(f, r))
        .collect();
    let error = |r: &super::Row| r.accuracy.headline().max(FLOOR);
    sorted.sort_by(|a, b| {
        error(a).total_cmp(&error(b)).then(
            b.speed
                .mtests_per_second
                .total_cmp(&a.speed.mtests_per_second),
        )
    });
    let mut front = Vec::new();
    let mut fastest = f64::NEG_INFINITY;
    for r in sorted {
        if r.speed.mtests_per_second > fastest {
            fastest = r.speed.mtests_per_second;
            front.push(r);
        }
    }
    front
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
    let front: Vec<(f32, f32)> = pareto_front(f)
        .into_iter()
        .map(|r| {
            (
                to_x(r.accuracy.headline().max(FLOOR)),
                to_y(r.speed.mtests_per_second.max(1e-6)),
            )
        })
        .collect();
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
        if !super::advice::decides_right(f, r) {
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
    // Each label goes beside its point, placed with the figure's other labels when
    // the drawing is finished: never on another text nor outside its panel's plot
    // area (the panel title's margin included), over as few points and lines as can
    // be, with a leader line when it had to move away.
    c.label_region(Some((px, py - 14.0, pw, ph + 14.0)));
    if points.iter().all(|p| p.0 <= FLOOR) {
        let note = "every form exact here: error 0";
        c.text(
            px + pw * 0.7,
            py + ph - 12.0,
            11.0,
            palette::GREY,
            Align::Center,
            note,
        );
    }
    for (x, y, color, forms, precision) in &labels {
        let label = format!("{} {precision}", forms.join(", "));
        let side = if *x > px + pw * 0.6 {
            (-1.0, -1.0)
        } else {
            (1.0, -1.0)
        };
        c.label((*x, *y), side, 7.0, 10.0, *color, &label);
    }
    c.label_region(None);
}
