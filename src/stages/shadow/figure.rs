//! The shadow stage's figures: an acne map per method (`shadow.acne.png`), and the offset
//! at one hit point with its error box and the spawned ray (`shadow.offset.png`).

use glam::DVec3;

use super::{
    Judged, Method, PixelClass, ShadedHit, Truth, method_blocked, method_ray, reference_truth,
};
use crate::draw::{self, Align, Canvas, Figure, Pt, Rgb, fmt_t, palette};
use crate::precision::{Real, Vector3};
use crate::stages::rays::direction_camera;

/// The colour of each [`PixelClass`] in the maps.
fn colour(c: PixelClass) -> Rgb {
    match c {
        PixelClass::Background => [45, 47, 58],
        PixelClass::LeftOut => [175, 175, 180],
        PixelClass::Lit => [238, 226, 196],
        PixelClass::Shadowed => [105, 112, 135],
        PixelClass::Acne => [215, 40, 40],
        PixelClass::Leak => [30, 120, 235],
        PixelClass::Both => [200, 40, 200],
    }
}

/// The most a map panel may take, in figure units.
const PANEL: (u32, u32) = (320, 240);

/// Method `m`'s map: one pixel a pixel, enlarged by a whole factor when small; when
/// larger than [`PANEL`], each block of pixels shown by its worst class (so that a single
/// acne pixel stays visible).
fn map_image(judged: &Judged<impl Real>, m: usize) -> (image::RgbImage, u32) {
    let [X, Y] = judged.size;
    let f = X.div_ceil(PANEL.0).max(Y.div_ceil(PANEL.1)).max(1);
    let (w, h) = (X.div_ceil(f), Y.div_ceil(f));
    let mut img = image::RgbImage::new(w, h);
    for (x, y, px) in img.enumerate_pixels_mut() {
        let mut worst = PixelClass::Background;
        for yy in y * f..((y + 1) * f).min(Y) {
            for xx in x * f..((x + 1) * f).min(X) {
                worst = worst.max(judged.classes[(yy * X + xx) as usize][m]);
            }
        }
        *px = image::Rgb(colour(worst));
    }
    let scale = (PANEL.0 / w).min(PANEL.1 / h).clamp(1, 16);
    (img, scale)
}

/// `shadow.acne.png`: the six methods' maps in a grid of three by two, each with its
/// counts, and a legend.
pub fn acne_maps(judged: &Judged<impl Real>) -> Figure {
    let (first, scale) = map_image(judged, 0);
    let (pw, ph) = (first.width() * scale, first.height() * scale);
    let (cols, rows) = (3u32, 2u32);
    let head = 56u32;
    let cell = (pw.max(250) + 16, ph + 52);
    let width = cols * cell.0 + 16;
    let height = head + rows * cell.1 + 70;
    let mut c = Canvas::new(width, height);
    let counts = &judged.counts;
    c.title_within(
        "shadow: acne and leaks of each way to start a shadow ray",
        &format!(
            "{} × {} pixels, {} lights, {} (pixel, light) pairs judged against {} ({} left out)",
            judged.size[0],
            judged.size[1],
            judged.lights.len(),
            counts.judged,
            judged_reference_name(judged),
            counts.other_object + counts.terminator + counts.edge
        ),
        width as f32 - 20.0,
    );
    for (m, method) in Method::ALL.iter().enumerate() {
        let (img, s) = if m == 0 {
            (first.clone(), scale)
        } else {
            map_image(judged, m)
        };
        let (col, row) = (m as u32 % cols, m as u32 / cols);
        let x = 10 + col * cell.0;
        let y = head + row * cell.1;
        let mc = counts.of(*method);
        c.text(
            x as f32,
            y as f32 + 14.0,
            13.0,
            palette::INK,
            Align::Left,
            method.label(),
        );
        c.text(
            x as f32,
            y as f32 + 30.0,
            12.0,
            if mc.acne + mc.leaks == 0 {
                palette::GOOD
            } else {
                palette::BAD
            },
            Align::Left,
            &format!("acne {} · leaks {}", mc.acne, mc.leaks),
        );
        c.blit(x, y + 38, &img, s);
    }
    let entries: Vec<(Rgb, String)> = [
        (PixelClass::Lit, "lit, and found lit"),
        (PixelClass::Shadowed, "in shadow, and found so"),
        (PixelClass::Acne, "acne: lit, found in shadow"),
        (PixelClass::Leak, "leak: in shadow, found lit"),
        (PixelClass::Both, "acne and a leak"),
        (PixelClass::LeftOut, "not judged"),
        (PixelClass::Background, "no object"),
    ]
    .iter()
    .map(|(k, s)| (colour(*k), s.to_string()))
    .collect();
    // Two rows of legend entries along the bottom.
    let y0 = (head + rows * cell.1 + 8) as f32;
    for (k, e) in entries.iter().enumerate() {
        let (col, row) = (k % 4, k / 4);
        draw::legend(
            &mut c,
            12.0 + col as f32 * (width as f32 / 4.0),
            y0 + row as f32 * 24.0,
            12.0,
            std::slice::from_ref(e),
        );
    }
    c.into_figure()
}

