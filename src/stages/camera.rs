//! Stage `camera`: the camera frame `(u, v, n)` and the image plane.
//!
//! Lecture step 1. From the eye `e`, the centre of interest `COI` and the view-up
//! `V_up`:
//!
//! ```text
//! N = e − COI        n = N / |N|        (n points away from the scene)
//! U = V_up × n       u = U / |U|
//! v = n × u          (already unit length)
//! ```
//!
//! then the image plane at distance `d` in front of the eye, `θv` high:
//!
//! ```text
//! H = 2·d·tan(θv/2)     W = H·aspect
//! C = e − d·n           L = C − u·W/2 − v·H/2
//! ```
//!
//! The frame is always computed in `f64`; [`ImagePlane`] rounds it once to the run's
//! precision. Outputs: `camera.frustum.png` (an oblique view of eye, frame, image plane,
//! frustum and scene) and `camera.json` (the numbers).
#![allow(non_snake_case)] // N, U, H, W, C, L are the lecture's symbols.

use glam::DVec3;
use serde_json::json;

use crate::draw::{self, Align, Canvas, Pt, View, fmt_num, fmt_vec, palette};
use crate::output::Artifact;
use crate::precision::{Real, Vector3, widen};
use crate::scene::{AxisBox, BOX_EDGES, CameraSpec, Scene, Sphere};

pub use crate::frame::{Frame, FrameError, MIN_SIN_UP_VIEW, camera_frame, orthonormality_errors};

/// The camera at one precision: frame and image plane, every lecture symbol the pixel
/// mapping needs.
#[derive(Clone, Copy, Debug)]
pub struct ImagePlane<T: Real> {
    /// Eye `e`.
    pub e: T::V3,
    /// `n`.
    pub n: T::V3,
    /// `u`.
    pub u: T::V3,
    /// `v`.
    pub v: T::V3,
    /// Image-plane distance `d`.
    pub d: T,
    /// Image-plane height `H = 2·d·tan(θv/2)`.
    pub H: T,
    /// Image-plane width `W = H·aspect`.
    pub W: T,
    /// Centre of the image plane `C = e − d·n`.
    pub C: T::V3,
    /// Lower-left corner `L = C − u·W/2 − v·H/2`.
    pub L: T::V3,
    /// Where in its pixel a ray passes, from the pixel's lower-left corner: ½ (the
    /// centre, the default) or 0 (the corner, the lecture's literal formula).
    pub pixel_at: f64,
    /// Horizontal resolution `X`.
    pub X: u32,
    /// Vertical resolution `Y`.
    pub Y: u32,
}

impl<T: Real> ImagePlane<T> {
    /// The image plane of `spec` with the frame `frame`, at precision `T`.
    ///
    /// `H` and `W` are evaluated in `f64` (`tan` is not part of the lesson) and rounded
    /// once; `e, n, u, v, d` are rounded once; `C` and `L` are computed at `T` — that is
    /// where the lecture form's cancellation starts when the eye is far from the origin.
    pub fn new(spec: &CameraSpec, frame: &Frame) -> ImagePlane<T> {
        let H64 = 2.0 * spec.distance * (spec.fov_y.to_radians() / 2.0).tan();
        let W64 = H64 * spec.aspect_used();
        let e = T::V3::from_dvec3(spec.eye);
        let (n, u, v) = (
            T::V3::from_dvec3(frame.n),
            T::V3::from_dvec3(frame.u),
            T::V3::from_dvec3(frame.v),
        );
        let d = T::from_f64(spec.distance);
        let (H, W) = (T::from_f64(H64), T::from_f64(W64));
        let C = e - n * d;
        let L = C - u * (W * T::HALF) - v * (H * T::HALF);
        ImagePlane {
            e,
            n,
            u,
            v,
            d,
            H,
            W,
            C,
            L,
            pixel_at: spec.pixel_at.offset(),
            X: spec.resolution[0],
            Y: spec.resolution[1],
        }
    }

    /// The same camera in the reference precision, from the same inputs: every field
    /// widened exactly (so an error measured against it is the error of the arithmetic
    /// done at `T`, not of rounding the frame to `T`).
    pub fn widen(&self) -> ImagePlane<T::Reference> {
        ImagePlane {
            e: widen::<T>(self.e),
            n: widen::<T>(self.n),
            u: widen::<T>(self.u),
            v: widen::<T>(self.v),
            d: self.d.to_reference(),
            H: self.H.to_reference(),
            W: self.W.to_reference(),
            C: widen::<T>(self.C),
            L: widen::<T>(self.L),
            pixel_at: self.pixel_at,
            X: self.X,
            Y: self.Y,
        }
    }
}

