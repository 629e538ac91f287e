//! The figure of stage `transform`, `transform.spaces.png`: one ray in world space and in
//! object space, each panel the section of the solid by the plane through the ray and the
//! object's centre (found by the unit shape's own test), the tangent, both normals, an
//! inset of the two normals at their true angle, and the numbers below.
#![allow(non_snake_case)] // the lecture's symbols: A, D, M, N

use glam::DVec3;

use super::{Case, vec_of};
use crate::draw::{self, Align, Canvas, Pt, Rgb, View, fmt_num, fmt_t, palette};
use crate::precision::{Real, Vector3};
use crate::scene::Shape;
use crate::shapes::Part;
use crate::shapes::placed::unit_solve;
use crate::trace::PlacedTrace;

/// The colours of the figure.
const RIGHT: Rgb = palette::GOOD;
const WRONG: Rgb = palette::BAD;
const SHAPE_FILL: Rgb = [222, 226, 236];

/// The section of the unit solid by the object-space plane through its centre spanned
/// by `a1` and `b1` (orthonormal): boundary points in object space, found by the unit
/// shape's own robust test along rays from the centre, which is inside every unit solid.
fn unit_section(shape: Shape, a1: DVec3, b1: DVec3) -> Vec<DVec3> {
    const STEPS: usize = 720;
    (0..STEPS)
        .filter_map(|k| {
            let theta = std::f64::consts::TAU * k as f64 / STEPS as f64;
            let w = a1 * theta.cos() + b1 * theta.sin();
            let (_, tfar) = unit_solve::<f64>(shape, DVec3::ZERO, w).interval?;
            tfar.is_finite().then(|| w * tfar)
        })
        .collect()
}

/// Whether the unit shape draws its surface at the boundary point `q` (object space):
/// a cylinder's or cone's part may be left out (Inventor's `parts`). A point of a cap has
/// `|y| = 1` up to the few `f64` roundings of the section's `t` (under 1e-12, tested), so
/// `1e-9` tells a cap from the side.
fn drawn_at(shape: Shape, q: DVec3) -> bool {
    const CAP: f64 = 1e-9;
    let part = |top: bool| {
        if q.y >= 1.0 - CAP && top {
            Part::Top
        } else if q.y <= -1.0 + CAP {
            Part::Bottom
        } else {
            Part::Side
        }
    };
    match shape {
        Shape::Sphere | Shape::Cube => true,
        Shape::Cylinder(parts) => parts.has(part(true)),
        Shape::Cone(parts) => parts.has(part(false)),
    }
}

/// The end of an arrow from `from` along `d` (pixels), shortened so that it stays `pad`
/// inside `rect`.
fn arrow_within(from: Pt, d: Pt, rect: (f32, f32, f32, f32), pad: f32) -> Pt {
    let (x0, y0, w, h) = rect;
    let mut s = 1.0f32;
    for (p, v, lo, hi) in [
        (from.0, d.0, x0 + pad, x0 + w - pad),
        (from.1, d.1, y0 + pad, y0 + h - pad),
    ] {
        if v > 0.0 {
            s = s.min(((hi - p) / v).max(0.0));
        } else if v < 0.0 {
            s = s.min(((lo - p) / v).max(0.0));
        }
    }
    (from.0 + d.0 * s, from.1 + d.1 * s)
}

/// The inset of the two normals at the hit, seen along `N × W`: the tangent plane edge on,
/// `N` perpendicular to it and `A·n′` at its true angle, which the panels show only in
/// part (their plane holds the ray, not both normals).
fn normals_inset(c: &mut Canvas, area: (f32, f32, f32, f32), N: DVec3, W: DVec3, angle: f64) {
    let (x0, y0, w, h) = area;
    c.stroke_rect(x0, y0, w, h, palette::LIGHT, 1.0);
    c.text(
        x0 + 8.0,
        y0 + 18.0,
        13.0,
        palette::INK,
        Align::Left,
        "at the hit, seen along N × A·n′",
    );
    let tangent = W - N * W.dot(N);
    let o = (x0 + w / 2.0, y0 + h - 34.0);
    c.line((x0 + 14.0, o.1), (x0 + w - 14.0, o.1), palette::GREY, 1.4);
    c.label(
        (x0 + w - 14.0, o.1),
        (0.0, 1.0),
        4.0,
        11.0,
        palette::GREY,
        "tangent plane",
    );
    let len = (h - 70.0).min(w / 2.0 - 20.0);
    c.arrow(o, (o.0, o.1 - len), RIGHT, 2.4);
    c.label((o.0, o.1 - len), (0.0, -1.0), 4.0, 12.0, RIGHT, "N");
    if tangent.length() > 1e-12 {
        // In the inset's frame: x along the tangent part of W, y along N.
        let (x, y) = (W.dot(tangent.normalize()), W.dot(N));
        let tip = (
            o.0 + (x * f64::from(len)) as f32,
            o.1 - (y * f64::from(len)) as f32,
        );
        c.arrow(o, tip, WRONG, 2.4);
        c.label(
            tip,
            (1.0, 0.0),
            4.0,
            12.0,
            WRONG,
            &format!("A·n′, {}°", fmt_t(angle)),
        );
    } else {
        c.label(o, (1.0, -1.0), 6.0, 12.0, WRONG, "A·n′ ∥ N here");
    }
}