fn judged_reference_name<T: Real>(_: &Judged<T>) -> &'static str {
    <T::Reference as Real>::NAME
}

/// The hit the offset figure shows, and every method's origin at it.
#[derive(Clone, Debug)]
pub struct OffsetCase {
    /// How it was chosen.
    pub source: &'static str,
    /// The pixel `(i, j)`.
    pub pixel: (u32, u32),
    /// The light's index.
    pub light: usize,
    /// The object's id.
    pub id: usize,
    /// `p` as computed.
    pub p: DVec3,
    /// `p*`, the reference's point.
    pub p_ref: DVec3,
    /// The unit normal facing the eye.
    pub N: DVec3,
    /// The unit vector to the light.
    pub L: DVec3,
    /// The derived offset `δ`.
    pub delta: f64,
    /// The componentwise bound on `|p − p*|` the figure draws: `4u(|e| + |t||D|)`.
    pub error_box: DVec3,
    /// Each method's origin, whether it found the ray blocked.
    pub origins: Vec<(Method, DVec3, bool)>,
    /// The reference's verdict: `"lit"`, `"shadowed"` or `"not judged"`.
    pub truth: &'static str,
    /// The run's unit roundoff.
    pub u: f64,
}

impl OffsetCase {
    /// As JSON, for `shadow.json`'s `case`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "source": self.source,
            "pixel": [self.pixel.0, self.pixel.1],
            "light": self.light,
            "id": self.id,
            "p": self.p.to_array(),
            "p_reference": self.p_ref.to_array(),
            "N": self.N.to_array(),
            "L": self.L.to_array(),
            "delta": self.delta,
            "error_box": self.error_box.to_array(),
            "truth": self.truth,
            "origins": self.origins.iter().map(|(m, o, b)| serde_json::json!({
                "method": m.id(), "origin": o.to_array(), "blocked": b,
            })).collect::<Vec<_>>(),
        })
    }
}

/// The case to draw: `--pixel`'s first light with a shadow ray; else the first pixel (in
/// storage order) where the ray from `p` itself is acne; else the hit pixel nearest the
/// image's centre that sends a shadow ray; `None` when no pixel sends one.
pub fn choose_case<T: Real>(judged: &Judged<T>, pixel: Option<(u32, u32)>) -> Option<OffsetCase> {
    let [X, Y] = judged.size;
    let at = |i: u32, j: u32| ((Y - 1 - j) * X + i) as usize;
    let of = |(i, j): (u32, u32), source| case_at(judged, i, j, source);
    if let Some(p) = pixel {
        return of(p, "pixel");
    }
    let acne = judged
        .classes
        .iter()
        .position(|c| matches!(c[0], PixelClass::Acne | PixelClass::Both));
    if let Some(k) = acne {
        let (i, j) = ((k as u32) % X, Y - 1 - (k as u32) / X);
        if let Some(c) = of((i, j), "acne without an offset") {
            return Some(c);
        }
    }
    let (ci, cj) = (X / 2, Y / 2);
    let mut best: Option<(u64, (u32, u32))> = None;
    for j in 0..Y {
        for i in 0..X {
            if judged.classes[at(i, j)][0] < PixelClass::Lit {
                continue;
            }
            let d = u64::from(i.abs_diff(ci)).pow(2) + u64::from(j.abs_diff(cj)).pow(2);
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, (i, j)));
            }
        }
    }
    best.and_then(|(_, p)| of(p, "nearest the centre"))
}