/// The stage entry point: the frustum diagram and `camera.json`. `ray` is a pixel's ray
/// `(i, j, s)` to draw through the image plane (from `--pixel`), computed by the `rays`
/// stage.
pub fn run(scene: &Scene, frame: &Frame, ray: Option<(u32, u32, DVec3)>) -> Vec<Artifact> {
    let spec = &scene.camera;
    let plane = ImagePlane::<f64>::new(spec, frame);
    let errors = orthonormality_errors(frame);
    let (figure, view) = frustum_diagram(scene, frame, &plane, ray);
    let [du, dv, dn, dup] = view.drawn;
    let numbers = json!({
        "stage": "camera",
        "inputs": {
            "eye": spec.eye.to_array(), "coi": spec.coi.to_array(), "up": spec.up.to_array(),
            "fov_y_degrees": spec.fov_y, "distance": spec.distance,
            "resolution": spec.resolution, "aspect": spec.aspect, "pixel_at": spec.pixel_at.name(),
        },
        "N": frame.N.to_array(), "n": frame.n.to_array(),
        "U": frame.U.to_array(), "u": frame.u.to_array(), "v": frame.v.to_array(),
        "orthonormality": {
            "abs_u_dot_v": errors[0], "abs_u_dot_n": errors[1], "abs_v_dot_n": errors[2],
            "abs_len_u_minus_1": errors[3], "abs_len_v_minus_1": errors[4], "abs_len_n_minus_1": errors[5],
        },
        "H": plane.H, "W": plane.W, "C": plane.C.to_array(), "L": plane.L.to_array(),
        "aspect": spec.aspect_used(),
        // An Open Inventor scene's camera as the file gives it: e = position,
        // COI = e + focalDistance·(orientation·(0, 0, −1)), V_up = orientation·(0, 1, 0),
        // θv = heightAngle.
        "iv_camera": scene.iv_camera,
        // How camera.frustum.png looks at the camera: its view direction, and each frame
        // arrow's drawn length as a share of its own (never under a third).
        "figure_view": {
            "azimuth_degrees": view.angles.0, "elevation_degrees": view.angles.1,
            "drawn_length": {"u": du, "v": dv, "n": dn, "V_up": dup},
        },
    });
    vec![
        Artifact::figure("camera.frustum.png", figure),
        Artifact::json("camera.json", numbers),
    ]
}

/// At most this many objects are drawn in `camera.frustum.png`, the nearest to the eye:
/// a figure of more shows nothing more, and drawing costs about 0.3 ms an object (a
/// million-sphere scene took 410 s to draw in full).
pub const MAX_DRAWN_OBJECTS: usize = 64;

/// Objects are named in the frustum figure only when it draws at most this many.
const MAX_LABELLED_OBJECTS: usize = 16;

/// The spheres and boxes a figure draws, each with its object id.
type DrawnObjects<'s> = (
    Vec<(usize, Sphere)>,
    Vec<(usize, AxisBox)>,
    Vec<(usize, &'s crate::scene::Placed)>,
);

/// The objects the frustum figure draws, with their ids: the [`MAX_DRAWN_OBJECTS`]
/// nearest to the eye (by the distance from `e` to the sphere's surface or the box's
/// centre; ties to the lower id), in id order.
fn drawn_objects(scene: &Scene) -> DrawnObjects<'_> {
    let e = scene.camera.eye;
    let n_spheres = scene.spheres.len();
    let first_placed = n_spheres + scene.boxes.len();
    let mut near: Vec<(f64, usize)> = scene
        .spheres
        .iter()
        .map(|s| ((s.center - e).length() - s.radius).max(0.0))
        .chain(
            scene
                .boxes
                .iter()
                .map(|b| ((b.min + b.max) * 0.5 - e).length()),
        )
        .chain(scene.placed.iter().map(|p| {
            let h = crate::shapes::transform::half_extents(&p.matrix, p.shape.bound());
            ((p.matrix.w_axis.truncate() - e).length() - h.length()).max(0.0)
        }))
        .enumerate()
        .map(|(id, d)| (d, id))
        .collect();
    if near.len() > MAX_DRAWN_OBJECTS {
        near.select_nth_unstable_by(MAX_DRAWN_OBJECTS - 1, |a, b| {
            a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
        });
        near.truncate(MAX_DRAWN_OBJECTS);
    }
    let mut ids: Vec<usize> = near.into_iter().map(|(_, id)| id).collect();
    ids.sort_unstable();
    let spheres = ids
        .iter()
        .filter(|&&id| id < n_spheres)
        .map(|&id| (id, scene.spheres[id]))
        .collect();
    let boxes = ids
        .iter()
        .filter(|&&id| id >= n_spheres && id < first_placed)
        .map(|&id| (id, scene.boxes[id - n_spheres]))
        .collect();
    let placed = ids
        .iter()
        .filter(|&&id| id >= first_placed)
        .map(|&id| (id, &scene.placed[id - first_placed]))
        .collect();
    (spheres, boxes, placed)
}

