//! Stage `slab3d`: the slab method for axis-aligned boxes in 3D — the lecture's
//! `tnear`/`tfar` loop beside a robust form that the renderer uses.
//!
//! Lecture step 5. For each axis the ray is inside the slab `[x1, x2]` for
//! `t ∈ [t1, t2]`; `tnear` is the largest entry, `tfar` the smallest exit:
//!
//! ```text
//! tnear = −∞, tfar = +∞
//! for each axis:
//!     if Dx = 0:  if ex < x1 or ex > x2: miss          (parallel, outside the slab)
//!     else:       t1 = (x1 − ex)/Dx,  t2 = (x2 − ex)/Dx,  swap if t1 > t2
//!                 tnear = max(tnear, t1),  tfar = min(tfar, t2)
//! tnear > tfar: miss        tfar < 0: miss (the box is behind)
//! hit at tnear — or at tfar when tnear < 0: the origin is inside and the ray meets the
//! box where it leaves it (the exit is the only surface in front of the eye)
//! ```
//!
//! The lecture form is [`super::slab2d::slabs_lecture`] with three axes. The robust form
//! [`box_robust`] differs in three ways, each for a failure of the lecture form:
//!
//! 1. **Inverse direction with IEEE infinities.** `1/D` is `±∞` for `D = ±0`, so the
//!    `D = 0` branch disappears: `(x1 − ex)·(+∞)` is `−∞` or `+∞` by the side of the
//!    plane the origin is on — except exactly *on* the plane, where it is `0·∞ = NaN`.
//! 2. **No NaN leaks.** The near and far planes of a slab are chosen by the sign of `1/D`
//!    (so −0 counts as negative and +0 as positive), and a NaN entry becomes `−∞`, a NaN
//!    exit `+∞`: an origin on a slab plane counts as inside the slab, the same on both
//!    planes. (`glam`'s `min`/`max` are not used: what they return for NaN differs between
//!    its scalar and SIMD back-ends.)
//! 3. **`tfar` enlarged by `1 + 2γ₃`.** Each `t = (x − ex)·(1/Dx)` carries three
//!    roundings, a relative error of at most `γ₃`. A ray through an edge or corner has
//!    `tnear = tfar` in exact arithmetic; rounded, `tnear` may exceed `tfar` by up to
//!    `2γ₃` relative, and the lecture test reports a miss. Comparing `tnear` with
//!    `tfar·(1 + 2γ₃)` accepts every exact hit (pbrt-v4, `Bounds3::IntersectP`).

#![allow(non_snake_case)] // D, X, Y are the lecture's symbols.

use serde::Serialize;
use serde_json::json;

use super::camera::{Frame, ImagePlane};
use super::rays::direction_camera;
use super::slab2d::{interval_json, number_json, verdict_label};
use crate::draw::{self, Align, Canvas, Rgb, fmt_num, fmt_t, palette};
use crate::measure::{FormReport, Judged, Tally, judge_pixels};
use crate::output::{Artifact, ChannelOf, ExrOf};
use crate::precision::{Real, Vector3, widen};
use crate::scene::Scene;
use crate::stages::render::RenderScene;
use crate::stages::render::bvh::Bvh;

// The slab math lives with the other shapes (`crate::shapes::slab`); this stage keeps its
// run, its measurements and its figures.
pub use crate::shapes::slab::*;