fn case_at<T: Real>(
    judged: &Judged<T>,
    i: u32,
    j: u32,
    source: &'static str,
) -> Option<OffsetCase> {
    let [X, Y] = judged.size;
    let k = ((Y - 1 - j) * X + i) as usize;
    let (t, id) = judged.hits.hit(k)?;
    let D = direction_camera(&judged.plane, i, j);
    let hit = ShadedHit::new(&judged.flat, judged.plane.e, D, t, id);
    let (light, rays) = judged.lights.iter().enumerate().find_map(|(n, l)| {
        let rays = Method::ALL.map(|m| method_ray(m, &hit, l));
        rays[0].is_some().then_some((n, rays))
    })?;
    let reference = judged.flat.widen();
    let truth = match reference_truth(&reference, &hit, &judged.lights[light]) {
        Truth::Lit => "lit",
        Truth::Shadowed => "shadowed",
        _ => "not judged",
    };
    // p* on the same rounded ray, met one precision higher.
    let eR = <T::Reference as Real>::V3::from_dvec3(hit.e.to_dvec3());
    let DR = <T::Reference as Real>::V3::from_dvec3(D.to_dvec3());
    let t_ref = super::hit_after(&reference, eR, DR, id, <T::Reference as Real>::ZERO)?;
    let p_ref = (eR + DR * t_ref).to_dvec3();
    let e = hit.e.to_dvec3();
    let Dw = D.to_dvec3();
    let u = T::UNIT_ROUNDOFF;
    let error_box = (e.abs() + Dw.abs() * t.to_f64().abs()) * (4.0 * u);
    let origins = Method::ALL
        .iter()
        .zip(rays)
        .filter_map(|(m, r)| {
            let (ray, t_min) = r?;
            // The origin as the run holds it: rounded to its precision.
            let o = T::V3::from_dvec3(ray.origin).to_dvec3();
            Some((*m, o, method_blocked(&judged.flat, &ray, t_min)))
        })
        .collect();
    let L = method_ray(Method::None, &hit, &judged.lights[light])?.0.L;
    Some(OffsetCase {
        source,
        pixel: (i, j),
        light,
        id,
        p: hit.p,
        p_ref,
        N: hit.N,
        L,
        delta: hit.delta,
        error_box,
        origins,
        truth,
        u,
    })
}

