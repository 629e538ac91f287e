//! Stage `slab2d`: the slab method in two dimensions, as the lecture draws it.
//!
//! Lecture step 4. A rectangle `[x1,x2]×[y1,y2]` is the overlap of two *slabs*, the
//! strip `x1 ≤ x ≤ x2` and the strip `y1 ≤ y ≤ y2`. A ray `o + t·D` is inside the
//! x-slab for `t` in one interval, and inside the y-slab for `t` in another:
//!
//! ```text
//! tx1 = (x1 − ox)/Dx    tx2 = (x2 − ox)/Dx    swapped if Dx < 0, so txmin ≤ txmax
//! ty1 = (y1 − oy)/Dy    ty2 = (y2 − oy)/Dy    swapped if Dy < 0
//! Dx = 0: inside the x-slab for every t if x1 ≤ ox ≤ x2, for no t otherwise
//! tnear = max(txmin, tymin)    tfar = min(txmax, tymax)
//! hit  ⇔  tnear ≤ tfar (the intervals overlap)  and  tfar ≥ 0 (not behind the origin)
//! ```
//!
//! The hit point is `tnear`, or `tfar` when the origin is inside (`tnear < 0 ≤ tfar`):
//! then the ray starts inside and the first surface it meets is where it leaves.
//!
//! The functions here are generic over the number of axes, so [`super::slab3d`] runs the
//! very same lecture loop in 3D beside its robust form.
#![allow(non_snake_case)] // D is the lecture's symbol.

use serde_json::json;

use crate::draw::{self, Align, Canvas, Pt, Rgb, View, fmt_num, fmt_t, palette};
use crate::output::Artifact;
use crate::scene::{Ray2d, Rect2d, Slab2dSpec};

// The slab math — one slab's interval, their combination, the lecture's loop, the robust
// 3D test — lives with the other shapes; this stage keeps its run and its figures.
pub use crate::shapes::slab::*;

/// The verdict as a diagram label: its colour (green for a hit, red for a miss) and
/// the sentence, with `t` when there is one.
pub fn verdict_label<const N: usize>(s: &Slabs<f64, N>) -> (Rgb, String) {
    let color = if s.verdict.is_hit() {
        palette::GOOD
    } else {
        palette::BAD
    };
    let t = s.t.map_or(String::new(), |t| format!(", t = {}", fmt_t(t)));
    (color, format!("{}{t}", s.verdict.describe()))
}

/// The built-in rectangle of the teaching set.
pub fn teaching_rect() -> Rect2d {
    Rect2d {
        min: [1.0, 1.0],
        max: [4.0, 3.0],
    }
}

/// The built-in teaching rays, one per case of the lecture, with the verdict each must
/// get (checked by a unit test).
pub fn teaching_rays() -> Vec<(Ray2d, &'static str)> {
    let ray = |label: &str, origin: [f64; 2], dir: [f64; 2]| Ray2d {
        label: label.to_string(),
        origin,
        dir,
    };
    vec![
        (ray("hit", [0.0, 0.0], [1.0, 0.8]), "hit"),
        (
            ray("miss: txmin > tymax", [0.0, 0.0], [1.0, 4.0]),
            "gap x>y",
        ),
        (
            ray("miss: tymin > txmax", [0.0, 0.0], [4.0, 0.5]),
            "gap y>x",
        ),
        (
            ray("Dx = 0 inside the x-slab", [2.0, 0.0], [0.0, 1.0]),
            "hit",
        ),
        (
            ray("Dx = 0 outside the x-slab", [5.0, 0.0], [0.0, 1.0]),
            "parallel x",
        ),
        (ray("origin inside", [2.0, 2.0], [1.0, 0.5]), "inside"),
        (ray("rectangle behind", [6.0, 2.0], [1.0, 0.0]), "behind"),
    ]
}

/// The 2D result of one ray.
fn solve_2d(rect: &Rect2d, ray: &Ray2d) -> Slabs<f64, 2> {
    slabs_lecture(ray.origin, ray.dir, rect.min, rect.max)
}