/// The band of one box: the ray passes so close to an edge or a corner that the run's
/// precision `T` cannot call hit or miss. The verdict `tnear ≤ tfar` is the set of
/// comparisons `t1 of slab a ≤ t2 of slab b`; a slab's own pair never decides it (its
/// entry is at most its exit, in any rounding), so the band is where the closest pair of
/// *different* slabs in the reference, `t2_b − t1_a`, is within `4γ₃` of `T` (relative)
/// of zero: each of `t1`, `t2` carries at most `γ₃` relative error in `T` (a subtraction
/// and a multiplication by the rounded `1/D`), the robust form widens `tfar` by `2γ₃`,
/// and twice that covers both. A ray through the face of a flat box — its one slab's
/// `t1 = t2` — is thus judged, not excused.
pub fn in_band<T: Real>(reference: &Slabs<T::Reference, 3>) -> bool {
    let tie = 4.0 * T::gamma_n(3).to_f64();
    let iv = reference.intervals.map(|i| (i.t1.to_f64(), i.t2.to_f64()));
    let mut closest: Option<(f64, f64)> = None; // (t2_b − t1_a, scale)
    for (a, &(t1, _)) in iv.iter().enumerate() {
        for (b, &(_, t2)) in iv.iter().enumerate() {
            if a != b && t1.is_finite() && t2.is_finite() {
                let gap = t2 - t1;
                if closest.is_none_or(|(g, _)| gap < g) {
                    closest = Some((gap, t1.abs().max(t2.abs())));
                }
            }
        }
    }
    closest.is_some_and(|(gap, scale)| gap.abs() <= tie * scale)
}

