//! Stage `sphere`: the ray–sphere quadratic, its discriminant cases, and which root to
//! keep — in the lecture form and beside it a numerically stable form.
//!
//! Lecture step 3. Put the ray `p(t) = e + t·D` into the sphere `|p − c|² = R²`:
//!
//! ```text
//! (D·D)·t² + 2·D·(e−c)·t + (e−c)·(e−c) − R² = 0      i.e.  a·t² + b·t + c' = 0
//! disc = b² − 4·a·c'       disc < 0: miss    disc = 0: graze    disc > 0: two roots
//! t = (−b ± √disc) / 2a
//! ```
//!
//! Keep the smallest root `t > t_min`. From inside the sphere (`c' < 0`) the smaller root
//! is behind the eye and the larger one — the exit — is kept; when both roots are behind
//! the eye the ray misses even though `disc > 0`.
//!
//! [`sphere_lecture`] computes exactly that. [`sphere_stable`] computes the same
//! quantities the way pbrt-v4 does, because the lecture form fails in floating point on
//! far, tiny and huge spheres (measured in `docs/sphere.md`). [`sphere_hit`] is the one
//! sphere intersection of the project: the stage, the `--pixel` trace and the renderer
//! all call it.
#![allow(non_snake_case)] // D, R, X, Y are the lecture's symbols.

use glam::DVec3;
use serde::Serialize;
use serde_json::json;

use super::camera::{Frame, ImagePlane};
use super::rays::direction_camera;
use crate::draw::scale::Scale;
use crate::draw::{self, Canvas, Rgb, View, fmt_num, palette};
use crate::measure::{FormReport, Judged, Tally, Verdict, judge_pixels};
use crate::output::{Artifact, ChannelOf, ExrOf, colormap};
use crate::precision::{Real, Vector3, widen};
use crate::scene::Scene;

mod index;
pub use index::{SphereIndex, closeness};

// The sphere's math — both forms, the renderer's intersection, the normal — lives with
// the other shapes; this stage keeps its run, its measurements and its figures.
pub use crate::shapes::sphere::*;

/// One ray measured against a list of spheres: every form's solves, nearest hit and
/// verdict against the reference — the measuring code of this stage and of
/// `tracer report`.
#[derive(Clone, Debug)]
pub struct MeasuredRay<T: Real> {
    /// Per form (in [`SphereForm::ALL`] order), the solve of every sphere measured (all of
    /// them, or those of [`measure_ray_among`]'s ids, in their order).
    pub solves: [Vec<SphereSolve<T>>; 4],
    /// Per form, the nearest kept root.
    pub nearest: [Option<NearestSphere<T>>; 4],
    /// Per form, the judgement against the reference.
    pub judged: [Judged; 4],
    /// For some sphere the reference `h = R² − |l|²` is within twice the run-precision
    /// bound `δh` of zero: rounding may move the verdict either way.
    pub in_band: bool,
}

/// The tangency band of one sphere: the reference `h = disc/4a` is within twice the run
/// precision's bound `δh` (from the run's stable solve) of zero, so rounding at the run's
/// precision may move the verdict either way.
pub fn in_band<T: Real>(run: &SphereSolve<T>, reference: &SphereSolve<T::Reference>) -> bool {
    let h_of = |disc: f64, a: f64| disc / (4.0 * a);
    let h_ref = h_of(reference.disc.to_f64(), reference.a.to_f64());
    h_ref.abs() <= 2.0 * h_of(run.disc_bound.to_f64(), run.a.to_f64())
}

/// The distance of the point `p` (computed at the run's precision) from the surface of
/// `sphere` (in the reference precision), in units of its radius: `| |p − c| − R | / R`,
/// evaluated in the reference precision.
pub fn surface_distance<T: Real>(p: T::V3, sphere: &SphereAt<T::Reference>) -> f64 {
    let p = widen::<T>(p);
    ((p - sphere.center).length() - sphere.radius)
        .abs()
        .to_f64()
        / sphere.radius.to_f64()
}

/// Measure every form along `e + t·D` against `spheres` (at the run's precision) and the
/// same spheres widened to the reference precision (`spheres_ref`): the reference is the
/// stable form evaluated one precision higher from the same rounded inputs.
pub fn measure_ray<T: Real>(
    spheres: &[SphereAt<T>],
    spheres_ref: &[SphereAt<T::Reference>],
    e: T::V3,
    D: T::V3,
) -> MeasuredRay<T> {
    let all: Vec<u32> = (0..spheres.len() as u32).collect();
    measure_ray_among(spheres, spheres_ref, e, D, &all)
}