/// The unit shape's equation, for the object panel's title.
fn unit_name(shape: Shape) -> &'static str {
    match shape {
        Shape::Sphere => "the unit sphere |p′| = 1",
        Shape::Cube => "the cube [−1, 1]³",
        Shape::Cylinder(_) => "the unit cylinder x² + z² = 1, |y| ≤ 1",
        Shape::Cone(_) => "the unit cone: radius (1 − y)/2, −1 ≤ y ≤ 1",
    }
}

/// The world name of a placed unit shape.
fn world_name(shape: Shape) -> &'static str {
    match shape {
        Shape::Sphere => "ellipsoid",
        Shape::Cube => "oriented box",
        Shape::Cylinder(_) => "cylinder",
        Shape::Cone(_) => "cone",
    }
}

/// A vector for the figure's text, at the run's precision.
fn v3<T: Real>(v: &crate::trace::Vec3Num<T>) -> String {
    draw::fmt_vec(vec_of(v))
}

/// One panel's geometry: its plane's orthonormal axes, the section's boundary, the eye,
/// the hit point and the normals, all in that panel's space.
struct Panel {
    a: DVec3,
    b: DVec3,
    /// A point of the plane every other point is drawn relative to (the object's centre).
    origin: DVec3,
    boundary: Vec<DVec3>,
    /// Whether the surface at each boundary point is drawn (a cylinder's or cone's parts).
    drawn: Vec<bool>,
    e: DVec3,
    D: DVec3,
    hit: Option<DVec3>,
    /// `(colour, unit vector, label)`, drawn at the hit.
    normals: Vec<(Rgb, DVec3, String)>,
}