/// The distance of the point `p` (computed at the run's precision) from the surface of
/// `b` (in the reference precision), in units of its half-diagonal: positive outside the
/// box, the distance to the nearest face inside.
pub fn surface_distance<T: Real>(p: T::V3, b: &BoxAt<T::Reference>) -> f64 {
    let p = widen::<T>(p).to_dvec3();
    let (lo, hi) = (b.min.map(|x| x.to_f64()), b.max.map(|x| x.to_f64()));
    let out = (0..3)
        .map(|a| (lo[a] - p[a]).max(p[a] - hi[a]))
        .fold(f64::NEG_INFINITY, f64::max);
    let half_diagonal = 0.5 * (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    out.abs() / half_diagonal.max(f64::MIN_POSITIVE)
}

/// One ray measured against a list of boxes: both forms' nearest hit, judged against the
/// reference — the robust form one precision higher, from the same rounded inputs — as
/// this stage and `tracer report` measure it.
///
/// Disagreements inside the band of some box ([`in_band`]: the ray within the run
/// precision's rounding of an edge or corner) are counted apart from false hits and false
/// misses, and the misses among them apart again: that is where the lecture form loses
/// edge rays and where the robust form's enlarged `tfar` keeps them.
pub fn measure_ray<T: Real>(
    boxes: &[BoxAt<T>],
    boxes_ref: &[BoxAt<T::Reference>],
    e: T::V3,
    D: T::V3,
) -> ([Judged; 2], bool) {
    measure_ray_among(boxes, boxes_ref, e, D, 0..boxes.len())
}

/// [`measure_ray`] over the boxes `ids` only (ascending): the same results as over every
/// box when the others cannot matter to the line (the render BVH's
/// [`crate::stages::render::bvh::Bvh::along_line`], whose margins
/// [`crate::stages::render::measure_error`] derives for the robust form, the band and the
/// reference; the lecture form's hits lie within them too, each `t` carrying two
/// roundings).
pub fn measure_ray_among<T: Real>(
    boxes: &[BoxAt<T>],
    boxes_ref: &[BoxAt<T::Reference>],
    e: T::V3,
    D: T::V3,
    ids: impl Iterator<Item = usize> + Clone,
) -> ([Judged; 2], bool) {
    type R<T> = <T as Real>::Reference;
    let (e_ref, D_ref) = (widen::<T>(e), widen::<T>(D));
    let ray_ref = SlabRay::<R<T>>::new(e_ref, D_ref);
    let mut reference: Option<(f64, usize)> = None;
    let mut band = false;
    for k in ids.clone() {
        let b = &boxes_ref[k];
        let s = box_robust(&ray_ref, b.min, b.max);
        band |= in_band::<T>(&s);
        if let Some(t) = s.t
            && reference.is_none_or(|(best, _)| t.to_f64() < best)
        {
            reference = Some((t.to_f64(), k));
        }
    }
    let judged = BoxForm::ALL.map(|form| {
        let mut best: Option<(T, usize)> = None;
        for k in ids.clone() {
            let b = &boxes[k];
            if let Some(t) = form.test(e, D, b).t
                && best.is_none_or(|(bt, _)| t < bt)
            {
                best = Some((t, k));
            }
        }
        let surface = best.map(|(t, k)| surface_distance::<T>(e + D * t, &boxes_ref[k]));
        Judged::of::<T>(
            best.map(|(t, _)| t.to_f64()),
            reference.map(|(t, _)| t),
            band,
            surface,
        )
    });
    (judged, band)
}

/// The class of a pixel in `slab3d.faces.png` and the `face` channel: `0..6` a face,
/// 6 = eye inside (exit face shown in the channel `face`, class here), 7 = miss.
const INSIDE: usize = 6;
const MISS: usize = 7;

/// Legend colours, in `face` order, then inside and miss.
const FACE_COLORS: [Rgb; 8] = [
    [230, 120, 110],
    [170, 30, 30],
    [130, 210, 130],
    [30, 120, 50],
    [120, 160, 240],
    [30, 60, 170],
    [240, 200, 40],
    [40, 40, 48],
];

/// Per-pixel results, as the stage's files need them (32 bytes: each value the `f32` its
/// `f64` rounds to; both forms' judgements go straight into their tallies).
#[derive(Clone, Copy, Debug)]
struct PixelBoxes {
    z: f32,
    t: f32,
    tnear: f32,
    tfar: f32,
    face: f32,
    id: i32,
    class: u8,
    lecture_hit: bool,
    robust_hit: bool,
    in_band: bool,
}

impl Default for PixelBoxes {
    fn default() -> PixelBoxes {
        PixelBoxes {
            z: f32::INFINITY,
            t: f32::INFINITY,
            tnear: f32::INFINITY,
            tfar: f32::NEG_INFINITY,
            face: -1.0,
            id: -1,
            class: MISS as u8,
            lecture_hit: false,
            robust_hit: false,
            in_band: false,
        }
    }
}

/// What the stage measured.
#[derive(Clone, Debug, Serialize)]
pub struct Slab3dReport {
    /// The run's precision.
    pub precision: &'static str,
    /// Number of boxes.
    pub boxes: usize,
    /// Hit pixels per entry face −X, +X, −Y, +Y, −Z, +Z (robust form).
    pub face_counts: [u64; 6],
    /// Pixels whose eye is inside the nearest box hit.
    pub inside: u64,
    /// Pixels that hit no box.
    pub misses: u64,
    /// Pixels where the lecture form and the robust form disagree on hit or miss.
    pub lecture_vs_robust_disagreements: u64,
    /// Of those, pixels the lecture form misses and the robust form hits.
    pub lecture_misses_robust_hits: u64,
    /// The reference precision.
    pub reference: &'static str,
    /// Pixels in the band of some box (a ray the run's precision cannot decide).
    pub band_pixels: u64,
    /// The lecture form against the reference.
    pub lecture: FormReport,
    /// The robust form against the reference.
    pub robust: FormReport,
}

/// Evaluate the stage over every pixel.
fn measure<T: Real>(
    scene: &Scene,
    frame: &Frame,
    row_done: &(dyn Fn() + Sync),
    search: BoxSearch,
) -> (Slab3dReport, Vec<PixelBoxes>) {
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let boxes: Vec<BoxAt<T>> = scene.boxes.iter().map(BoxAt::new).collect();
    let boxes_ref: Vec<BoxAt<T::Reference>> = boxes.iter().map(BoxAt::widen).collect();
    let first_id = scene.spheres.len() as i32;
    // The render's BVH over the boxes alone, for the boxes each pixel's line can matter to.
    let bvh = (search == BoxSearch::Bvh && !boxes.is_empty()).then(|| {
        let mut only_boxes = RenderScene::<T>::new(scene);
        only_boxes.spheres.clear();
        Bvh::build(&only_boxes, plane.e)
    });
    let (pixels, tallies) = judge_pixels(
        plane.X,
        plane.Y,
        row_done,
        |i, j, tally: &mut [Tally; 2]| {
            measure_pixel(
                &plane,
                &boxes,
                &boxes_ref,
                bvh.as_ref(),
                first_id,
                i,
                j,
                tally,
            )
        },
    );
    let mut face_counts = [0u64; 6];
    let (mut inside, mut misses, mut disagree, mut lecture_only_misses) = (0, 0, 0, 0);
    for p in &pixels {
        match p.class as usize {
            MISS => misses += 1,
            INSIDE => inside += 1,
            f => face_counts[f] += 1,
        }
        if p.lecture_hit != p.robust_hit {
            disagree += 1;
            lecture_only_misses += u64::from(p.robust_hit);
        }
    }
    let form_report = |k: usize| tallies[k].report();
    let report = Slab3dReport {
        precision: T::NAME,
        boxes: boxes.len(),
        face_counts,
        inside,
        misses,
        lecture_vs_robust_disagreements: disagree,
        lecture_misses_robust_hits: lecture_only_misses,
        reference: <T::Reference as Real>::NAME,
        band_pixels: pixels.iter().filter(|p| p.in_band).count() as u64,
        lecture: form_report(0),
        robust: form_report(1),
    };
    (report, pixels)
}

/// How the stage finds the boxes that matter to a pixel: all its files are the same bytes
/// either way (`tests/slab.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxSearch {
    /// The boxes whose bound, grown by the render BVH's margin, meets the pixel's line
    /// ([`measure_ray_among`]); every box for a line parallel to a slab, whose band the
    /// margin does not cover.
    Bvh,
    /// Test every box for every pixel (the lecture's loop; pixels × boxes).
    EveryBox,
}