/// [`measure_ray`] over the spheres `ids` only (ascending), with their ids as the nearest
/// hits' indices: the same results as over every sphere when the others cannot matter to
/// the line ([`SphereIndex::candidates`]).
pub fn measure_ray_among<T: Real>(
    spheres: &[SphereAt<T>],
    spheres_ref: &[SphereAt<T::Reference>],
    e: T::V3,
    D: T::V3,
    ids: &[u32],
) -> MeasuredRay<T> {
    let (e_ref, D_ref) = (widen::<T>(e), widen::<T>(D));
    let t_min = T::from_f64(T_MIN_PRIMARY);
    let solve_ids = |solver: SphereSolver<T>| -> Vec<SphereSolve<T>> {
        ids.iter()
            .map(|&k| {
                let s = &spheres[k as usize];
                solver(e, D, s.center, s.radius, t_min)
            })
            .collect()
    };
    let solves: [Vec<SphereSolve<T>>; 4] =
        SphereForm::ALL.map(|form| solve_ids(form.solver::<T>()));
    let t_min_ref = <T::Reference as Real>::from_f64(T_MIN_PRIMARY);
    let reference_solves: Vec<SphereSolve<T::Reference>> = ids
        .iter()
        .map(|&k| {
            let s = &spheres_ref[k as usize];
            sphere_stable::<T::Reference>(e_ref, D_ref, s.center, s.radius, t_min_ref)
        })
        .collect();
    let with_ids = |n: Option<NearestSphere<T::Reference>>| {
        n.map(|n| NearestSphere {
            index: ids[n.index] as usize,
            ..n
        })
    };
    let reference = with_ids(nearest(&reference_solves));
    let in_band = solves[3]
        .iter()
        .zip(&reference_solves)
        .any(|(run, exact)| in_band(run, exact));
    let nearest_of: [Option<NearestSphere<T>>; 4] = [0, 1, 2, 3].map(|k| {
        nearest(&solves[k]).map(|n| NearestSphere {
            index: ids[n.index] as usize,
            ..n
        })
    });
    let judged = nearest_of.map(|form| {
        let surface = form.map(|hit| surface_distance::<T>(e + D * hit.t, &spheres_ref[hit.index]));
        Judged::of::<T>(
            form.map(|hit| hit.t.to_f64()),
            reference.map(|r| r.t.to_f64()),
            in_band,
            surface,
        )
    });
    MeasuredRay {
        solves,
        nearest: nearest_of,
        judged,
        in_band,
    }
}

/// What a pixel shows in `sphere.cases.png` and the `case` channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelCase {
    /// No sphere hit.
    Miss = 0,
    /// Nearest hit sphere: two roots, eye outside, the entry root kept.
    Two = 1,
    /// Inside the rounding band of `disc = 0` (the nearest hit sphere's, or on a miss the
    /// band of the sphere closest to being hit).
    Graze = 2,
    /// Nearest hit sphere contains the eye: the exit root kept.
    Inside = 3,
    /// No hit, and the sphere closest to being hit has `disc > 0` with both roots behind
    /// the eye.
    Behind = 4,
}