/// `transform.spaces.png`: the world panel and the object panel of one ray, each the
/// section of the solid by the plane through the ray and the object's centre (in object
/// space the plane's preimage, through the unit shape's centre), the numbers below.
pub(super) fn spaces_figure<T: Real>(
    case: &Case<T>,
    trace: &PlacedTrace<T>,
    angle: Option<f64>,
) -> draw::Figure {
    let M = case.placed.matrix;
    let A = glam::DMat3::from_mat4(M);
    let Ainv = A.inverse();
    let c = M.w_axis.truncate();
    let (e, D) = (case.e.to_dvec3(), case.D.to_dvec3());
    let (e1, D1) = (Ainv * (e - c), Ainv * D);
    // The world plane: through the ray and c; a ray through c takes any perpendicular.
    let a = D.normalize();
    let toward = c - e;
    let mut b = toward - a * toward.dot(a);
    if b.length() <= 1e-9 * toward.length().max(f64::MIN_POSITIVE) {
        b = a.any_orthonormal_vector();
    }
    // Up in the drawing is the side of the ray nearer the camera's up.
    let b = if b.dot(case.up) < 0.0 { -b } else { b }.normalize();
    // Its preimage in object space, through the origin: spanned by A⁻¹a and A⁻¹b.
    let a1 = D1.normalize();
    let bb = Ainv * b;
    let b1 = (bb - a1 * bb.dot(a1)).normalize();
    let section = unit_section(case.placed.shape, a1, b1);
    let drawn: Vec<bool> = section
        .iter()
        .map(|&q| drawn_at(case.placed.shape, q))
        .collect();
    let t = trace.t.map(|t| t.0.to_f64());
    let n1 = trace.normal_object.as_ref().map(vec_of);
    let N = trace.normal.as_ref().map(vec_of);
    let W = trace.normal_wrong.as_ref().map(vec_of);
    let world = Panel {
        a,
        b,
        origin: c,
        boundary: section.iter().map(|&q| c + A * q).collect(),
        drawn: drawn.clone(),
        e,
        D,
        hit: t.map(|t| e + D * t),
        normals: N
            .zip(W)
            .map(|(N, W)| {
                vec![
                    (WRONG, W, "A·n′ (wrong)".to_string()),
                    (RIGHT, N, "N = A⁻ᵀn′".to_string()),
                ]
            })
            .unwrap_or_default(),
    };
    let object = Panel {
        a: a1,
        b: b1,
        origin: DVec3::ZERO,
        boundary: section,
        drawn,
        e: e1,
        D: D1,
        hit: t.map(|t| e1 + D1 * t),
        normals: n1
            .map(|n| vec![(RIGHT, n, "n′".to_string())])
            .unwrap_or_default(),
    };

    let (w, h) = (1400u32, 940u32);
    let mut cv = Canvas::new(w, h);
    let source = match (case.source, case.pixel) {
        ("teaching", _) => "a teaching example (this scene has no transformed object)".to_string(),
        (source, Some((i, j))) => format!("pixel ({i}, {j}), chosen by {source}"),
        (source, None) => source.to_string(),
    };
    cv.title(
        "transform: intersect in the object's own space — e′ = A⁻¹(e − c), D′ = A⁻¹D, the same t — and bring the normal back by A⁻ᵀ",
        &format!(
            "{} {}, {source} · each panel is the section by the plane through the ray and the object's centre",
            world_name(case.placed.shape),
            trace.index
        ),
    );
    let pw = (w as f32 - 60.0) / 2.0;
    let plot_h = 500.0;
    panel(
        &mut cv,
        (20.0, 70.0, pw, plot_h),
        &format!("world space: the {}", world_name(case.placed.shape)),
        &world,
        ("e", "D"),
    );
    panel(
        &mut cv,
        (40.0 + pw, 70.0, pw, plot_h),
        &format!("object space: {}", unit_name(case.placed.shape)),
        &object,
        ("e′", "D′"),
    );

    // The numbers, at the run's precision, under each panel.
    let opt =
        |x: Option<crate::trace::Num<T>>| x.map_or("none".to_string(), |x| fmt_t(x.0.to_f64()));
    let rows = |name: &str, r: &[crate::trace::Vec3Num<T>; 3]| {
        r.iter()
            .enumerate()
            .map(|(k, r)| format!("{name} row {k} = {}", v3(r)))
            .collect::<Vec<_>>()
    };
    let mut left = vec!["M: p = A·p′ + c".to_string()];
    left.extend(rows("A", &trace.A));
    left.extend([
        format!(
            "c = {}   κ(A) = ‖A‖∞‖A⁻¹‖∞ = {}",
            v3(&trace.c),
            fmt_num(trace.kappa)
        ),
        format!("e = {}   D = {}", draw::fmt_vec(e), draw::fmt_vec(D)),
        format!(
            "t = {}   (the robust form; lecture forms: {})",
            opt(trace.t),
            opt(trace.t_lecture)
        ),
    ]);
    if let (Some(t), Some(N), Some(W)) = (t, N, W) {
        left.push(format!("p = e + t·D = {}", draw::fmt_vec(e + D * t)));
        left.push(format!("N = A⁻ᵀn′/|A⁻ᵀn′| = {}  (used)", draw::fmt_vec(N)));
        left.push(format!("A·n′/|A·n′| = {}  (wrong)", draw::fmt_vec(W)));
        if let Some(angle) = angle {
            left.push(format!(
                "the wrong normal is {}° off the right one",
                fmt_t(angle)
            ));
        }
    }
    let mut right = vec!["M⁻¹: p′ = A⁻¹(p − c)".to_string()];
    right.extend(rows("A⁻¹", &trace.A_inv));
    right.extend([
        format!("e′ = A⁻¹(e − c) = {}", v3(&trace.e_object)),
        format!(
            "D′ = A⁻¹D = {}   |D′| = {}, not normalised",
            v3(&trace.D_object),
            fmt_num(vec_of(&trace.D_object).length())
        ),
    ]);
    if let (Some(d), Some(bound)) = (trace.disc, trace.disc_bound) {
        right.push(format!(
            "disc = {}   graze band |disc| ≤ {}",
            fmt_num(d.0.to_f64()),
            fmt_num(bound.0.to_f64())
        ));
    }
    if let Some([lo, hi]) = trace.interval {
        right.push(format!(
            "inside the unit solid for t in [{}, {}]",
            fmt_t(lo.0.to_f64()),
            fmt_t(hi.0.to_f64())
        ));
    }
    match (t, n1) {
        (Some(t), Some(n1)) => {
            right.push(format!(
                "p′ = e′ + t·D′ = {}  on {}",
                draw::fmt_vec(e1 + D1 * t),
                trace.surface.as_deref().unwrap_or("the surface")
            ));
            right.push(format!(
                "n′ = {}  (the unit shape's normal)",
                draw::fmt_vec(n1)
            ));
        }
        _ => right.push("no hit: the ray misses the unit shape".to_string()),
    }
    let top = 70.0 + plot_h + 24.0;
    cv.paragraph(28.0, top, 13.0, palette::INK, &left);
    cv.paragraph(48.0 + pw, top, 13.0, palette::INK, &right);
    let ly = h as f32 - 92.0;
    draw::legend(
        &mut cv,
        28.0,
        ly,
        13.0,
        &[
            (palette::RAY, "the ray, from the eye; the dot is the hit, at the same t in both panels".to_string()),
            (RIGHT, "the right normal, N = A⁻ᵀn′ (world) and n′ (object): perpendicular to the surface".to_string()),
            (WRONG, "the wrong normal A·n′: the normal mapped like a tangent; it leans off the surface".to_string()),
            (palette::GREY, "dashed: the tangent at the hit, and any part the object leaves out; the arrows are the normals' parts in the drawing's plane".to_string()),
        ],
    );
    if let (Some(N), Some(W), Some(angle)) = (N, W, angle) {
        normals_inset(
            &mut cv,
            (w as f32 - 240.0, h as f32 - 200.0, 220.0, 185.0),
            N,
            W,
            angle,
        );
    }
    cv.into_figure()
}