/// `shadow.offset.png`: the hit of [`OffsetCase`] magnified until its rounding shows, in
/// the plane of `N` and `L`: the surface (its tangent plane at `p*`, flat at this
/// scale), the reference point `p*`, the computed `p` with its error box, each method's
/// origin, and the shadow ray the renderer spawns from `p + δN`.
pub fn offset_figure(case: Option<&OffsetCase>) -> Figure {
    let (w, h) = (980u32, 560u32);
    let mut c = Canvas::new(w, h);
    let Some(k) = case else {
        c.title(
            "shadow: the offset at one hit",
            "no pixel sends a shadow ray",
        );
        return c.into_figure();
    };
    c.title_within(
        "shadow: the shadow ray's origin at one hit, magnified",
        &format!(
            "pixel ({}, {}), object {}, light {} ({}); the plane of N and L, seen along the surface",
            k.pixel.0, k.pixel.1, k.id, k.light, k.source
        ),
        w as f32 - 20.0,
    );
    // The plane's axes: the tangent towards the light, and N.
    let tau = (k.L - k.N * k.L.dot(k.N))
        .try_normalize()
        .unwrap_or_else(|| k.N.any_orthonormal_vector());
    let to2 = |q: DVec3| {
        let d = q - k.p_ref;
        (d.dot(tau), d.dot(k.N))
    };
    // The error box's corners, projected.
    let corners: Vec<(f64, f64)> = (0..8)
        .map(|b| {
            let s = |bit: i32| if b & (1 << bit) != 0 { 1.0 } else { -1.0 };
            let d = DVec3::new(s(0), s(1), s(2)) * k.error_box;
            to2(k.p + d)
        })
        .collect();
    // The view: the error box and p, magnified until they fill it; an origin beyond it
    // (an offset much larger than the rounding, as the fixed ones and δ usually are) is
    // an arrow up to the edge, its distance written beside.
    let mut span: f64 = 0.0;
    for q in corners.iter().chain(std::iter::once(&to2(k.p))) {
        span = span.max(q.0.abs()).max(q.1.abs());
    }
    if span.is_nan() || span <= 0.0 {
        span = k.delta.max(f64::MIN_POSITIVE);
    }
    let plot = (30.0f32, 70.0f32, 600.0f32, 460.0f32);
    let unit = (plot.3 as f64 * 0.3) / span;
    let origin_px: Pt = (plot.0 + plot.2 * 0.45, plot.1 + plot.3 * 0.6);
    let px = |q: (f64, f64)| -> Pt {
        (
            origin_px.0 + (q.0 * unit) as f32,
            origin_px.1 - (q.1 * unit) as f32,
        )
    };
    let shown = |q: (f64, f64)| {
        let p = px(q);
        p.0 > plot.0 && p.0 < plot.0 + plot.2 && p.1 > plot.1 && p.1 < plot.1 + plot.3
    };
    c.stroke_rect(plot.0, plot.1, plot.2, plot.3, palette::GREY, 1.0);
    // The surface, and its inside shaded.
    let y_s = origin_px.1;
    c.fill_rect(
        plot.0,
        y_s,
        plot.2,
        plot.1 + plot.3 - y_s,
        palette::LIGHT,
        255,
    );
    c.line((plot.0, y_s), (plot.0 + plot.2, y_s), palette::OBJECT, 2.0);
    c.text(
        plot.0 + 6.0,
        plot.1 + plot.3 - 8.0,
        12.0,
        palette::OBJECT,
        Align::Left,
        "inside the object (the surface's tangent plane at p*)",
    );
    // The error box.
    let hull = convex_hull(corners.iter().map(|&q| px(q)).collect());
    c.fill_polygon(&hull, palette::RAY, 50);
    c.polyline(&hull, true, palette::RAY, 1.0, Some(4.0));
    c.label(
        hull.iter()
            .fold(hull[0], |a, b| if b.0 > a.0 { *b } else { a }),
        (1.0, 0.0),
        6.0,
        12.0,
        palette::RAY,
        "the error box of p",
    );
    c.disc(px((0.0, 0.0)), 4.0, palette::POINT, 255);
    c.label(
        px((0.0, 0.0)),
        (-1.0, 1.0),
        6.0,
        12.0,
        palette::POINT,
        "p* (reference)",
    );
    c.disc(px(to2(k.p)), 4.0, palette::RAY, 255);
    c.label(
        px(to2(k.p)),
        (1.0, -1.0),
        6.0,
        12.0,
        palette::RAY,
        "p = e + t·D, rounded",
    );
    let mut off_scale = Vec::new();
    let mut ray_from = None;
    for (m, o, _) in &k.origins {
        let (colour, name) = match m {
            Method::Derived => (palette::GOOD, "o = p + δN"),
            Method::IntegerUlps => (palette::UP, "integer ulps"),
            Method::Normal => (palette::N, "p + 1e-4·N"),
            _ => continue,
        };
        let q = to2(*o);
        let at = if shown(q) {
            c.disc(px(q), 4.0, colour, 255);
            c.label(px(q), (-1.0, -1.0), 6.0, 12.0, colour, name);
            px(q)
        } else {
            off_scale.push(format!("{name}: {} above p*", fmt_t(q.1)));
            // Up from p to the edge, each off-figure origin a little apart.
            let x = px(to2(k.p)).0 + 14.0 * off_scale.len() as f32;
            let top = (x, plot.1 + 4.0);
            c.arrow((x, y_s - 8.0), top, colour, 1.5);
            let times = q.1 * unit / (f64::from(plot.3) * 0.6);
            let text = format!("{name}: {}× the height shown", fmt_t(times));
            c.label(top, (1.0, 1.0), 4.0, 12.0, colour, &text);
            top
        };
        if *m == Method::Derived {
            ray_from = Some(at);
        }
    }
    // The spawned ray, from the derived origin (or where its arrow leaves the figure).
    if let Some(a) = ray_from {
        let dir = (k.L.dot(tau), k.L.dot(k.N));
        let len = (dir.0 * dir.0 + dir.1 * dir.1)
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let reach = (plot.0 + plot.2 - a.0).min(a.1 - plot.1).max(60.0) as f64 * 0.9;
        let b = (
            a.0 + (dir.0 / len * reach) as f32,
            a.1 - (dir.1 / len * reach) as f32,
        );
        c.arrow(a, b, palette::GOOD, 2.0);
        c.label(
            b,
            (0.0, 1.0),
            4.0,
            12.0,
            palette::GOOD,
            "the shadow ray, towards L",
        );
    }
    // The numbers.
    let x = plot.0 + plot.2 + 24.0;
    let d = k.p - k.p_ref;
    let mut lines = vec![
        format!("shown: {} across", fmt_t(f64::from(plot.2) / unit)),
        format!("u = {}", fmt_t(k.u)),
        format!("|p − p*| = {}", fmt_t(d.length())),
        format!("p − p* along N: {}", fmt_t(d.dot(k.N))),
        "error box 4u(|e| + |t||D|):".to_string(),
        format!("  {}", draw::fmt_vec(k.error_box)),
        format!("δ = {}", fmt_t(k.delta)),
        String::new(),
        format!("the reference: {}", k.truth),
    ];
    for (m, _, b) in &k.origins {
        lines.push(format!(
            "{}: {}",
            m.id(),
            if *b { "blocked" } else { "reaches the light" }
        ));
    }
    if !off_scale.is_empty() {
        lines.push(String::new());
        lines.push("off the figure:".to_string());
        lines.extend(off_scale);
    }
    lines.push(String::new());
    let across = f64::from(plot.2) / unit;
    lines.push(format!(
        "t > 1e-3 skips {} figure widths along L",
        fmt_t(1e-3 / across)
    ));
    c.paragraph(x, plot.1 + 8.0, 12.0, palette::INK, &lines);
    c.into_figure()
}

/// The convex hull of a few points (gift wrapping), in order around it.
fn convex_hull(mut pts: Vec<Pt>) -> Vec<Pt> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Pt, a: Pt, b: Pt| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<Pt> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<Pt> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}