impl PixelCase {
    /// All cases in legend order, with colour and label.
    pub const LEGEND: [(PixelCase, Rgb, &'static str); 5] = [
        (PixelCase::Miss, [40, 40, 48], "miss (disc < 0)"),
        (PixelCase::Two, [60, 120, 220], "two roots, entry kept"),
        (
            PixelCase::Graze,
            [250, 200, 30],
            "graze band (|disc| ≤ bound)",
        ),
        (
            PixelCase::Inside,
            [40, 170, 90],
            "eye inside: exit root kept",
        ),
        (
            PixelCase::Behind,
            [170, 60, 150],
            "disc > 0, both roots behind",
        ),
    ];

    /// The legend colour.
    pub fn color(self) -> Rgb {
        Self::LEGEND[self as usize].1
    }
}

/// The nearest sphere hit along one ray, with the solve that produced it.
#[derive(Clone, Copy, Debug)]
pub struct NearestSphere<T: Real> {
    /// Index of the sphere in the scene (its object id).
    pub index: usize,
    /// The kept root.
    pub t: T,
    /// That sphere's solve.
    pub solve: SphereSolve<T>,
}

/// The nearest kept root among `solves` (the closest-hit loop over spheres).
pub fn nearest<T: Real>(solves: &[SphereSolve<T>]) -> Option<NearestSphere<T>> {
    let mut best: Option<NearestSphere<T>> = None;
    for (index, solve) in solves.iter().enumerate() {
        if let Some(t) = solve.t
            && best.is_none_or(|b| t < b.t)
        {
            best = Some(NearestSphere {
                index,
                t,
                solve: *solve,
            });
        }
    }
    best
}

/// A pixel's case, object id, `t` and `disc` from one form's solves: the nearest hit
/// sphere decides; on a miss, the sphere closest to being hit (largest [`closeness`],
/// the solve `closest` finds) gives `disc`, and the pixel is [`PixelCase::Behind`] when
/// that sphere has roots, all behind.
fn pixel_case<T: Real>(
    nearest: &Option<NearestSphere<T>>,
    closest: impl FnOnce() -> Option<SphereSolve<T>>,
) -> (PixelCase, i32, f64, f64) {
    match nearest {
        Some(hit) => {
            let case = if hit.solve.eye_inside() {
                PixelCase::Inside
            } else if hit.solve.case == SphereCase::Graze {
                PixelCase::Graze
            } else {
                PixelCase::Two
            };
            (
                case,
                hit.index as i32,
                hit.t.to_f64(),
                hit.solve.disc.to_f64(),
            )
        }
        None => {
            let best = closest();
            let case = match best.map(|solve| solve.case) {
                // In the band, but the computed disc < 0: a miss, drawn as the band.
                Some(SphereCase::Graze) => PixelCase::Graze,
                Some(SphereCase::Two) => PixelCase::Behind,
                _ => PixelCase::Miss,
            };
            (
                case,
                -1,
                f64::INFINITY,
                best.map_or(f64::NEG_INFINITY, |solve| solve.disc.to_f64()),
            )
        }
    }
}

/// Per-pixel results of the stage, as its files need them (40 bytes, the stage's memory
/// at large sizes; the judgements of all four forms go straight into their tallies).
/// `[lecture, stable]` where there are two.
#[derive(Clone, Copy, Debug)]
struct PixelSpheres {
    /// `Z = t·|D|`, for the depth map.
    z: f64,
    t: f32,
    disc: f32,
    id: i32,
    /// Relative error of `t` against the reference, −1 where it does not exist.
    err_t: [f32; 2],
    /// Distance of the hit point from the surface, −1 on a miss.
    surface: [f32; 2],
    verdict: [Verdict; 2],
    /// The stable form's case in the low four bits, the lecture form's in the high four
    /// ([`PixelSpheres::case`]): one byte, not two, keeps the pixel at 40 bytes.
    cases: u8,
    in_band: bool,
}

// The size the stage's memory estimate counts on (src/memory.rs).
const _: () = assert!(std::mem::size_of::<PixelSpheres>() == 40);

impl PixelSpheres {
    /// The pixel's case by the stable form, or by the lecture form with `lecture`
    /// ([`PixelCase::LEGEND`] is in the order of the cases' numbers).
    fn case(&self, lecture: bool) -> PixelCase {
        let k = if lecture {
            self.cases >> 4
        } else {
            self.cases & 0xF
        };
        PixelCase::LEGEND[k as usize].0
    }
}

impl Default for PixelSpheres {
    fn default() -> PixelSpheres {
        PixelSpheres {
            z: 0.0,
            t: 0.0,
            disc: 0.0,
            id: -1,
            err_t: [-1.0; 2],
            surface: [-1.0; 2],
            verdict: [Verdict::Agree; 2],
            cases: PixelCase::Miss as u8 | (PixelCase::Miss as u8) << 4,
            in_band: false,
        }
    }
}

/// What the stage measured, for `sphere.json` and the tests.
#[derive(Clone, Debug, Serialize)]
pub struct SphereReport {
    /// The run's precision.
    pub precision: &'static str,
    /// The reference precision.
    pub reference: &'static str,
    /// Number of spheres.
    pub spheres: usize,
    /// Pixels per case of the stable form (the renderer's): miss, two, graze, inside,
    /// behind.
    pub case_counts: [u64; 5],
    /// The same counts for the lecture form.
    pub case_counts_lecture: [u64; 5],
    /// Pixels inside the tangency band: for some sphere the reference `h = R² − |l|²`
    /// is within twice the run-precision bound `δh` of zero, so rounding may move the
    /// verdict either way.
    pub tangency_band_pixels: u64,
    /// The lecture form against the reference.
    pub lecture: FormReport,
    /// Hearn and Baker's discriminant with the lecture's roots, against the reference.
    pub hearn_baker: FormReport,
    /// The lecture's discriminant with Press's roots, against the reference.
    pub press: FormReport,
    /// The stable form against the reference.
    pub stable: FormReport,
}

/// How the stage finds the spheres that matter to a pixel: all its files are the same
/// bytes either way (`tests/sphere.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SphereSearch {
    /// Through a [`SphereIndex`]: the candidates of each pixel's line, and a best-first
    /// search for the sphere closest to being hit.
    Index,
    /// Solve every sphere for every pixel (the lecture's loop; pixels × spheres).
    EverySphere,
}