/// One pixel of the stage: the nearest box by the robust form, whether the lecture form
/// hits any, and both forms judged against the reference into `tally`.
#[allow(clippy::too_many_arguments)]
fn measure_pixel<T: Real>(
    plane: &ImagePlane<T>,
    boxes: &[BoxAt<T>],
    boxes_ref: &[BoxAt<T::Reference>],
    bvh: Option<&Bvh>,
    first_id: i32,
    i: u32,
    j: u32,
    tally: &mut [Tally; 2],
) -> PixelBoxes {
    let e = plane.e;
    let D = direction_camera(plane, i, j);
    // As the band sees it: a slab the reference's `1/D` is infinite on.
    let parallel = SlabRay::<T::Reference>::new(widen::<T>(e), widen::<T>(D))
        .inv
        .iter()
        .any(|x| !x.to_f64().is_finite());
    let ids: Vec<usize> = match bvh {
        Some(bvh) if !parallel => {
            let (mut ids, mut stack) = (Vec::new(), Vec::new());
            let (e64, D64) = (
                e.to_array().map(Real::to_f64),
                D.to_array().map(Real::to_f64),
            );
            bvh.along_line(e64, D64, &mut ids, &mut stack);
            ids.into_iter().map(|id| id as usize).collect()
        }
        _ => (0..boxes.len()).collect(),
    };
    let (judged, in_band) = measure_ray_among(boxes, boxes_ref, e, D, ids.iter().copied());
    for (t, judged) in tally.iter_mut().zip(&judged) {
        t.add(judged);
    }
    let ray = SlabRay::new(e, D);
    let mut best: Option<(usize, T, Slabs<T, 3>)> = None;
    let mut lecture_hit = false;
    // On a miss the intervals shown are the first box's.
    let first = boxes.first().map(|b| box_robust(&ray, b.min, b.max));
    for &k in &ids {
        let b = &boxes[k];
        let s = box_robust(&ray, b.min, b.max);
        lecture_hit |= box_lecture(e, D, b.min, b.max).verdict.is_hit();
        if let Some(t) = s.t
            && best.is_none_or(|(_, bt, _)| t < bt)
        {
            best = Some((k, t, s));
        }
    }
    let shown = best.map(|(_, _, s)| s).or(first);
    let (tnear, tfar) = shown.map_or((f64::INFINITY, f64::NEG_INFINITY), |s| {
        (s.tnear.to_f64(), s.tfar.to_f64())
    });
    let (tnear, tfar) = (tnear as f32, tfar as f32);
    match best {
        Some((k, t, s)) => {
            let face = hit_face(&s, D.to_array()).unwrap_or(0);
            let class = if s.verdict == SlabVerdict::Inside {
                INSIDE
            } else {
                face
            };
            PixelBoxes {
                z: (t.to_f64() * D.length().to_f64()) as f32,
                t: t.to_f64() as f32,
                tnear,
                tfar,
                face: face as f32,
                id: first_id + k as i32,
                class: class as u8,
                lecture_hit,
                robust_hit: true,
                in_band,
            }
        }
        None => PixelBoxes {
            tnear,
            tfar,
            lecture_hit,
            in_band,
            ..PixelBoxes::default()
        },
    }
}