/// The stage entry point: `slab2d.intervals.png` and `slab2d.json` for the scene's
/// `[slab2d]` table (or the teaching set), plus `extra` rays from `--ray2d`.
pub fn run(spec: Option<&Slab2dSpec>, extra: &[Ray2d]) -> Vec<Artifact> {
    let rect = spec.and_then(|s| s.rect).unwrap_or_else(teaching_rect);
    let mut rays: Vec<Ray2d> = match spec {
        Some(s) if !s.rays.is_empty() => s.rays.clone(),
        _ => teaching_rays().into_iter().map(|(r, _)| r).collect(),
    };
    rays.extend(extra.iter().cloned());
    let results: Vec<Slabs<f64, 2>> = rays.iter().map(|r| solve_2d(&rect, r)).collect();
    let entries: Vec<serde_json::Value> = rays
        .iter()
        .zip(&results)
        .map(|(ray, s)| {
            let overlap = (s.tnear <= s.tfar).then_some([s.tnear, s.tfar]);
            json!({
                "label": ray.label, "origin": ray.origin, "dir": ray.dir,
                "x": interval_json(s.intervals[0]), "y": interval_json(s.intervals[1]),
                "tnear": number_json(s.tnear), "tfar": number_json(s.tfar),
                "overlap": overlap.map(|[a, b]| [number_json(a), number_json(b)]),
                "verdict": s.verdict, "explanation": s.verdict.describe(),
                "hit": s.verdict.is_hit(), "t": s.t.map(number_json),
            })
        })
        .collect();
    let numbers = json!({
        "stage": "slab2d",
        "rect": { "min": rect.min, "max": rect.max },
        "rays": entries,
    });
    vec![
        Artifact::figure(
            "slab2d.intervals.png",
            intervals_diagram(&rect, &rays, &results),
        ),
        Artifact::json("slab2d.json", numbers),
    ]
}