/// Evaluate the stage over every pixel.
fn measure<T: Real>(
    scene: &Scene,
    frame: &Frame,
    row_done: &(dyn Fn() + Sync),
    search: SphereSearch,
) -> (SphereReport, Vec<PixelSpheres>) {
    type R<T> = <T as Real>::Reference;
    let plane = ImagePlane::<T>::new(&scene.camera, frame);
    let spheres: Vec<SphereAt<T>> = scene.spheres.iter().map(SphereAt::new).collect();
    // The reference sees exactly the inputs of the run, widened.
    let spheres_ref: Vec<SphereAt<R<T>>> = spheres.iter().map(SphereAt::widen).collect();
    let (lecture, stable) = (0, 3);
    let index = (search == SphereSearch::Index).then(|| SphereIndex::new(&spheres));
    let all: Vec<u32> = (0..spheres.len() as u32).collect();
    let e64 = plane.e.to_array().map(Real::to_f64);

    let (pixels, tallies) = judge_pixels(
        plane.X,
        plane.Y,
        row_done,
        |i, j, tally: &mut [Tally; 4]| {
            let D = direction_camera(&plane, i, j);
            let mut ids = Vec::new();
            if let Some(index) = &index {
                let D64 = D.to_array().map(Real::to_f64);
                index.candidates(e64, D64, &mut ids, &mut Vec::new());
            }
            let ids = if index.is_some() { &ids } else { &all };
            let m = measure_ray_among(&spheres, &spheres_ref, plane.e, D, ids);
            for (t, judged) in tally.iter_mut().zip(&m.judged) {
                t.add(judged);
            }
            // On a miss: the sphere closest to being hit by the form's own closeness, the
            // last of the greatest (`max_by`) over every sphere, or found by the index.
            let closest = |form: usize| {
                let solver = SphereForm::ALL[form].solver::<T>();
                let m = &m;
                let index = &index;
                let spheres = &spheres;
                move || match index {
                    Some(index) => index
                        .closest(spheres, plane.e, D, solver, form == lecture)
                        .map(|(_, solve)| solve),
                    None => m.solves[form]
                        .iter()
                        .zip(spheres)
                        .max_by(|a, b| {
                            closeness(a.0, a.1.radius).total_cmp(&closeness(b.0, b.1.radius))
                        })
                        .map(|(solve, _)| *solve),
                }
            };
            // The case map, depth and disc come from the stable form (the renderer's); the
            // lecture form gets a case map of its own for comparison.
            let (case, id, t, disc) = pixel_case(&m.nearest[stable], closest(stable));
            let (case_lecture, ..) = pixel_case(&m.nearest[lecture], closest(lecture));
            let judged = [m.judged[lecture], m.judged[stable]];
            PixelSpheres {
                z: t * D.length().to_f64(),
                t: t as f32,
                disc: disc as f32,
                id,
                err_t: judged.map(|j| j.t.map_or(-1.0, |(rel, _)| rel) as f32),
                surface: judged.map(|j| j.surface.unwrap_or(-1.0) as f32),
                verdict: judged.map(|j| j.verdict),
                cases: case as u8 | (case_lecture as u8) << 4,
                in_band: m.in_band,
            }
        },
    );
    let form_report = |k: usize| tallies[k].report();
    let mut case_counts = [0u64; 5];
    let mut case_counts_lecture = [0u64; 5];
    for p in &pixels {
        case_counts[p.case(false) as usize] += 1;
        case_counts_lecture[p.case(true) as usize] += 1;
    }
    let report = SphereReport {
        precision: T::NAME,
        reference: <R<T> as Real>::NAME,
        spheres: spheres.len(),
        case_counts,
        case_counts_lecture,
        tangency_band_pixels: pixels.iter().filter(|p| p.in_band).count() as u64,
        lecture: form_report(0),
        hearn_baker: form_report(1),
        press: form_report(2),
        stable: form_report(3),
    };
    (report, pixels)
}

/// The accuracy report alone (what `sphere.json` holds), for tests.
pub fn report<T: Real>(scene: &Scene, frame: &Frame) -> SphereReport {
    measure::<T>(scene, frame, &|| (), SphereSearch::Index).0
}

/// The stage entry point: `sphere.cases.png`, `sphere.cases_lecture.png`,
/// `sphere.depth.exr`, `sphere.depth.png`,
/// `sphere.diagram.png`, `sphere.error.exr`, `sphere.json`.
pub fn run<T: Real>(scene: &Scene, frame: &Frame, row_done: &(dyn Fn() + Sync)) -> Vec<Artifact> {
    run_with::<T>(scene, frame, row_done, SphereSearch::Index)
}