/// The report alone, for tests.
pub fn report<T: Real>(scene: &Scene, frame: &Frame) -> Slab3dReport {
    measure::<T>(scene, frame, &|| (), BoxSearch::Bvh).0
}

/// The stage entry point: `slab3d.faces.png`, `slab3d.depth.exr`,
/// `slab3d.intervals.png` (for `pixel`, else the centre pixel), `slab3d.json`.
pub fn run<T: Real>(
    scene: &Scene,
    frame: &Frame,
    pixel: Option<(u32, u32)>,
    row_done: &(dyn Fn() + Sync),
) -> Vec<Artifact> {
    run_with::<T>(scene, frame, pixel, row_done, BoxSearch::Bvh)
}

/// [`run`], finding the boxes that matter by `search`.
pub fn run_with<T: Real>(
    scene: &Scene,
    frame: &Frame,
    pixel: Option<(u32, u32)>,
    row_done: &(dyn Fn() + Sync),
    search: BoxSearch,
) -> Vec<Artifact> {
    let (report, pixels) = measure::<T>(scene, frame, row_done, search);
    let [X, Y] = scene.camera.resolution;
    // Computed from the pixels as the file is written.
    let depth: Vec<ChannelOf<PixelBoxes>> = vec![
        ("Z", Box::new(|p| p.z)),
        ("t", Box::new(|p| p.t)),
        ("tnear", Box::new(|p| p.tnear)),
        ("tfar", Box::new(|p| p.tfar)),
        ("face", Box::new(|p| p.face)),
        ("id", Box::new(|p| p.id as f32)),
    ];
    let (pi, pj) = pixel.unwrap_or((X / 2, Y / 2));
    let numbers = json!({ "stage": "slab3d", "report": report, "intervals_pixel": [pi, pj] });
    let faces = faces_image(X, Y, &pixels, &report);
    let (w, h) = (X as usize, Y as usize);
    vec![
        Artifact::figure("slab3d.faces.png", faces),
        Artifact::exr_of(
            "slab3d.depth.exr",
            ExrOf::new(w, h, std::sync::Arc::new(pixels), depth),
        ),
        Artifact::figure(
            "slab3d.intervals.png",
            intervals_image::<T>(scene, frame, pi, pj),
        ),
        Artifact::json("slab3d.json", numbers),
    ]
}

/// `slab3d.faces.png`: which face set `tnear`.
fn faces_image(
    X: u32,
    Y: u32,
    pixels: &[PixelBoxes],
    report: &Slab3dReport,
) -> crate::draw::Figure {
    let rgb: Vec<u8> = pixels
        .iter()
        .flat_map(|p| FACE_COLORS[p.class as usize])
        .collect();
    let img = image::RgbImage::from_raw(X, Y, rgb).expect("one RGB triple per pixel");
    draw::framed_image(
        &img,
        "slab3d: which slab gave tnear (the face the ray enters)",
        300,
        |c, x, y| {
            let mut entries: Vec<(Rgb, String)> = (0..6)
                .map(|f| {
                    (
                        FACE_COLORS[f],
                        format!("{} face: {}", FACE_NAMES[f], report.face_counts[f]),
                    )
                })
                .collect();
            entries.push((
                FACE_COLORS[INSIDE],
                format!("eye inside (exit at tfar): {}", report.inside),
            ));
            entries.push((FACE_COLORS[MISS], format!("miss: {}", report.misses)));
            let used = draw::legend(c, x, y, 13.0, &entries);
            c.paragraph(
                x,
                y + used + 10.0,
                12.0,
                palette::GREY,
                &[
                    "−X: entered through x = x1, +X: x = x2 …".to_string(),
                    format!(
                        "lecture vs robust disagree: {} px",
                        report.lecture_vs_robust_disagreements
                    ),
                    format!(
                        "{}, precision {}",
                        crate::output::count(report.boxes, "box", "boxes"),
                        report.precision
                    ),
                ],
            );
        },
    )
}