/// One panel: the section filled, the ray from the eye (or from the panel's edge when the
/// eye is far), the hit, the tangent and the normals.
fn panel(c: &mut Canvas, area: (f32, f32, f32, f32), title: &str, p: &Panel, names: (&str, &str)) {
    let (x0, y0, w, h) = area;
    c.stroke_rect(x0, y0, w, h, palette::LIGHT, 1.0);
    c.text(x0 + 10.0, y0 + 22.0, 15.0, palette::INK, Align::Left, title);
    c.label_region(Some((x0, y0, w, h)));
    let rel = |q: DVec3| q - p.origin;
    // The window: the section and the hit, and the eye when it is near (within three
    // times the section's size of its centre); a far eye is named at the ray's entry
    // instead.
    let size = p
        .boundary
        .iter()
        .map(|&q| rel(q).length())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let eye_near = rel(p.e).length() <= 3.0 * size;
    // The ray: from the eye, or from a point before the section when the eye is far.
    let Dn = p.D.normalize();
    let start = if eye_near {
        p.e
    } else {
        // The hit, or the ray's point nearest the centre.
        let anchor = p
            .hit
            .unwrap_or(p.e + p.D * (rel(p.e).dot(-p.D) / p.D.length_squared()));
        anchor - Dn * (1.6 * size)
    };
    let end = p
        .hit
        .map_or(start + Dn * (3.2 * size), |q| q + Dn * (0.6 * size));
    let mut points: Vec<DVec3> = p.boundary.iter().map(|&q| rel(q)).collect();
    points.extend(p.hit.map(rel));
    points.extend([rel(start), rel(end)]);
    // Room for the normals' arrows at the hit: their parts in the plane, at a third of
    // the section's size.
    if let Some(q) = p.hit {
        for (_, n, _) in &p.normals {
            let inplane = p.a * n.dot(p.a) + p.b * n.dot(p.b);
            points.push(rel(q) + inplane * (size / 3.0));
        }
    }
    let plot = (x0 + 30.0, y0 + 44.0, w - 60.0, h - 70.0);
    let view = View::fit(p.a, p.b, &points, plot);
    let at = |q: DVec3| view.project(rel(q));
    let outline: Vec<Pt> = p.boundary.iter().map(|&q| at(q)).collect();
    if outline.len() >= 3 {
        c.fill_polygon(&outline, SHAPE_FILL, 255);
        // The outline: solid where the surface is drawn, dashed where a part is left out.
        let n = outline.len();
        let mut k = 0;
        while k < n {
            let on = p.drawn[k];
            let mut run = vec![outline[k]];
            let mut m = k;
            while m < n && p.drawn[m] == on {
                m += 1;
                run.push(outline[m % n]);
            }
            let (color, dash) = if on {
                (palette::OBJECT, None)
            } else {
                (palette::GREY, Some(4.0))
            };
            c.polyline(&run, false, color, 1.6, dash);
            k = m;
        }
    }
    c.disc(at(p.origin), 2.5, palette::GREY, 255);

    c.line(at(start), at(end), palette::RAY, 2.0);
    let (s, d) = (at(start), view.project_vector(Dn));
    let dl = (d.0.hypot(d.1)).max(1e-6);
    c.arrow(
        s,
        (s.0 + d.0 / dl * 40.0, s.1 + d.1 / dl * 40.0),
        palette::RAY,
        2.4,
    );
    if eye_near {
        c.disc(s, 4.5, palette::POINT, 255);
        c.label(s, (-1.0, -1.0), 6.0, 13.0, palette::INK, names.0);
    } else {
        c.label(
            s,
            (-1.0, -1.0),
            6.0,
            12.0,
            palette::INK,
            &format!("from {} ({} away)", names.0, fmt_num(rel(p.e).length())),
        );
    }
    c.label(
        (s.0 + d.0 / dl * 40.0, s.1 + d.1 / dl * 40.0),
        (1.0, -1.0),
        4.0,
        13.0,
        palette::RAY,
        names.1,
    );

    if let Some(q) = p.hit {
        let hq = at(q);
        // The tangent: perpendicular, in the drawing, to the right normal's part in the
        // plane (that part is perpendicular to the section's curve).
        if let Some((_, n, _)) = p.normals.iter().find(|(col, _, _)| *col == RIGHT) {
            let v = view.project_vector(*n);
            let l = v.0.hypot(v.1);
            if l > 1e-9 {
                let (tx, ty) = (-v.1 / l * 70.0, v.0 / l * 70.0);
                c.dashed(
                    arrow_within(hq, (-tx, -ty), plot, 2.0),
                    arrow_within(hq, (tx, ty), plot, 2.0),
                    palette::GREY,
                    1.2,
                );
            }
        }
        for (color, n, label) in &p.normals {
            // The normal's part in the drawing's plane, 80 px for a normal in the plane.
            let inplane = (n.dot(p.a).powi(2) + n.dot(p.b).powi(2)).sqrt();
            let v = view.project_vector(*n);
            let l = v.0.hypot(v.1);
            if l > 1e-9 {
                let k = 80.0 * inplane as f32 / l;
                let tip = arrow_within(hq, (v.0 * k, v.1 * k), plot, 18.0);
                c.arrow(hq, tip, *color, 2.4);
                c.label(tip, (v.0 / l, v.1 / l), 5.0, 13.0, *color, label);
            }
        }
        c.disc(hq, 4.0, palette::INK, 255);
    }
    c.label_region(None);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::Parts;

    #[test]
    fn every_section_point_lies_on_its_unit_surface() {
        let (a, b) = (DVec3::new(1.0, 2.0, 0.5).normalize(), DVec3::Z);
        let b = (b - a * b.dot(a)).normalize();
        for (shape, distance) in [
            (
                Shape::Sphere,
                &(|q: DVec3| q.length() - 1.0) as &dyn Fn(DVec3) -> f64,
            ),
            (Shape::Cube, &|q: DVec3| q.abs().max_element() - 1.0),
            (Shape::Cylinder(Parts::ALL), &|q: DVec3| {
                (q.x.hypot(q.z) - 1.0).max(q.y.abs() - 1.0)
            }),
            (Shape::Cone(Parts::ALL), &|q: DVec3| {
                (q.x.hypot(q.z) - 0.5 * (1.0 - q.y)).max(-1.0 - q.y)
            }),
        ] {
            let points = unit_section(shape, a, b);
            assert_eq!(points.len(), 720, "{shape:?}");
            for q in points {
                // The robust tests' t carries a few roundings of f64.
                assert!(distance(q).abs() < 1e-12, "{shape:?}: {q}");
                assert!(q.dot(a.cross(b)).abs() < 1e-12, "{shape:?}: off the plane");
            }
        }
    }
}