/// [`run`], finding the spheres that matter by `search`.
pub fn run_with<T: Real>(
    scene: &Scene,
    frame: &Frame,
    row_done: &(dyn Fn() + Sync),
    search: SphereSearch,
) -> Vec<Artifact> {
    let (report, pixels) = measure::<T>(scene, frame, row_done, search);
    let [X, Y] = scene.camera.resolution;
    let (w, h) = (X as usize, Y as usize);
    // Each value is the one the f64 of the measurement rounds to; −1 where the quantity
    // does not exist (a miss of either form or the reference); index 0 is the lecture
    // form, 1 the stable one. Computed from the pixels as the files are written.
    type Channel = ChannelOf<PixelSpheres>;
    let err_t = |k: usize| Box::new(move |p: &PixelSpheres| p.err_t[k]);
    let surface = |k: usize| Box::new(move |p: &PixelSpheres| p.surface[k]);
    let class = |k: usize| Box::new(move |p: &PixelSpheres| p.verdict[k] as i32 as f32);
    let depth_channels: Vec<Channel> = vec![
        ("Z", Box::new(|p| p.z as f32)),
        ("t", Box::new(|p| p.t)),
        ("disc", Box::new(|p| p.disc)),
        ("case", Box::new(|p| p.case(false) as i32 as f32)),
        ("id", Box::new(|p| p.id as f32)),
    ];
    let error_channels: Vec<Channel> = vec![
        ("err_t.lecture", err_t(0)),
        ("err_t.stable", err_t(1)),
        ("surface.lecture", surface(0)),
        ("surface.stable", surface(1)),
        ("class.lecture", class(0)),
        ("class.stable", class(1)),
        ("band", Box::new(|p| f32::from(u8::from(p.in_band)))),
    ];
    let numbers = json!({
        "stage": "sphere",
        "t_min": T_MIN_PRIMARY,
        "report": report,
    });
    let cases = cases_image(X, Y, &pixels, &report, false);
    let cases_lecture = cases_image(X, Y, &pixels, &report, true);
    let depth_png = depth_image(X, Y, &pixels);
    let pixels = std::sync::Arc::new(pixels);
    vec![
        Artifact::figure("sphere.cases.png", cases),
        Artifact::figure("sphere.cases_lecture.png", cases_lecture),
        Artifact::exr_of(
            "sphere.depth.exr",
            ExrOf::new(w, h, pixels.clone(), depth_channels),
        ),
        Artifact::figure("sphere.depth.png", depth_png),
        Artifact::figure("sphere.diagram.png", diagram()),
        Artifact::exr_of("sphere.error.exr", ExrOf::new(w, h, pixels, error_channels)),
        Artifact::json("sphere.json", numbers),
    ]
}

/// A pixel whose form hits where the reference (one precision higher) misses, outside
/// the tangency band.
const FALSE_HIT: Rgb = [235, 25, 25];
/// A pixel whose form misses where the reference hits, outside the tangency band.
const FALSE_MISS: Rgb = [255, 255, 255];

/// `sphere.cases.png` (stable form) or `sphere.cases_lecture.png`: the case map with a
/// legend and counts. Pixels where the form's verdict is wrong against the reference
/// (outside the tangency band) are painted over: a false hit red, a false miss white.
fn cases_image(
    X: u32,
    Y: u32,
    pixels: &[PixelSpheres],
    report: &SphereReport,
    lecture: bool,
) -> crate::draw::Figure {
    let case = |p: &PixelSpheres| p.case(lecture);
    let counts = if lecture {
        &report.case_counts_lecture
    } else {
        &report.case_counts
    };
    // The pixels keep the verdicts of [lecture, stable].
    let form = if lecture { 0 } else { 1 };
    let (mut false_hits, mut false_misses) = (0usize, 0usize);
    let rgb: Vec<u8> = pixels
        .iter()
        .flat_map(|p| match p.verdict[form] {
            Verdict::FalseHit => {
                false_hits += 1;
                FALSE_HIT
            }
            Verdict::FalseMiss => {
                false_misses += 1;
                FALSE_MISS
            }
            _ => case(p).color(),
        })
        .collect();
    let img = image::RgbImage::from_raw(X, Y, rgb).expect("one RGB triple per pixel");
    let title = if lecture {
        "sphere: discriminant case per pixel, lecture form b² − 4ac'"
    } else {
        "sphere: discriminant case per pixel, stable form (used)"
    };
    draw::framed_image(&img, title, 330, |c, x, y| {
        let mut entries: Vec<(Rgb, String)> = PixelCase::LEGEND
            .iter()
            .map(|(case, color, label)| (*color, format!("{label}: {}", counts[*case as usize])))
            .collect();
        entries.push((
            FALSE_HIT,
            format!("false hit (the reference misses): {false_hits}"),
        ));
        entries.push((
            FALSE_MISS,
            format!("false miss (the reference hits): {false_misses}"),
        ));
        let used = draw::legend(c, x, y, 13.0, &entries);
        c.paragraph(
            x,
            y + used + 10.0,
            12.0,
            palette::GREY,
            &[
                "nearest hit sphere decides the colour;".to_string(),
                "graze: |disc| within its rounding bound".to_string(),
                format!(
                    "{}, precision {}",
                    crate::output::count(report.spheres, "sphere", "spheres"),
                    report.precision
                ),
            ],
        );
    })
}