/// `slab3d.intervals.png`: each box's three slab intervals for one pixel on a common
/// `t` axis, with `tnear`, `tfar` and the verdict.
fn intervals_image<T: Real>(scene: &Scene, frame: &Frame, i: u32, j: u32) -> crate::draw::Figure {
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let (e, D) = (plane.e, direction_camera(&plane, i, j));
    let ray = SlabRay::new(e, D);
    let shown: Vec<(usize, Slabs<f64, 3>)> = scene
        .boxes
        .iter()
        .enumerate()
        .take(6)
        .map(|(k, b)| {
            let b = BoxAt::<T>::new(b);
            let s = box_robust(&ray, b.min, b.max);
            (k, to_f64(&s))
        })
        .collect();
    let row_h = 34.0f32;
    let block_h = 5.0 * row_h + 40.0;
    let height = 110.0 + block_h * shown.len().max(1) as f32 + 40.0;
    let (w, left, right) = (1100.0f32, 170.0f32, 1060.0f32);
    let mut c = Canvas::new(w as u32, height as u32);
    c.title(&format!("slab3d: the three slab intervals of pixel ({i}, {j}) on a common t axis"), &format!(
            "ray e + t·D, D = {} · tnear = max of the entries, tfar = min of the exits · robust form, {}",
            fmt_vec3::<T>(D),
            T::NAME
        ));
    if shown.is_empty() {
        c.text(
            16.0,
            100.0,
            15.0,
            palette::INK,
            Align::Left,
            "the scene has no boxes",
        );
        return c.into_figure();
    }
    // A common t range over every finite end, and 0.
    let mut lo = 0.0f64;
    let mut hi = 0.0f64;
    for (_, s) in &shown {
        for iv in s.intervals {
            for t in [iv.t1, iv.t2] {
                if t.is_finite() {
                    lo = lo.min(t);
                    hi = hi.max(t);
                }
            }
        }
    }
    let pad = 0.08 * (hi - lo).max(1e-9);
    let (lo, hi) = (lo - pad, hi + pad);
    let x_of = |t: f64| -> f32 {
        if t == f64::INFINITY {
            right
        } else if t == f64::NEG_INFINITY {
            left
        } else {
            left + ((t - lo) / (hi - lo)) as f32 * (right - left)
        }
    };
    let colors: [Rgb; 3] = [palette::U, palette::V, palette::N];
    for (b, (k, s)) in shown.iter().enumerate() {
        let top = 80.0 + b as f32 * block_h;
        let id = scene.spheres.len() + k;
        let (color, label) = verdict_label(s);
        c.text(
            16.0,
            top + 4.0,
            15.0,
            palette::INK,
            Align::Left,
            &format!("box {id}"),
        );
        c.text(80.0, top + 4.0, 14.0, color, Align::Left, &label);
        // This box's labels stay in its block.
        c.label_region(Some((0.0, top - 14.0, w, block_h)));
        // The t axis with 0 marked.
        let axis_y = top + 4.0 * row_h + 26.0;
        c.line((left, axis_y), (right, axis_y), palette::GREY, 1.0);
        c.dashed(
            (x_of(0.0), top + 14.0),
            (x_of(0.0), axis_y),
            palette::GREY,
            1.0,
        );
        c.label(
            (x_of(0.0), axis_y),
            (0.0, 1.0),
            4.0,
            12.0,
            palette::GREY,
            "t = 0 (eye)",
        );
        // Each slab's interval, its ends labelled outside the bar.
        for (a, iv) in s.intervals.iter().enumerate() {
            let y = top + 26.0 + a as f32 * row_h;
            c.text_mid(
                left - 12.0,
                y,
                14.0,
                colors[a],
                Align::Right,
                &format!("{}: [t1, t2]", AXES[a]),
            );
            let (x1, x2) = (x_of(iv.t1), x_of(iv.t2));
            if iv.t1 <= iv.t2 {
                c.line((x1, y), (x2.max(x1 + 1.0), y), colors[a], 8.0);
                c.label((x1, y), (-1.0, 0.0), 6.0, 11.0, colors[a], &fmt_t(iv.t1));
                c.label((x2, y), (1.0, 0.0), 6.0, 11.0, colors[a], &fmt_t(iv.t2));
            } else {
                c.text_mid(
                    left + 10.0,
                    y,
                    12.0,
                    colors[a],
                    Align::Left,
                    "empty: parallel, outside the slab",
                );
            }
        }
        // tnear and tfar: the overlap, or the gap.
        let y = top + 26.0 + 3.0 * row_h;
        c.text_mid(
            left - 12.0,
            y,
            14.0,
            palette::INK,
            Align::Right,
            "[tnear, tfar]",
        );
        let (xn, xf) = (x_of(s.tnear), x_of(s.tfar));
        for x in [xn, xf] {
            c.dashed((x, top + 12.0), (x, axis_y), palette::INK, 1.0);
        }
        let (near_label, far_label) = (
            format!("tnear = {}", fmt_t(s.tnear)),
            format!("tfar = {}", fmt_t(s.tfar)),
        );
        if s.tnear <= s.tfar {
            c.line((xn, y), (xf.max(xn + 1.0), y), [250, 190, 20], 8.0);
            c.label((xn, y), (-1.0, 0.0), 6.0, 12.0, palette::INK, &near_label);
            c.label((xf, y), (1.0, 0.0), 6.0, 12.0, palette::INK, &far_label);
        } else {
            c.polyline(&[(xf, y), (xn, y)], false, palette::BAD, 2.0, Some(5.0));
            c.label((xf, y), (-1.0, 0.0), 6.0, 12.0, palette::INK, &far_label);
            c.label((xn, y), (1.0, 0.0), 6.0, 12.0, palette::INK, &near_label);
            c.label(
                ((xn + xf) / 2.0, y),
                (0.0, -1.0),
                6.0,
                12.0,
                palette::BAD,
                "gap: tnear > tfar",
            );
        }
    }
    c.label_region(None);
    c.into_figure()
}