/// The legend's line for the objects: all of them, or the nearest and of how many.
fn objects_key(scene: &Scene, drawn: usize) -> String {
    let all = scene.object_count();
    if drawn < all {
        format!("the {drawn} nearest objects (of {all}; outlines)")
    } else {
        "scene objects (outlines)".to_string()
    }
}

/// V_up and v count as one arrow when the angle between them is under 1° (cos 1° =
/// 0.99985): the two arrows would be drawn within a pixel or two of each other.
const COINCIDENT_COS: f64 = 0.99985;

/// The view directions the camera figure may take, in order of preference: azimuth
/// round from straight behind the camera (towards its right) and elevation above level,
/// in degrees. The first, 45° round and 35° up, is the isometric view of the camera's
/// frame (u, v and n drawn at the same 82 % of their length); the second the view the
/// figure had before it chose per scene.
const VIEWS: [(f64, f64); 8] = [
    (45.0, 35.0),
    (60.0, 25.0),
    (35.0, 30.0),
    (55.0, 30.0),
    (30.0, 40.0),
    (45.0, 20.0),
    (25.0, 25.0),
    (65.0, 40.0),
];

/// A view reads well when its frame arrows are drawn at least half their length and the
/// points the detail names are this many pixels apart: room for a 15-pixel label
/// beside each.
const READABLE_APART: f64 = 24.0;

/// No frame arrow is drawn shorter than this share of its length: below a third, an
/// arrow seen nearly end-on reads as a stub.
pub const MIN_DRAWN_LENGTH: f64 = 1.0 / 3.0;

/// The diagram's screen axes (right, up) for the camera figure seen `az` round from
/// straight behind the camera and `el` up: world up (V_up) stays vertical, and the
/// camera is seen from its right side, behind and above it, so the frustum's four edges
/// spread apart and it reads as a pyramid, not as a triangle seen along one edge.
fn diagram_axes(frame: &Frame, v_up: DVec3, (az, el): (f64, f64)) -> (DVec3, DVec3) {
    let up = v_up.normalize();
    // The camera's right, level (u is always perpendicular to V_up), and its
    // backward direction, level: n without its V_up part (n ∥ V_up is rejected when
    // the frame is built, so this has length).
    let right = frame.u;
    let back = (frame.n - up * frame.n.dot(up)).normalize_or(up.cross(right));
    let (az, el) = (az.to_radians(), el.to_radians());
    let toward_viewer = (back * az.cos() + right * az.sin()) * el.cos() + up * el.sin();
    let screen_right = up.cross(toward_viewer).normalize();
    let screen_up = toward_viewer.cross(screen_right);
    (screen_right, screen_up)
}

/// The view the camera figure takes, and what it does to the frame arrows.
#[derive(Clone, Copy, Debug)]
struct ChosenView {
    /// Azimuth and elevation, degrees ([`VIEWS`]).
    angles: (f64, f64),
    /// Screen right and up.
    axes: (DVec3, DVec3),
    /// The drawn length of each frame arrow (u, v, n, V_up) as a share of its length.
    drawn: [f64; 4],
}

/// Choose the view for this camera: the first of [`VIEWS`] that reads well (every
/// frame arrow drawn at least half its length, the detail's named points — `named`,
/// with the detail fitted to `fit` in `rect` — [`READABLE_APART`] pixels apart, and
/// from the arrows' `tips`, whose labels point away from the eye); when
/// none does, of those that draw every arrow at least [`MIN_DRAWN_LENGTH`] long, the one
/// that keeps the named points furthest apart (up to 40 pixels), the arrows' shortest
/// drawn length breaking near ties.
fn choose_view(
    frame: &Frame,
    v_up: DVec3,
    fit: &[DVec3],
    (named, tips): (&[DVec3], &[DVec3]),
    rect: (f32, f32, f32, f32),
) -> ChosenView {
    let dirs = [frame.u, frame.v, frame.n, v_up.normalize()];
    let mut best: Option<(f64, ChosenView)> = None;
    for angles in VIEWS {
        let axes = diagram_axes(frame, v_up, angles);
        let drawn = dirs.map(|w| w.dot(axes.0).hypot(w.dot(axes.1)));
        let shortest = drawn.iter().copied().fold(f64::INFINITY, f64::min);
        if shortest < MIN_DRAWN_LENGTH {
            continue;
        }
        let view = View::fit(axes.0, axes.1, fit, rect);
        // Pairs closer in space than a twentieth of the detail's size (C and L of a
        // tiny image plane) are one spot in every view, and do not count.
        let extent = fit.iter().map(|p| p.length()).fold(0.0, f64::max);
        let mut apart = f64::INFINITY;
        for (k, a) in named.iter().enumerate() {
            for b in named[k + 1..].iter().chain(tips) {
                if (*a - *b).length() < 0.05 * extent {
                    continue;
                }
                let (pa, pb) = (view.project(*a), view.project(*b));
                apart = apart.min(f64::from((pa.0 - pb.0).hypot(pa.1 - pb.1)));
            }
        }
        let chosen = ChosenView {
            angles,
            axes,
            drawn,
        };
        if shortest >= 0.5 && apart >= READABLE_APART {
            return chosen;
        }
        let score = apart.min(40.0) + 10.0 * shortest;
        if best.as_ref().is_none_or(|(s, _)| score > *s + 1e-9) {
            best = Some((score, chosen));
        }
    }
    best.map(|(_, v)| v).unwrap_or_else(|| {
        // Every view draws some arrow short (never seen: u ⟂ V_up and n is kept off
        // V_up by 0.0573°); the isometric view is the least bad.
        let axes = diagram_axes(frame, v_up, VIEWS[0]);
        ChosenView {
            angles: VIEWS[0],
            axes,
            drawn: dirs.map(|w| w.dot(axes.0).hypot(w.dot(axes.1))),
        }
    })
}