/// `sphere.depth.png`: the distance `Z` along the ray in false colour (viridis, near =
/// dark), misses in grey, with a labelled colour bar.
fn depth_image(X: u32, Y: u32, pixels: &[PixelSpheres]) -> crate::draw::Figure {
    // Linear, or logarithmic when Z spans two decades (a ground seen from just above it).
    let scale = Scale::of(pixels.iter().map(|p| p.z));
    let rgb: Vec<u8> = pixels
        .iter()
        .flat_map(|p| match scale {
            Some(s) if p.z.is_finite() => colormap::viridis(s.frac(p.z)),
            _ => [128, 128, 128],
        })
        .collect();
    let img = image::RgbImage::from_raw(X, Y, rgb).expect("one RGB triple per pixel");
    draw::framed_image(
        &img,
        "sphere: distance Z = t·|D| to the nearest sphere",
        200,
        |c, x, y| {
            colour_bar(c, x, y, scale);
        },
    )
}

/// The depth map's colour bar: Z in world units, the miss swatch below.
pub fn colour_bar(c: &mut Canvas, x: f32, y: f32, scale: Option<Scale>) {
    let title = match scale {
        Some(s) if s.log => "Z (world units, log scale)",
        _ => "Z (world units)",
    };
    draw::colour_bar(
        c,
        (x, y),
        title,
        scale,
        "no hits",
        Some(([128, 128, 128], "miss (Z = +inf)")),
    );
}