/// A number for JSON: ±∞ as the strings `"inf"` / `"-inf"`.
pub fn number_json(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else if x > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

/// An interval for JSON: `[t1, t2]`.
pub fn interval_json(iv: Interval<f64>) -> serde_json::Value {
    json!([number_json(iv.t1), number_json(iv.t2)])
}

/// Colours of the 2D diagram.
const X_COLOR: Rgb = [215, 60, 50];
const Y_COLOR: Rgb = [40, 140, 60];
const OVERLAP: Rgb = [250, 190, 20];

/// `slab2d.intervals.png`: one panel per ray.
fn intervals_diagram(
    rect: &Rect2d,
    rays: &[Ray2d],
    results: &[Slabs<f64, 2>],
) -> crate::draw::Figure {
    const COLS: usize = 4;
    const PW: f32 = 400.0;
    const PH: f32 = 380.0;
    // Forty-eight panels at most (12 rows): the picture stays a picture, whatever the
    // number of rays; every ray is in slab2d.json.
    const MAX_PANELS: usize = 48;
    let shown = rays.len().min(MAX_PANELS);
    let rows = shown.div_ceil(COLS).max(1);
    let (w, h) = (COLS as f32 * PW + 20.0, rows as f32 * PH + 180.0);
    let mut c = Canvas::new(w as u32, h as u32);
    c.title("slab2d: a ray is inside each slab for an interval of t; it hits where they overlap", &format!(
            "rectangle [{}, {}] × [{}, {}]  ·  ray p(t) = o + t·D  ·  hit ⇔ tnear = max(txmin, tymin) ≤ tfar = min(txmax, tymax) and tfar ≥ 0",
            fmt_num(rect.min[0]),
            fmt_num(rect.max[0]),
            fmt_num(rect.min[1]),
            fmt_num(rect.max[1])
        ));

    // One world window for every panel, so the panels compare — widened for a panel
    // whose intervals end outside it (`panel_window`).
    let mut lo = rect.min;
    let mut hi = rect.max;
    for r in rays {
        for k in 0..2 {
            lo[k] = lo[k].min(r.origin[k]);
            hi[k] = hi[k].max(r.origin[k]);
        }
    }
    let pad = 0.18 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let window = Rect2d {
        min: [lo[0] - pad, lo[1] - pad],
        max: [hi[0] + pad, hi[1] + pad],
    };

    if rays.len() > shown {
        let note = format!(
            "… and {} more rays, not drawn (all are in slab2d.json)",
            rays.len() - shown
        );
        c.text(
            16.0,
            rows as f32 * PH + 72.0,
            13.0,
            palette::INK,
            Align::Left,
            &note,
        );
    }
    for (k, (ray, s)) in rays.iter().zip(results).take(shown).enumerate() {
        let (col, row) = (k % COLS, k / COLS);
        let (x0, y0) = (col as f32 * PW + 10.0, row as f32 * PH + 70.0);
        panel(
            &mut c,
            (x0, y0, PW - 20.0, PH - 20.0),
            rect,
            &panel_window(&window, ray, s),
            k,
            ray,
            s,
        );
    }

    let ly = rows as f32 * PH + 80.0;
    draw::legend(
        &mut c,
        16.0,
        ly,
        13.0,
        &[
            (
                blend(X_COLOR),
                "x-slab x1 ≤ x ≤ x2 (band) and the ray's x-interval [txmin, txmax]".to_string(),
            ),
            (
                blend(Y_COLOR),
                "y-slab y1 ≤ y ≤ y2 (band) and the ray's y-interval [tymin, tymax]".to_string(),
            ),
            (
                OVERLAP,
                "overlap [tnear, tfar]: inside both slabs = inside the rectangle".to_string(),
            ),
            (
                palette::INK,
                "gap between the intervals (dashed): a miss".to_string(),
            ),
        ],
    );
    c.text(
        700.0,
        ly + 10.0,
        13.0,
        palette::GREY,
        Align::Left,
        "t = 0 at the origin o (dot), increasing along the arrow; t values at the interval ends",
    );
    c.text(
        700.0,
        ly + 30.0,
        13.0,
        palette::GREY,
        Align::Left,
        "Dx = 0: inside the x-slab for every t (−∞, ∞), or for none; origin inside: exit at tfar",
    );
    c.into_figure()
}

/// A light version of a colour for bands.
fn blend(c: Rgb) -> Rgb {
    c.map(|x| ((u16::from(x) + 3 * 255) / 4) as u8)
}

/// The world window of one ray's panel: the common `window`, grown (with a margin) to
/// hold every finite end of the ray's x- and y-intervals, so that no interval and no gap
/// lies off its panel (`o = (0, 0)`, `D = (4, 0.5)` has its y-interval at x = 8 … 24).
fn panel_window(window: &Rect2d, ray: &Ray2d, s: &Slabs<f64, 2>) -> Rect2d {
    let (mut lo, mut hi) = (window.min, window.max);
    let mut grown = false;
    let ends = s.intervals.iter().flat_map(|iv| [iv.t1, iv.t2]);
    for t in ends.filter(|t| t.is_finite()) {
        for k in 0..2 {
            let x = ray.origin[k] + t * ray.dir[k];
            if x < lo[k] || x > hi[k] {
                grown = true;
            }
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
        }
    }
    if !grown {
        return *window;
    }
    let pad = 0.08 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    Rect2d {
        min: [lo[0] - pad, lo[1] - pad],
        max: [hi[0] + pad, hi[1] + pad],
    }
}

/// One ray's panel.
fn panel(
    c: &mut Canvas,
    area: (f32, f32, f32, f32),
    rect: &Rect2d,
    window: &Rect2d,
    k: usize,
    ray: &Ray2d,
    s: &Slabs<f64, 2>,
) {
    use glam::DVec3;
    let (x0, y0, w, h) = area;
    c.stroke_rect(x0, y0, w, h, palette::LIGHT, 1.0);
    let title = crate::draw::fit(&format!("{}. {}", k + 1, ray.label), 14.0, w - 16.0);
    c.text(x0 + 8.0, y0 + 20.0, 14.0, palette::INK, Align::Left, &title);
    // This panel's labels stay in it.
    c.label_region(Some((x0, y0, w, h)));
    let plot = (x0 + 10.0, y0 + 30.0, w - 20.0, h - 110.0);
    let corners = [
        DVec3::new(window.min[0], window.min[1], 0.0),
        DVec3::new(window.max[0], window.max[1], 0.0),
    ];
    let view = View::fit(DVec3::X, DVec3::Y, &corners, plot);
    let p = |x: f64, y: f64| view.project(DVec3::new(x, y, 0.0));
    let (wl, wh) = (
        p(window.min[0], window.min[1]),
        p(window.max[0], window.max[1]),
    );
    // The two slabs as bands across the window, then the rectangle.
    let (bx0, bx1) = (p(rect.min[0], 0.0).0, p(rect.max[0], 0.0).0);
    c.fill_rect(
        bx0,
        wh.1,
        (bx1 - bx0).max(1.0),
        wl.1 - wh.1,
        blend(X_COLOR),
        150,
    );
    let (by0, by1) = (p(0.0, rect.max[1]).1, p(0.0, rect.min[1]).1);
    c.fill_rect(
        wl.0,
        by0,
        wh.0 - wl.0,
        (by1 - by0).max(1.0),
        blend(Y_COLOR),
        150,
    );
    let r0 = p(rect.min[0], rect.max[1]);
    let r1 = p(rect.max[0], rect.min[1]);
    c.stroke_rect(
        r0.0,
        r0.1,
        (r1.0 - r0.0).max(1.0),
        (r1.1 - r0.1).max(1.0),
        palette::INK,
        1.6,
    );
    c.label((bx0, wl.1), (0.0, 1.0), 3.0, 11.0, X_COLOR, "x1");
    c.label((bx1, wl.1), (0.0, 1.0), 3.0, 11.0, X_COLOR, "x2");
    c.label((wl.0, by1), (-1.0, 0.0), 3.0, 11.0, Y_COLOR, "y1");
    c.label((wl.0, by0), (-1.0, 0.0), 3.0, 11.0, Y_COLOR, "y2");

    // The part of the ray's line inside the window: the window is a box too.
    let along = |t: f64| {
        p(
            ray.origin[0] + t * ray.dir[0],
            ray.origin[1] + t * ray.dir[1],
        )
    };
    let win = slabs_lecture(ray.origin, ray.dir, window.min, window.max);
    let (t_lo, t_hi) = (win.tnear.max(-1e9), win.tfar.min(1e9));
    let clamp = |t: f64| t.clamp(t_lo, t_hi);
    let (ux, uy) = {
        let a = along(0.0);
        let b = along(1.0);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt().max(1e-6);
        (dx / len, dy / len)
    };
    // Normal offset so the two intervals sit side by side along the ray.
    let offset = |pt: Pt, d: f32| (pt.0 - uy * d, pt.1 + ux * d);
    c.dashed(
        along(t_lo.max(0.0).min(t_hi)),
        along(t_lo),
        palette::GREY,
        1.0,
    );
    c.line(
        along(0.0f64.clamp(t_lo, t_hi)),
        along(t_hi),
        palette::GREY,
        1.4,
    );

    let segment = |c: &mut Canvas, iv: Interval<f64>, d: f32, color: Rgb| {
        if iv.t1 > iv.t2 {
            return;
        }
        let (a, b) = (clamp(iv.t1), clamp(iv.t2));
        if a < b {
            c.line(offset(along(a), d), offset(along(b), d), color, 5.0);
        }
    };
    segment(c, s.intervals[0], -5.0, X_COLOR);
    segment(c, s.intervals[1], 5.0, Y_COLOR);
    if s.tnear <= s.tfar {
        let (a, b) = (clamp(s.tnear), clamp(s.tfar));
        if a < b {
            c.line(along(a), along(b), OVERLAP, 4.0);
        }
    } else if s.tnear.is_finite() && s.tfar.is_finite() {
        // The gap between the interval that ends first and the one that starts last.
        let (a, b) = (along(clamp(s.tfar)), along(clamp(s.tnear)));
        c.polyline(
            &[offset(a, 12.0), offset(b, 12.0)],
            false,
            palette::INK,
            1.6,
            Some(4.0),
        );
        let mid = offset(((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0), 12.0);
        c.label(mid, (-uy, ux), 4.0, 12.0, palette::INK, "gap");
    }
    // Interval ends, labelled with their t.
    for (iv, d, color, name) in [
        (s.intervals[0], -16.0f32, X_COLOR, "x"),
        (s.intervals[1], 16.0, Y_COLOR, "y"),
    ] {
        for (t, end) in [(iv.t1, "min"), (iv.t2, "max")] {
            if t.is_finite() && t >= t_lo && t <= t_hi {
                let q = along(t);
                c.disc(q, 3.0, color, 255);
                // On its interval's side of the ray.
                c.label(
                    q,
                    (-uy * d.signum(), ux * d.signum()),
                    d.abs(),
                    11.0,
                    color,
                    &format!("t{name}{end}={}", fmt_t(t)),
                );
            }
        }
    }
    // The origin and the direction.
    let o = along(0.0);
    c.disc(o, 4.5, palette::INK, 255);
    c.arrow(o, (o.0 + ux * 34.0, o.1 + uy * 34.0), palette::INK, 2.0);
    c.label(o, (-1.0, 1.0), 6.0, 12.0, palette::INK, "o");
    c.label_region(None);

    // Numbers and verdict under the plot.
    let fmt_iv = |iv: Interval<f64>| {
        if iv.t1 > iv.t2 {
            "empty".to_string()
        } else {
            format!("[{}, {}]", fmt_t(iv.t1), fmt_t(iv.t2))
        }
    };
    let top = y0 + h - 72.0;
    let lines = [
        format!(
            "o = ({}, {})   D = ({}, {})",
            fmt_t(ray.origin[0]),
            fmt_t(ray.origin[1]),
            fmt_t(ray.dir[0]),
            fmt_t(ray.dir[1])
        ),
        format!(
            "x: {}   y: {}",
            fmt_iv(s.intervals[0]),
            fmt_iv(s.intervals[1])
        ),
        format!("tnear = {}   tfar = {}", fmt_t(s.tnear), fmt_t(s.tfar)),
    ];
    c.paragraph(x0 + 8.0, top, 12.0, palette::INK, &lines);
    let (color, label) = verdict_label(s);
    c.text(x0 + 8.0, y0 + h - 8.0, 13.0, color, Align::Left, &label);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_interval_end_lies_in_its_panel() {
        let rect = teaching_rect();
        let mut rays: Vec<Ray2d> = teaching_rays().into_iter().map(|(r, _)| r).collect();
        rays.push(Ray2d {
            label: "--ray2d 0,0.5,1,-0.1".into(),
            origin: [0.0, 0.5],
            dir: [1.0, -0.1],
        });
        let common = Rect2d {
            min: [-1.0, -1.0],
            max: [5.0, 4.0],
        };
        for ray in &rays {
            let s = solve_2d(&rect, ray);
            let w = panel_window(&common, ray, &s);
            for iv in s.intervals {
                for t in [iv.t1, iv.t2].into_iter().filter(|t| t.is_finite()) {
                    for k in 0..2 {
                        let x = ray.origin[k] + t * ray.dir[k];
                        assert!((w.min[k]..=w.max[k]).contains(&x), "{}: t = {t}", ray.label);
                    }
                }
            }
        }
    }

    #[test]
    fn every_teaching_ray_gets_its_documented_verdict() {
        let rect = teaching_rect();
        for (ray, expected) in teaching_rays() {
            let s = solve_2d(&rect, &ray);
            let got = match s.verdict {
                SlabVerdict::Hit => "hit",
                SlabVerdict::Inside => "inside",
                SlabVerdict::ParallelOutside { axis: 0 } => "parallel x",
                SlabVerdict::ParallelOutside { .. } => "parallel y",
                SlabVerdict::Gap {
                    near_axis: 0,
                    far_axis: 1,
                } => "gap x>y",
                SlabVerdict::Gap {
                    near_axis: 1,
                    far_axis: 0,
                } => "gap y>x",
                SlabVerdict::Gap { .. } => "gap other",
                SlabVerdict::Behind => "behind",
            };
            assert_eq!(got, expected, "{}: {s:?}", ray.label);
        }
    }

    #[test]
    fn hand_computed_intervals() {
        // o = (0,0), D = (1, 0.8) against [1,4]×[1,3]: x in [1, 4], y in [1.25, 3.75].
        let s = slabs_lecture([0.0, 0.0], [1.0, 0.8], [1.0, 1.0], [4.0, 3.0]);
        assert_eq!(s.intervals[0], Interval { t1: 1.0, t2: 4.0 });
        assert_eq!(s.intervals[1], Interval { t1: 1.25, t2: 3.75 });
        assert_eq!((s.tnear, s.tfar, s.t), (1.25, 3.75, Some(1.25)));
        // Negative D swaps: o = (5, 2), D = (−1, 0) enters at x2 (t = 1), leaves at x1 (t = 4).
        let s = slabs_lecture([5.0, 2.0], [-1.0, 0.0], [1.0, 1.0], [4.0, 3.0]);
        assert_eq!(s.intervals[0], Interval { t1: 1.0, t2: 4.0 });
        assert_eq!(
            s.intervals[1],
            Interval {
                t1: f64::NEG_INFINITY,
                t2: f64::INFINITY
            }
        );
        assert_eq!(s.t, Some(1.0));
    }

    #[test]
    fn origin_inside_returns_the_exit() {
        let s = slabs_lecture([2.0, 2.0], [1.0, 0.5], [1.0, 1.0], [4.0, 3.0]);
        assert_eq!(s.verdict, SlabVerdict::Inside);
        assert_eq!(s.t, Some(2.0));
    }
}