/// `camera.frustum.png`: the world seen obliquely from beside and above the camera,
/// with a zoomed detail of the eye, the frame arrows and the image plane.
fn frustum_diagram(
    scene: &Scene,
    frame: &Frame,
    plane: &ImagePlane<f64>,
    ray: Option<(u32, u32, DVec3)>,
) -> (crate::draw::Figure, ChosenView) {
    const W_PX: u32 = 1400;
    const H_PX: u32 = 820;
    const PANEL: f32 = 380.0;
    let spec = &scene.camera;
    let e = spec.eye;
    let corners = [
        plane.L,
        plane.L + frame.u * plane.W,
        plane.L + frame.u * plane.W + frame.v * plane.H,
        plane.L + frame.v * plane.H,
    ];
    // How far to draw the frustum: a little beyond the COI or the farthest object, in
    // units of the image-plane distance (t = 1 on the image plane).
    let depth = |p: DVec3| (e - p).dot(frame.n);
    let (spheres, boxes, placed) = drawn_objects(scene);
    // Each placed object as its wireframe (principal ellipses, edges, rims).
    let outlines: Vec<(usize, Vec<Vec<DVec3>>)> = placed
        .iter()
        .map(|&(id, o)| (id, crate::shapes::placed::outline(o)))
        .collect();
    let mut far = depth(spec.coi);
    for (_, lines) in &outlines {
        for &q in lines.iter().flatten() {
            far = far.max(depth(q));
        }
    }
    for &(_, s) in &spheres {
        far = far.max(depth(s.center) + s.radius);
    }
    for &(_, b) in &boxes {
        for c in b.corners() {
            far = far.max(depth(c));
        }
    }
    let t_far = (far * 1.1 / spec.distance).max(1.5);
    let far_corners = corners.map(|c| e + (c - e) * t_far);

    let mut c = Canvas::new(W_PX, H_PX);
    let main_w = W_PX as f32 - PANEL;
    let box_y = H_PX as f32 - 230.0;
    let detail_rect = (20.0, box_y, main_w - 40.0, 215.0);
    let detail_fit_rect = (
        detail_rect.0 + 40.0,
        detail_rect.1 + 30.0,
        detail_rect.2 - 330.0,
        detail_rect.3 - 50.0,
    );
    // Frame arrows 0.7·d long, or 0.7 of the image plane's half size when that is
    // larger (a wide plane would dwarf them).
    let arm = 0.7 * spec.distance.max(plane.W / 2.0).max(plane.H / 2.0);
    let up_dir = spec.up.normalize();
    // V_up within 1° of v (V_up ⟂ n, the usual case) or of n (a camera looking nearly
    // along V_up) would hide under that arrow: one arrow, called out as both. (u is
    // always ⟂ V_up.)
    let callout = |w: DVec3, name: &str| -> Option<String> {
        let cos = up_dir.dot(w);
        (cos > COINCIDENT_COS).then(|| {
            let sign = if cos >= 1.0 - 1e-12 { "=" } else { "≈" };
            format!("{name} {sign} V_up here")
        })
    };
    let (v_up, n_up) = (callout(frame.v, "v"), callout(frame.n, "n"));
    let joined = v_up.is_some() || n_up.is_some();
    let mut arrows = vec![
        (frame.u, palette::U, "u".to_string()),
        (frame.v, palette::V, v_up.unwrap_or_else(|| "v".to_string())),
        (frame.n, palette::N, n_up.unwrap_or_else(|| "n".to_string())),
    ];
    if !joined {
        arrows.push((up_dir, palette::UP, "V_up".to_string()));
    }
    // The detail's points relative to e: a far eye (1e6) would otherwise floor the
    // fit's extent at its coordinates' size, far above a tiny image plane's.
    let mut detail_fit: Vec<DVec3> = vec![DVec3::ZERO];
    detail_fit.extend(corners.iter().map(|c| *c - e));
    detail_fit.extend(arrows.iter().map(|(dir, _, _)| *dir * arm * 1.2));
    // The points the detail names: e, C, L, the pixel's s; and the arrows' tips.
    let mut named: Vec<DVec3> = vec![DVec3::ZERO, plane.C - e, plane.L - e];
    if let Some((_, _, s)) = ray {
        named.push(s - e);
    }
    let tips: Vec<DVec3> = arrows.iter().map(|(dir, _, _)| *dir * arm).collect();
    let chosen = choose_view(
        frame,
        spec.up,
        &detail_fit,
        (&named, &tips),
        detail_fit_rect,
    );
    let (right, up) = chosen.axes;

    // --- Main view: the whole frustum and scene. ---
    let mut fit: Vec<DVec3> = vec![e, spec.coi];
    fit.extend(corners);
    fit.extend(far_corners);
    for &(_, s) in &spheres {
        fit.extend([right, -right, up, -up].map(|dir| s.center + dir * s.radius));
    }
    for &(_, b) in &boxes {
        fit.extend(b.corners());
    }
    for (_, lines) in &outlines {
        fit.extend(lines.iter().flatten());
    }
    let view = View::fit(
        right,
        up,
        &fit,
        (60.0, 90.0, main_w - 120.0, H_PX as f32 - 330.0),
    );
    let p = |x: DVec3| view.project(x);
    for &(_, s) in &spheres {
        c.circle(
            p(s.center),
            s.radius as f32 * view.scale(),
            palette::OBJECT,
            1.5,
            None,
        );
    }
    for &(_, b) in &boxes {
        let pts = b.corners().map(p);
        for (a, bb) in BOX_EDGES {
            c.line(pts[a], pts[bb], palette::OBJECT, 1.2);
        }
    }
    for (_, lines) in &outlines {
        for line in lines {
            let pts: Vec<Pt> = line.iter().map(|&q| p(q)).collect();
            c.polyline(&pts, false, palette::OBJECT, 1.2, None);
        }
    }
    let pe = p(e);
    for far_c in &far_corners {
        c.line(pe, p(*far_c), palette::GREY, 1.2);
    }
    let far_pts: Vec<Pt> = far_corners.iter().map(|x| p(*x)).collect();
    c.polyline(&far_pts, true, palette::GREY, 1.0, Some(6.0));
    let plane_pts: Vec<Pt> = corners.iter().map(|x| p(*x)).collect();
    c.fill_polygon(&plane_pts, [120, 170, 240], 110);
    c.polyline(&plane_pts, true, palette::N, 1.4, None);
    // The main view's labels stay in it (off the numbers panel and the detail).
    c.label_region(Some((0.0, 0.0, main_w, box_y)));
    if let Some((i, j, s)) = ray {
        c.line(pe, p(e + (s - e) * t_far), palette::RAY, 2.2);
        let end = p(e + (s - e) * t_far);
        let (dx, dy) = (end.0 - pe.0, end.1 - pe.1);
        c.label(
            end,
            (dx, dy),
            6.0,
            14.0,
            palette::RAY,
            &format!("ray of pixel ({i},{j})"),
        );
    }
    let pcoi = p(spec.coi);
    // N = e − COI points from the COI to the eye: an arrow, head at e.
    c.arrow(pcoi, pe, palette::INK, 1.2);
    let mid = ((pe.0 + pcoi.0) / 2.0, (pe.1 + pcoi.1) / 2.0);
    c.disc(pcoi, 4.0, palette::POINT, 255);
    c.disc(pe, 4.5, palette::POINT, 255);
    // The lecture's quantities are named first, so they get the best places.
    c.label(pe, (-1.0, -1.0), 7.0, 15.0, palette::INK, "e (eye)");
    c.label(pcoi, (1.0, -1.0), 7.0, 15.0, palette::INK, "COI");
    // Beside the arrow, on the side away from the frustum's middle.
    let normal = (pcoi.1 - pe.1, pe.0 - pcoi.0);
    c.label(mid, normal, 6.0, 14.0, palette::INK, "N = e − COI");
    let far_mid = p((far_corners[2] + far_corners[3]) * 0.5);
    c.label(
        far_mid,
        (0.0, -1.0),
        6.0,
        13.0,
        palette::GREY,
        "frustum (edges through the image-plane corners)",
    );

    // World axes as an orientation gizmo.
    let origin: Pt = (main_w - 80.0, 130.0);
    for (axis, color, label) in [
        (DVec3::X, palette::U, "x"),
        (DVec3::Y, palette::V, "y"),
        (DVec3::Z, palette::N, "z"),
    ] {
        let d = view.project_vector(axis);
        let len = 40.0 / view.scale();
        let tip = (origin.0 + d.0 * len, origin.1 + d.1 * len);
        c.arrow(origin, tip, color, 1.6);
        c.label(tip, d, 3.0, 13.0, color, label);
    }
    c.text(
        origin.0,
        origin.1 + 58.0,
        12.0,
        palette::GREY,
        Align::Center,
        "world axes",
    );

    // --- Detail: the eye, the frame and the image plane, zoomed in. ---
    c.fill_rect(
        detail_rect.0,
        detail_rect.1,
        detail_rect.2,
        detail_rect.3,
        [248, 249, 252],
        255,
    );
    c.stroke_rect(
        detail_rect.0,
        detail_rect.1,
        detail_rect.2,
        detail_rect.3,
        palette::LIGHT,
        1.0,
    );
    let detail = View::fit(right, up, &detail_fit, detail_fit_rect);
    let q = |x: DVec3| detail.project(x - e);
    c.label_region(Some(detail_rect));
    let qe = q(e);
    for corner in &corners {
        c.line(qe, q(e + (*corner - e) * 1.15), palette::GREY, 1.0);
    }
    let plane_q: Vec<Pt> = corners.iter().map(|x| q(*x)).collect();
    c.fill_polygon(&plane_q, [120, 170, 240], 110);
    c.polyline(&plane_q, true, palette::N, 1.6, None);
    let (qc, ql) = (q(plane.C), q(plane.L));
    c.dashed(qe, qc, palette::INK, 1.0);
    c.disc(qc, 3.5, palette::POINT, 255);
    c.disc(ql, 3.5, palette::POINT, 255);
    c.disc(qe, 4.5, palette::POINT, 255);
    c.label(qe, (-1.0, 1.0), 7.0, 15.0, palette::INK, "e");
    // The plane named at its upper right corner, outside it.
    c.label(
        q(corners[2]),
        (1.0, -1.0),
        5.0,
        13.0,
        palette::N,
        "image plane (W × H)",
    );
    c.label(qc, (1.0, -1.0), 6.0, 15.0, palette::INK, "C");
    c.label(ql, (-1.0, 1.0), 6.0, 15.0, palette::INK, "L");
    if let Some((i, j, s)) = ray {
        c.line(qe, q(e + (s - e) * 1.15), palette::RAY, 2.0);
        let qs = q(s);
        c.disc(qs, 3.5, palette::RAY, 255);
        c.label(
            qs,
            (1.0, 1.0),
            6.0,
            14.0,
            palette::RAY,
            &format!("s({i},{j})"),
        );
    }
    for (dir, color, label) in arrows {
        let tip = detail.project(dir * arm);
        c.arrow(qe, tip, color, 2.4);
        c.label(tip, (tip.0 - qe.0, tip.1 - qe.1), 4.0, 16.0, color, &label);
    }
    let note_x = detail_rect.0 + detail_rect.2 - 280.0;
    c.paragraph(
        note_x,
        detail_rect.1 + 14.0,
        13.0,
        palette::INK,
        &[
            "detail: the eye and the image plane".to_string(),
            format!("(zoomed; arrows are {} long)", fmt_num(arm)),
            "the image plane is W × H, at distance d".to_string(),
            "along −n; C is its centre, L its".to_string(),
            "lower-left corner".to_string(),
        ],
    );

    // Title and the numbers panel.
    c.title_within(
        "camera: the frame (u, v, n) and the view frustum",
        &format!(
            "scene: {}  ·  orthographic view {}° round from behind the camera, {}° up",
            scene.source.name, chosen.angles.0, chosen.angles.1
        ),
        main_w - 36.0,
    );
    let x0 = main_w + 14.0;
    c.fill_rect(main_w, 0.0, PANEL, H_PX as f32, [244, 245, 249], 255);
    let lines = vec![
        format!("e = {}", fmt_vec(e)),
        format!("COI = {}", fmt_vec(spec.coi)),
        format!("V_up = {}", fmt_vec(spec.up)),
        String::new(),
        "N = e − COI".to_string(),
        format!("   = {}", fmt_vec(frame.N)),
        "n = N / |N|".to_string(),
        format!("   = {}", fmt_vec(frame.n)),
        "U = V_up × n".to_string(),
        format!("   = {}", fmt_vec(frame.U)),
        "u = U / |U|".to_string(),
        format!("   = {}", fmt_vec(frame.u)),
        "v = n × u".to_string(),
        format!("   = {}", fmt_vec(frame.v)),
        String::new(),
        format!(
            "θv = {}°   d = {}",
            fmt_num(spec.fov_y),
            fmt_num(spec.distance)
        ),
        format!("H = 2·d·tan(θv/2) = {}", fmt_num(plane.H)),
        format!(
            "W = H·aspect = {}   (aspect {})",
            fmt_num(plane.W),
            fmt_num(spec.aspect_used())
        ),
        "C = e − d·n".to_string(),
        format!("   = {}", fmt_vec(plane.C)),
        "L = C − u·W/2 − v·H/2".to_string(),
        format!("   = {}", fmt_vec(plane.L)),
        format!(
            "X × Y = {} × {} pixels",
            spec.resolution[0], spec.resolution[1]
        ),
    ];
    let mut lines = lines;
    if let Some(iv) = &scene.iv_camera {
        let [ax, ay, az, angle] = iv.orientation;
        lines.push(String::new());
        lines.push(if iv.default {
            "from the lab's default camera (the file has none):".to_string()
        } else {
            "from the file's PerspectiveCamera:".to_string()
        });
        lines.push(format!(
            "  position {}",
            fmt_vec(DVec3::from_array(iv.position))
        ));
        lines.push(format!(
            "  orientation ({}, {}, {}) {} rad",
            fmt_num(ax),
            fmt_num(ay),
            fmt_num(az),
            fmt_num(angle)
        ));
        lines.push(format!(
            "  focalDistance {}   heightAngle {} rad",
            fmt_num(iv.focal_distance),
            fmt_num(iv.height_angle)
        ));
        lines.push("  e = position, COI = e + focalDistance·view".to_string());
    }
    let y = c.paragraph(x0, 24.0, 14.0, palette::INK, &lines);
    let mut key = vec![
        (palette::U, "u: image right".to_string()),
        (palette::V, "v: image up".to_string()),
        (palette::N, "n: toward the eye (the view is −n)".to_string()),
        (palette::UP, "V_up: the view-up given".to_string()),
        (
            palette::OBJECT,
            objects_key(scene, spheres.len() + boxes.len() + placed.len()),
        ),
    ];
    // The ray's entry only when a ray is drawn.
    if let Some((i, j, _)) = ray {
        key.push((palette::RAY, format!("the ray of pixel ({i}, {j})")));
    }
    draw::legend(&mut c, x0, y + 12.0, 13.0, &key);
    // Object names last, only while they can be read: a crowd of labels is a smudge.
    c.label_region(Some((0.0, 0.0, main_w, box_y)));
    if spheres.len() + boxes.len() + placed.len() <= MAX_LABELLED_OBJECTS {
        for &(k, s) in &spheres {
            c.label(
                p(s.center),
                (0.0, 0.0),
                0.0,
                13.0,
                palette::OBJECT,
                &format!("sphere {k}"),
            );
        }
        for &(k, b) in &boxes {
            let mid = p((b.min + b.max) * 0.5);
            c.label(
                mid,
                (0.0, 0.0),
                0.0,
                13.0,
                palette::OBJECT,
                &format!("box {k}"),
            );
        }
        for &(k, o) in &placed {
            c.label(
                p(o.matrix.w_axis.truncate()),
                (0.0, 0.0),
                0.0,
                13.0,
                palette::OBJECT,
                &format!("{} {k}", o.shape.name()),
            );
        }
    }
    (c.into_figure(), chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frustum_figure_draws_the_nearest_objects_only() {
        // 300 spheres in a row away from the eye at z = 5, then 10 boxes far behind.
        let mut text = String::new();
        for k in 0..300 {
            text += &format!(
                "[[sphere]]\ncenter = [0, 0, {}]\nradius = 0.1\n",
                -(k as f64)
            );
        }
        for k in 0..10 {
            let z = -1000.0 - k as f64;
            text += &format!("[[box]]\nmin = [0, 0, {z}]\nmax = [1, 1, {}]\n", z + 0.5);
        }
        let scene = Scene::parse("many", &text).unwrap();
        let (spheres, boxes, _) = drawn_objects(&scene);
        let ids: Vec<usize> = spheres.iter().map(|&(k, _)| k).collect();
        assert_eq!(ids, (0..MAX_DRAWN_OBJECTS).collect::<Vec<_>>());
        assert!(boxes.is_empty());
        assert_eq!(
            objects_key(&scene, spheres.len()),
            "the 64 nearest objects (of 310; outlines)"
        );
        // A small scene is drawn whole, boxes keeping their ids after the spheres.
        let scene = Scene::load(None).unwrap();
        let (spheres, boxes, _) = drawn_objects(&scene);
        assert_eq!(spheres.len() + boxes.len(), scene.object_count());
        assert_eq!(boxes[0].0, scene.spheres.len());
        // Placed objects are drawn too (as wireframes), with their ids after the boxes.
        let scene = Scene::parse(
            "placed",
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n[[cylinder]]\ncenter = [3, 0, 0]\n\
             [[cone]]\ncenter = [-3, 0, 0]\n",
        )
        .unwrap();
        let (spheres, boxes, placed) = drawn_objects(&scene);
        assert_eq!((spheres.len(), boxes.len(), placed.len()), (1, 0, 2));
        assert_eq!(placed.iter().map(|&(k, _)| k).collect::<Vec<_>>(), [1, 2]);
        let rims = crate::shapes::placed::outline(placed[0].1);
        assert_eq!(rims.len(), 6, "two rims and four lines");
        assert!(
            rims[0]
                .iter()
                .all(|q| ((q.x - 3.0).hypot(q.z) - 1.0).abs() < 1e-12)
        );
    }

    #[test]
    fn hand_computed_frame() {
        // e = (0, 0, 5), COI = 0, V_up = y: the textbook camera looking down −z.
        let f = camera_frame(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y).unwrap();
        assert_eq!(f.N, DVec3::new(0.0, 0.0, 5.0));
        assert_eq!(f.n, DVec3::Z);
        assert_eq!(f.U, DVec3::X);
        assert_eq!(f.u, DVec3::X);
        assert_eq!(f.v, DVec3::Y);
    }

    #[test]
    fn hand_computed_oblique_frame() {
        // e = (3, 0, 4), COI = 0: N = (3, 0, 4), |N| = 5, n = (0.6, 0, 0.8).
        // U = y × n = (0.8, 0, −0.6) (already unit), v = n × u = (0, 1, 0).
        let f = camera_frame(
            DVec3::new(3.0, 0.0, 4.0),
            DVec3::ZERO,
            DVec3::new(0.0, 2.0, 0.0),
        )
        .unwrap();
        assert!((f.n - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15);
        assert!((f.U - DVec3::new(1.6, 0.0, -1.2)).length() < 1e-15);
        assert!((f.u - DVec3::new(0.8, 0.0, -0.6)).length() < 1e-15);
        assert!((f.v - DVec3::Y).length() < 1e-15);
    }

    #[test]
    fn degenerate_cameras_are_rejected() {
        let e = DVec3::new(0.0, 0.0, 5.0);
        assert_eq!(camera_frame(e, e, DVec3::Y), Err(FrameError::EyeOnCoi));
        assert!(matches!(
            camera_frame(e, e + DVec3::splat(1e-14), DVec3::Y),
            Err(FrameError::EyeTooCloseToCoi { .. })
        ));
        assert!(matches!(
            camera_frame(e, DVec3::ZERO, DVec3::ZERO),
            Err(FrameError::UpZero { .. })
        ));
        assert!(
            matches!(camera_frame(e, DVec3::ZERO, DVec3::Z), Err(FrameError::UpParallel { sin, .. }) if sin == 0.0)
        );
        // 0.01° off the view direction: inside the threshold of 0.0573°.
        let tilt = 0.01f64.to_radians();
        let up = DVec3::new(tilt.sin(), 0.0, tilt.cos());
        assert!(matches!(
            camera_frame(e, DVec3::ZERO, up),
            Err(FrameError::UpParallel { .. })
        ));
        // 0.1° off: accepted, and still orthonormal to 1e-12.
        let tilt = 0.1f64.to_radians();
        let up = DVec3::new(tilt.sin(), 0.0, tilt.cos());
        let f = camera_frame(e, DVec3::ZERO, up).unwrap();
        assert!(orthonormality_errors(&f).iter().all(|&x| x < 1e-12));
    }

    #[test]
    fn parallel_up_message_names_the_threshold() {
        let m = camera_frame(DVec3::new(0.0, 5.0, 0.0), DVec3::ZERO, DVec3::Y)
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("camera.up is parallel to the view direction"),
            "{m}"
        );
        assert!(m.contains("0.0573°"), "{m}");
    }

    #[test]
    fn image_plane_corners() {
        let spec = CameraSpec {
            eye: DVec3::new(0.0, 0.0, 5.0),
            coi: DVec3::ZERO,
            up: DVec3::Y,
            fov_y: 90.0,
            distance: 2.0,
            resolution: [200, 100],
            aspect: None,
            pixel_at: crate::scene::PixelAt::Center,
        };
        let f = camera_frame(spec.eye, spec.coi, spec.up).unwrap();
        let p = ImagePlane::<f64>::new(&spec, &f);
        // H = 2·2·tan 45° = 4, W = 8, C = (0, 0, 3), L = (−4, −2, 3).
        assert!((p.H - 4.0).abs() < 1e-14);
        assert!((p.W - 8.0).abs() < 1e-14);
        assert_eq!(p.C, DVec3::new(0.0, 0.0, 3.0));
        assert!((p.L - DVec3::new(-4.0, -2.0, 3.0)).length() < 1e-14);
    }
}