/// `sphere.diagram.png`: the lecture's cases on a unit circle, computed by
/// [`sphere_stable`] (every number on it is the function's output).
fn diagram() -> crate::draw::Figure {
    let (w_px, h_px) = (1200u32, 540u32);
    let mut c = Canvas::new(w_px, h_px);
    c.title(
        "sphere: the three cases of the discriminant, and which root to keep",
        "a unit circle and five rays p(t) = e + t·D; every number computed by sphere_stable, the renderer's own function",
    );
    let center = DVec3::ZERO;
    let R = 1.0;
    // (label, origin, direction, drawn length, colour)
    let rays: [(&str, DVec3, DVec3, f64, Rgb); 5] = [
        (
            "miss",
            DVec3::new(-3.0, 1.45, 0.0),
            DVec3::X,
            6.2,
            palette::BAD,
        ),
        (
            "graze",
            DVec3::new(-3.0, 1.0, 0.0),
            DVec3::X,
            6.2,
            [200, 140, 0],
        ),
        (
            "two roots",
            DVec3::new(-3.0, 0.45, 0.0),
            DVec3::X,
            6.2,
            palette::N,
        ),
        (
            "eye inside",
            DVec3::new(-0.2, -0.2, 0.0),
            DVec3::new(-0.7, 0.25, 0.0),
            3.6,
            palette::GOOD,
        ),
        (
            "behind",
            DVec3::new(1.7, -0.85, 0.0),
            DVec3::X,
            1.5,
            palette::UP,
        ),
    ];
    let fit = [DVec3::new(-3.4, -1.3, 0.0), DVec3::new(3.3, 1.8, 0.0)];
    let view = View::fit(DVec3::X, DVec3::Y, &fit, (40.0, 80.0, 720.0, 420.0));
    let p = |x: DVec3| view.project(x);
    let pc = p(center);
    c.disc(pc, R as f32 * view.scale(), palette::LIGHT, 255);
    c.circle(pc, R as f32 * view.scale(), palette::INK, 2.0, None);
    c.disc(pc, 3.0, palette::INK, 255);
    c.label(pc, (1.0, 1.0), 6.0, 14.0, palette::INK, "c");
    // The radius drawn at 15° above the x axis, named beside its middle.
    let (cos15, sin15) = (0.9659, 0.2588);
    c.line(
        pc,
        p(center + DVec3::new(cos15, sin15, 0.0)),
        palette::GREY,
        1.0,
    );
    let r_mid = p(center + DVec3::new(cos15, sin15, 0.0) * 0.5);
    c.label(
        r_mid,
        (-sin15 as f32, -cos15 as f32),
        4.0,
        14.0,
        palette::GREY,
        "R",
    );

    let mut notes = Vec::new();
    for (label, e, D, length, color) in rays {
        let solve = sphere_stable::<f64>(e, D, center, R, T_MIN_PRIMARY);
        let pe = p(e);
        let end = p(e + D * length);
        c.line(pe, end, color, 1.6);
        // Roots behind the eye: show the line backwards, dashed.
        if let Some([t0, _]) = solve.roots
            && t0 < 0.0
        {
            c.dashed(pe, p(e + D * (t0 * 1.15)), color, 1.2);
        }
        c.arrow(pe, p(e + D * 0.5), color, 2.2);
        c.disc(pe, 4.0, color, 255);
        c.label(pe, (-1.0, 0.0), 7.0, 13.0, color, "e");
        let sign = match solve.case {
            SphereCase::Two => "disc > 0",
            SphereCase::Graze => "disc = 0",
            SphereCase::Miss => "disc < 0",
        };
        // Above the ray's far end, on the side it came from.
        let back = if D.x < 0.0 { 1.0 } else { -1.0 };
        c.label(
            end,
            (back, -1.0),
            6.0,
            14.0,
            color,
            &format!("{label}: {sign}"),
        );
        if let Some([t0, t1]) = solve.roots {
            for (k, t) in [t0, t1].into_iter().enumerate() {
                if k == 1 && t1 == t0 {
                    break;
                }
                let q = p(e + D * t);
                let kept = solve.t == Some(t);
                c.disc(
                    q,
                    if kept { 6.0 } else { 4.0 },
                    if kept { palette::INK } else { palette::GREY },
                    255,
                );
                let name = if t0 == t1 {
                    "t".to_string()
                } else {
                    format!("t{k}")
                };
                let side = if k == 0 { (0.5, -1.0) } else { (0.5, 1.0) };
                c.label(
                    q,
                    side,
                    6.0,
                    13.0,
                    palette::INK,
                    &format!("{name} = {}", fmt_num(t)),
                );
            }
        }
        let kept = solve.t.map_or("none (no root > 0)".to_string(), |t| {
            format!("t = {}", fmt_num(t))
        });
        notes.push(format!(
            "{label}: a = {}, b = {}, c' = {}",
            fmt_num(solve.a),
            fmt_num(solve.b),
            fmt_num(solve.c)
        ));
        notes.push(format!(
            "    disc = {}  →  kept {kept}",
            fmt_num(solve.disc)
        ));
    }
    let x0 = 790.0;
    let mut lines = vec![
        "ray p(t) = e + t·D, sphere |p − c|² = R²:".to_string(),
        "(D·D) t² + 2 D·(e−c) t + (e−c)·(e−c) − R² = 0".to_string(),
        "   a t² + b t + c' = 0".to_string(),
        "disc = b² − 4 a c'".to_string(),
        "t = (−b ± √disc) / 2a".to_string(),
        String::new(),
        "keep the smallest root t > 0 (t_min = 0:".to_string(),
        "the eye is not on a surface);".to_string(),
        "from inside (c' < 0) that is the exit root;".to_string(),
        "both roots ≤ 0: behind the eye, a miss.".to_string(),
        String::new(),
    ];
    lines.extend(notes);
    let below = c.paragraph(x0, 70.0, 13.0, palette::INK, &lines);
    draw::legend(
        &mut c,
        x0,
        below + 12.0,
        13.0,
        &[
            (palette::INK, "root kept (nearest t > 0)".to_string()),
            (palette::GREY, "root not kept".to_string()),
        ],
    );
    c.into_figure()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn a_pixel_keeps_both_cases_in_its_one_byte() {
        for (k, &(stable, ..)) in PixelCase::LEGEND.iter().enumerate() {
            assert_eq!(stable as usize, k, "the legend is in the cases' order");
            for &(lecture, ..) in &PixelCase::LEGEND {
                let p = PixelSpheres {
                    cases: stable as u8 | (lecture as u8) << 4,
                    ..PixelSpheres::default()
                };
                assert_eq!((p.case(false), p.case(true)), (stable, lecture));
            }
        }
    }

    #[test]
    fn exact_tangency_is_a_graze_at_t_5() {
        // o = (1, 0, −5), D = (0, 0, 1), unit sphere at the origin: the line x = 1 touches.
        let (e, d) = (Vec3::new(1.0, 0.0, -5.0), Vec3::Z);
        for solve in [
            sphere_stable::<f32>(e, d, Vec3::ZERO, 1.0, 0.0),
            sphere_lecture::<f32>(e, d, Vec3::ZERO, 1.0, 0.0),
        ] {
            assert_eq!(solve.case, SphereCase::Graze, "{solve:?}");
            assert_eq!(solve.t, Some(5.0));
        }
        let (e, d) = (DVec3::new(1.0, 0.0, -5.0), DVec3::Z);
        let solve = sphere_stable::<f64>(e, d, DVec3::ZERO, 1.0, 0.0);
        assert_eq!((solve.case, solve.t), (SphereCase::Graze, Some(5.0)));
    }

    #[test]
    fn the_three_cases() {
        let d = Vec3::Z;
        let two = sphere_stable::<f32>(Vec3::new(0.5, 0.0, -5.0), d, Vec3::ZERO, 1.0, 0.0);
        assert_eq!(two.case, SphereCase::Two);
        let [t0, t1] = two.roots.unwrap();
        // √(1 − 0.25) = 0.8660254: t = 5 ± 0.8660254.
        assert!(
            (t0 - (5.0 - 0.75f32.sqrt())).abs() < 1e-6
                && (t1 - (5.0 + 0.75f32.sqrt())).abs() < 1e-6
        );
        assert_eq!(two.t, Some(t0));
        let miss = sphere_stable::<f32>(Vec3::new(1.5, 0.0, -5.0), d, Vec3::ZERO, 1.0, 0.0);
        assert_eq!((miss.case, miss.t), (SphereCase::Miss, None));
        assert!(miss.disc < 0.0);
    }

    #[test]
    fn from_inside_the_exit_root_is_kept() {
        let solve =
            sphere_stable::<f64>(DVec3::new(0.0, 0.0, 0.3), DVec3::Z, DVec3::ZERO, 1.0, 0.0);
        assert!(solve.eye_inside());
        let [t0, t1] = solve.roots.unwrap();
        assert!(t0 < 0.0 && t1 > 0.0);
        assert!((solve.t.unwrap() - 0.7).abs() < 1e-15);
    }

    #[test]
    fn both_roots_behind_is_a_miss_despite_a_positive_disc() {
        let solve =
            sphere_stable::<f64>(DVec3::new(0.0, 0.0, 5.0), DVec3::Z, DVec3::ZERO, 1.0, 0.0);
        assert_eq!(solve.case, SphereCase::Two);
        assert!(solve.disc > 0.0);
        assert_eq!(solve.t, None);
        let lecture =
            sphere_lecture::<f64>(DVec3::new(0.0, 0.0, 5.0), DVec3::Z, DVec3::ZERO, 1.0, 0.0);
        assert_eq!(lecture.t, None);
    }

    #[test]
    fn scaling_d_scales_t_and_keeps_the_hit_point() {
        let e = Vec3::new(0.3, -0.2, 7.0);
        let d = Vec3::new(-0.05, 0.04, -1.0);
        let c = Vec3::new(0.1, 0.1, 0.0);
        let p = |k: f32| {
            let dk = d * k;
            e + dk * sphere_hit::<f32>(&SphereRay::new(e, dk), c, 1.0, 0.0).unwrap()
        };
        let base = p(1.0);
        for k in [1e-3, 1e3] {
            // Two roundings of t·D and one of e + …: within a few ulps of |p| ≈ 6.
            assert!(
                (p(k) - base).length() < 8.0 * f32::EPSILON * 6.0,
                "k = {k}: {:?} vs {base:?}",
                p(k)
            );
        }
    }

    #[test]
    fn tiny_far_sphere_near_root() {
        // R = 0.1 seen from 400 units, the ray passing 0.095 from the centre:
        // t = √(400² − 0.095²) − √(0.1² − 0.095²) = 399.968764…
        let e = Vec3::ZERO;
        let c = Vec3::new(0.0, 0.0, -400.0);
        let target = Vec3::new(0.095, 0.0, -400.0);
        let d = (target - e).normalize();
        let exact = {
            let (ed, cd, dd) = (DVec3::ZERO, DVec3::new(0.0, 0.0, -400.0), d.as_dvec3());
            sphere_stable::<f64>(ed, dd, cd, f64::from(0.1f32), 0.0)
                .t
                .unwrap()
        };
        let stable = sphere_stable::<f32>(e, d, c, 0.1, 0.0).t.unwrap();
        let lecture = sphere_lecture::<f32>(e, d, c, 0.1, 0.0).t.unwrap();
        assert!((exact - 399.968_76).abs() < 1e-3, "{exact}");
        assert!(
            (f64::from(stable) - exact).abs() < 1e-4,
            "stable {stable} vs {exact}"
        );
        assert!(
            (f64::from(lecture) - exact).abs() > 1e-2,
            "lecture {lecture} should miss by the cancelled digits"
        );
    }

    #[test]
    fn disc_bound_covers_the_lecture_cancellation() {
        // Far sphere: the lecture's disc bound exceeds 4aR², so it cannot decide.
        let e = Vec3::new(0.0, 0.0, 1e4);
        let solve = sphere_lecture::<f32>(e, -Vec3::Z, Vec3::ZERO, 1.0, 0.0);
        assert!(solve.disc_bound > 4.0 * solve.a, "{solve:?}");
        let stable = sphere_stable::<f32>(e, -Vec3::Z, Vec3::ZERO, 1.0, 0.0);
        assert!(stable.disc_bound < 0.1 * 4.0 * stable.a, "{stable:?}");
        assert_eq!(stable.case, SphereCase::Two);
    }
}