/// A slab result widened to `f64` for drawing and JSON.
pub fn to_f64<T: Real>(s: &Slabs<T, 3>) -> Slabs<f64, 3> {
    Slabs {
        intervals: s.intervals.map(|iv| Interval {
            t1: iv.t1.to_f64(),
            t2: iv.t2.to_f64(),
        }),
        tnear: s.tnear.to_f64(),
        tfar: s.tfar.to_f64(),
        near_axis: s.near_axis,
        far_axis: s.far_axis,
        verdict: s.verdict,
        t: s.t.map(Real::to_f64),
    }
}

/// JSON of a slab result (both ends of each interval, `tnear`, `tfar`, verdict).
pub fn slabs_json(s: &Slabs<f64, 3>) -> serde_json::Value {
    json!({
        "x": interval_json(s.intervals[0]), "y": interval_json(s.intervals[1]), "z": interval_json(s.intervals[2]),
        "tnear": number_json(s.tnear), "tfar": number_json(s.tfar), "verdict": s.verdict, "t": s.t.map(number_json),
    })
}

fn fmt_vec3<T: Real>(v: T::V3) -> String {
    let [x, y, z] = v.to_array();
    format!(
        "({}, {}, {})",
        fmt_num(x.to_f64()),
        fmt_num(y.to_f64()),
        fmt_num(z.to_f64())
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};

    const UNIT_MIN: [f32; 3] = [0.0; 3];
    const UNIT_MAX: [f32; 3] = [1.0; 3];

    fn robust(o: Vec3, d: Vec3) -> Slabs<f32, 3> {
        box_robust(&SlabRay::new(o, d), UNIT_MIN, UNIT_MAX)
    }

    #[test]
    fn origin_on_a_slab_plane_with_zero_direction_is_the_same_on_both_planes() {
        // On x = x1 and on x = x2, Dx = 0: 0·∞ = NaN in a naive form; here: inside.
        for x in [0.0, 1.0] {
            let s = robust(Vec3::new(x, 0.5, -1.0), Vec3::Z);
            assert_eq!(s.verdict, SlabVerdict::Hit, "x = {x}: {s:?}");
            assert_eq!(s.t, Some(1.0));
            assert!(
                s.intervals
                    .iter()
                    .all(|iv| !iv.t1.is_nan() && !iv.t2.is_nan())
            );
            let l = box_lecture(Vec3::new(x, 0.5, -1.0), Vec3::Z, UNIT_MIN, UNIT_MAX);
            assert_eq!(l.verdict, SlabVerdict::Hit);
        }
        let s = robust(Vec3::new(0.0, 2.0, -1.0), Vec3::Z);
        assert!(!s.verdict.is_hit(), "{s:?}");
    }

    #[test]
    fn negative_zero_direction_inside_the_slab_hits() {
        let s = robust(Vec3::new(0.5, 0.5, -1.0), Vec3::new(-0.0, 0.0, 1.0));
        assert_eq!((s.verdict, s.t), (SlabVerdict::Hit, Some(1.0)));
        // On the planes too, with −0.
        for x in [0.0, 1.0] {
            let s = robust(Vec3::new(x, 0.5, -1.0), Vec3::new(-0.0, -0.0, 1.0));
            assert_eq!(s.verdict, SlabVerdict::Hit, "{s:?}");
        }
    }

    #[test]
    fn flat_box_is_hit_at_its_plane() {
        let ray = SlabRay::<f32>::new(Vec3::new(0.5, 0.5, 0.0), Vec3::Z);
        let s = box_robust(&ray, [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]);
        assert_eq!((s.verdict, s.t), (SlabVerdict::Hit, Some(1.0)));
    }

    #[test]
    fn touching_an_edge_with_tnear_equal_tfar_hits() {
        // From (−1, 0, 0.5) along (1, 1, 0): at t = 1 the ray is on the edge x = 0, y = 1.
        let s = robust(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(s.tnear, s.tfar);
        assert_eq!((s.verdict, s.t), (SlabVerdict::Hit, Some(1.0)));
        let l = box_lecture(
            Vec3::new(-1.0, 0.0, 0.5),
            Vec3::new(1.0, 1.0, 0.0),
            UNIT_MIN,
            UNIT_MAX,
        );
        assert!(
            l.verdict.is_hit(),
            "inclusive in the lecture form too: {l:?}"
        );
    }

    #[test]
    fn behind_inside_and_corner_cases() {
        let s = robust(Vec3::new(0.5, 0.5, 3.0), Vec3::Z);
        assert_eq!(s.verdict, SlabVerdict::Behind);
        assert_eq!(s.t, None);
        let s = robust(Vec3::new(0.5, 0.25, 0.5), Vec3::new(0.0, -1.0, 0.0));
        assert_eq!((s.verdict, s.t), (SlabVerdict::Inside, Some(0.25)));
        assert_eq!(hit_face(&s, [0.0, -1.0, 0.0]), Some(2), "leaves through −Y");
        // On a corner, pointing outward: touches at t = 0 (and +0, not −0).
        let s = robust(Vec3::ZERO, Vec3::new(-1.0, -1.0, -1.0));
        assert!(s.verdict.is_hit(), "{s:?}");
        let t = s.t.unwrap();
        assert!(t == 0.0 && t.is_sign_positive(), "{t}");
    }

    #[test]
    fn faces_and_normals() {
        let s = robust(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
        assert_eq!(hit_face(&s, [1.0, 0.0, 0.0]), Some(0));
        assert_eq!(face_normal(0), DVec3::new(-1.0, 0.0, 0.0));
        let s = robust(Vec3::new(0.5, 0.5, 4.0), -Vec3::Z);
        assert_eq!(hit_face(&s, [0.0, 0.0, -1.0]), Some(5));
        assert_eq!(face_normal(5), DVec3::Z);
    }
}
