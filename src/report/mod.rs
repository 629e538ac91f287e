//! `tracer report`: every form of every stage, measured for its error and its speed on
//! the same cases, in `f32` and in `f64` — speed against error, side by side.
//!
//! For each family of hard cases ([`suites`]) and each form — the ray forms (lecture
//! `s − e`, camera-space), the sphere forms (lecture, Hearn–Baker, Press, stable), the
//! slab forms (lecture, robust) — at each precision, the report gives
//!
//! - the error against the reference (the same computation one precision higher, from
//!   the same rounded inputs), judged by the stages' own measuring code
//!   ([`crate::measure`], `measure_ray` of the sphere and slab stages): relative `t` error
//!   and the same in ulps (median, p99, max), the hit point's distance from the surface,
//!   false hits and false misses kept apart, disagreements inside the band where the
//!   precision cannot decide;
//! - the speed on the same data: million tests per second, one thread, best of several
//!   passes;
//! - the machine-independent cost: arithmetic operations per test, counted
//!   ([`count`]).
//!
//! The render kernels — the teaching loop, the packet kernel, the packet kernel with the
//! BVH — are measured on a whole scene (the default scene, or `--scene`): their error is
//! the render's own measured error (`render::measure_error`), the same for all three by
//! construction, their speed the trace's Mrays/s at the run's thread count.
//!
//! Outputs: `report.md` (tables), `report.json` (every number), `report.speed_error.svg`
//! and `.png` (error against speed, one panel per family, the Pareto front drawn).
#![allow(non_snake_case)] // D, R are the lecture's symbols.

pub mod count;
pub mod plot;
pub mod suites;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::arch::{Element, Isa};
use crate::error::{Error, Result};
use crate::measure::{ErrorStats, FormReport, Tally};
use crate::output::{self, Artifact, Metadata};
use crate::precision::{Real, Vector3, widen};
use crate::scene::{CameraSpec, Scene};
use crate::stages::camera::{ImagePlane, camera_frame};
use crate::stages::rays::{angle_between, direction_camera, direction_lecture};
use crate::stages::render::{self, Kernel, RenderScene, bvh::Bvh};
use crate::stages::slab3d::{self, BoxAt, BoxForm};
use crate::stages::sphere::{self, SphereAt, SphereForm};
use count::{Counted, Ops};
use suites::{BoxCase, RayCase, SphereCase, Suite};

/// The settings of `tracer report`.
#[derive(Clone, Debug)]
pub struct ReportConfig {
    /// Output directory.
    pub out: PathBuf,
    /// A scene whose primary rays to measure every form on (besides the suites).
    pub scene: Option<PathBuf>,
    /// Fewer cases and passes (for CI).
    pub quick: bool,
}

/// How far a form is from its reference.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Accuracy {
    /// Hit or miss and `t`, judged per case.
    Hits(FormReport),
    /// The angle between a form's ray direction and the reference's, in pixel pitches.
    Angle {
        /// Error in angular pixel pitches `(H/Y)/d`.
        error_pitch: ErrorStats,
    },
}

impl Accuracy {
    /// The error the plot puts on its x axis: the p99 relative `t` error, or the p99
    /// angular error in pitches.
    pub fn headline(&self) -> f64 {
        match self {
            Accuracy::Hits(r) => r.t_relative_error.p99,
            Accuracy::Angle { error_pitch } => error_pitch.p99,
        }
    }

    /// False hits plus false misses (0 for ray directions).
    pub fn wrong_verdicts(&self) -> u64 {
        match self {
            Accuracy::Hits(r) => r.false_hits + r.false_misses,
            Accuracy::Angle { .. } => 0,
        }
    }
}

/// How fast a form ran on the family's cases.
#[derive(Clone, Debug, Serialize)]
pub struct Speed {
    /// Tests (rays, or ray–object tests) per pass.
    pub tests: u64,
    /// Seconds of the fastest pass.
    pub seconds: f64,
    /// Million tests per second.
    pub mtests_per_second: f64,
    /// Threads.
    pub threads: usize,
}

/// One form at one precision on one family.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The form.
    pub form: String,
    /// `f32` or `f64`.
    pub precision: &'static str,
    /// Its error against the reference.
    pub accuracy: Accuracy,
    /// Its speed.
    pub speed: Speed,
    /// Operations per test, counted (`None` for the render kernels, whose cost is the
    /// intersection tests per ray in `tests_per_ray`).
    pub ops_per_test: Option<Ops>,
    /// For the render kernels: ray–object intersection tests per ray.
    pub tests_per_ray: Option<f64>,
}

/// One family of cases and every form measured on it.
#[derive(Clone, Debug, Serialize)]
pub struct Family {
    /// The stage whose forms these are: `rays`, `sphere`, `slab` or `render`.
    pub stage: &'static str,
    /// The family's name.
    pub name: String,
    /// What it tests.
    pub description: String,
    /// The generator's parameters and seed (or the scene).
    pub generator: serde_json::Value,
    /// Cases (rays).
    pub cases: usize,
    /// The reference of the `f32` rows and of the `f64` rows.
    pub reference: [&'static str; 2],
    /// Every form × precision.
    pub rows: Vec<Row>,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// `--quick`.
    pub quick: bool,
    /// Cases per family (rays per ray family).
    pub cases_per_family: usize,
    /// The seed of every suite.
    pub seed: u64,
    /// Timed passes per form (the fastest is kept).
    pub passes: usize,
    /// Threads of the render kernels (the forms run on one).
    pub threads: usize,
    /// The families, stage by stage.
    pub families: Vec<Family>,
}

/// The fastest of `passes` runs of `work`, in seconds.
fn fastest(passes: usize, mut work: impl FnMut() -> f64) -> f64 {
    let mut sink = 0.0;
    let mut best = f64::INFINITY;
    for _ in 0..passes.max(1) {
        let t = Instant::now();
        sink += work();
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(sink);
    best
}

fn speed(tests: u64, seconds: f64, threads: usize) -> Speed {
    Speed {
        tests,
        seconds,
        mtests_per_second: tests as f64 / seconds.max(1e-12) / 1e6,
        threads,
    }
}

/// The sphere forms at precision `T` on one family.
fn sphere_rows<T: Real>(cases: &[SphereCase], passes: usize) -> Vec<Row> {
    let rounded: Vec<(T::V3, T::V3, SphereAt<T>)> = cases
        .iter()
        .map(|c| {
            (
                T::V3::from_dvec3(c.e),
                T::V3::from_dvec3(c.D),
                SphereAt {
                    center: T::V3::from_dvec3(c.c),
                    radius: T::from_f64(c.R),
                },
            )
        })
        .collect();
    let mut tallies: [Tally; 4] = Default::default();
    for (e, D, s) in &rounded {
        let m = sphere::measure_ray(std::slice::from_ref(s), &[s.widen()], *e, *D);
        for (tally, judged) in tallies.iter_mut().zip(&m.judged) {
            tally.add(judged);
        }
    }
    SphereForm::ALL
        .iter()
        .zip(tallies)
        .map(|(&form, tally)| {
            let solve = form.solver::<T>();
            let t_min = T::ZERO;
            let seconds = fastest(passes, || {
                rounded
                    .iter()
                    .map(|(e, D, s)| {
                        solve(*e, *D, s.center, s.radius, t_min)
                            .t
                            .map_or(0.0, T::to_f64)
                    })
                    .sum()
            });
            let counted = solve_counted(form, cases);
            Row {
                form: form.name().to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Hits(tally.report()),
                speed: speed(cases.len() as u64, seconds, 1),
                ops_per_test: Some(counted),
                tests_per_ray: None,
            }
        })
        .collect()
}

/// The operations per test of a sphere form over the cases (counted in `f64`).
fn solve_counted(form: SphereForm, cases: &[SphereCase]) -> Ops {
    let solve = form.solver::<Counted>();
    let v = <Counted as Real>::V3::from_dvec3;
    count::count(|| {
        for c in cases {
            let _ = solve(v(c.e), v(c.D), v(c.c), Counted(c.R), Counted(0.0));
        }
    })
    .per(cases.len())
}

/// The slab forms at precision `T` on one family.
fn box_rows<T: Real>(cases: &[BoxCase], passes: usize) -> Vec<Row> {
    let rounded: Vec<(T::V3, T::V3, BoxAt<T>)> = cases
        .iter()
        .map(|c| {
            (
                T::V3::from_dvec3(c.o),
                T::V3::from_dvec3(c.D),
                BoxAt {
                    min: c.lo.to_array().map(T::from_f64),
                    max: c.hi.to_array().map(T::from_f64),
                },
            )
        })
        .collect();
    let mut tallies: [Tally; 2] = Default::default();
    for (o, D, b) in &rounded {
        let (judged, _) = slab3d::measure_ray(std::slice::from_ref(b), &[b.widen()], *o, *D);
        for (tally, judged) in tallies.iter_mut().zip(&judged) {
            tally.add(judged);
        }
    }
    BoxForm::ALL
        .iter()
        .zip(tallies)
        .map(|(&form, tally)| {
            let seconds = fastest(passes, || {
                rounded
                    .iter()
                    .map(|(o, D, b)| form.test(*o, *D, b).t.map_or(0.0, T::to_f64))
                    .sum()
            });
            let v = <Counted as Real>::V3::from_dvec3;
            let ops = count::count(|| {
                for c in cases {
                    let b = BoxAt {
                        min: c.lo.to_array().map(Counted),
                        max: c.hi.to_array().map(Counted),
                    };
                    let _ = form.test(v(c.o), v(c.D), &b);
                }
            })
            .per(cases.len());
            Row {
                form: form.name().to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Hits(tally.report()),
                speed: speed(cases.len() as u64, seconds, 1),
                ops_per_test: Some(ops),
                tests_per_ray: None,
            }
        })
        .collect()
}

/// A camera of a ray case as the stages see it.
fn camera_of(c: &RayCase) -> CameraSpec {
    CameraSpec {
        eye: c.eye,
        coi: c.coi,
        up: c.up,
        fov_y: c.fov_y,
        distance: 1.0,
        resolution: c.resolution,
        aspect: None,
    }
}

/// The ray forms at precision `T` on one family.
fn ray_rows<T: Real>(cases: &[RayCase], passes: usize) -> Vec<Row> {
    let planes: Vec<(ImagePlane<T>, f64, &[(u32, u32)])> = cases
        .iter()
        .filter_map(|c| {
            let spec = camera_of(c);
            let frame = camera_frame(spec.eye, spec.coi, spec.up).ok()?;
            let plane = ImagePlane::<T>::new(&spec, &frame);
            let pitch = plane.H.to_f64() / f64::from(plane.Y) / plane.d.to_f64();
            Some((plane, pitch, c.pixels.as_slice()))
        })
        .collect();
    let rays: usize = planes.iter().map(|p| p.2.len()).sum();
    type Form<T> = fn(&ImagePlane<T>, u32, u32) -> <T as Real>::V3;
    let forms: [(&str, Form<T>, Form<Counted>); 2] = [
        (
            "lecture",
            direction_lecture::<T>,
            direction_lecture::<Counted>,
        ),
        ("camera", direction_camera::<T>, direction_camera::<Counted>),
    ];
    forms
        .iter()
        .map(|&(name, form, counted_form)| {
            let mut errors = Vec::with_capacity(rays);
            for (plane, pitch, pixels) in &planes {
                let reference = plane.widen();
                for &(i, j) in *pixels {
                    let truth = direction_camera(&reference, i, j);
                    let got = widen::<T>(form(plane, i, j));
                    errors.push(angle_between::<T::Reference>(got, truth) / pitch);
                }
            }
            let seconds = fastest(passes, || {
                let mut acc = 0.0;
                for (plane, _, pixels) in &planes {
                    for &(i, j) in *pixels {
                        acc += form(plane, i, j).axis(0).to_f64();
                    }
                }
                acc
            });
            let ops = count::count(|| {
                for c in cases {
                    let spec = camera_of(c);
                    if let Ok(frame) = camera_frame(spec.eye, spec.coi, spec.up) {
                        let plane = ImagePlane::<Counted>::new(&spec, &frame);
                        for &(i, j) in &c.pixels {
                            let _ = counted_form(&plane, i, j);
                        }
                    }
                }
            })
            .per(rays);
            Row {
                form: name.to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Angle {
                    error_pitch: ErrorStats::of(&errors),
                },
                speed: speed(rays as u64, seconds, 1),
                ops_per_test: Some(ops),
                tests_per_ray: None,
            }
        })
        .collect()
}

/// The render kernels at precision `T` on `scene`.
fn render_rows<T: Element>(scene: &Scene, passes: usize) -> Vec<Row> {
    let c = &scene.camera;
    let Ok(frame) = camera_frame(c.eye, c.coi, c.up) else {
        return Vec::new();
    };
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(scene);
    let isa = Isa::fastest();
    let kernels = [
        ("teaching loop (scalar)".to_string(), Kernel::Scalar, false),
        (format!("packet {isa}"), Kernel::Packet(isa), false),
        (format!("packet {isa} + BVH"), Kernel::Packet(isa), true),
    ];
    let rays = u64::from(plane.X) * u64::from(plane.Y);
    kernels
        .into_iter()
        .map(|(name, kernel, use_bvh)| {
            let bvh = use_bvh.then(|| Bvh::build(&rs, plane.e));
            let mut hits = render::Hits::new(plane.X, plane.Y);
            let mut cost = render::TraceCost::default();
            let seconds = fastest(passes, || {
                cost = render::trace_into(&mut hits, &rs, &plane, kernel, bvh.as_ref(), &|| ());
                0.0
            });
            let error = render::measure_error(&rs, &plane, &hits);
            Row {
                form: name,
                precision: T::NAME,
                accuracy: Accuracy::Hits(error.accuracy),
                speed: speed(rays, seconds, rayon::current_num_threads()),
                ops_per_test: None,
                tests_per_ray: Some(cost.tests_per_ray()),
            }
        })
        .collect()
}

/// Measure everything.
pub fn build(config: &ReportConfig, scene: Option<&Scene>) -> Report {
    let n = if config.quick { 1500 } else { 20_000 };
    let passes = if config.quick { 2 } else { 5 };
    let mut families = Vec::new();
    fn family<C>(stage: &'static str, s: &Suite<C>, rows: Vec<Row>) -> Family {
        Family {
            stage,
            name: s.name.to_string(),
            description: s.description.to_string(),
            generator: s.params.clone(),
            cases: s.cases.len(),
            reference: ["f64", "dd"],
            rows,
        }
    }
    for s in suites::ray_suites(n) {
        let mut rows = ray_rows::<f32>(&s.cases, passes);
        rows.extend(ray_rows::<f64>(&s.cases, passes));
        let mut f = family("rays", &s, rows);
        f.cases = s.cases.iter().map(|c| c.pixels.len()).sum();
        families.push(f);
    }
    for s in suites::sphere_suites(n) {
        let mut rows = sphere_rows::<f32>(&s.cases, passes);
        rows.extend(sphere_rows::<f64>(&s.cases, passes));
        families.push(family("sphere", &s, rows));
    }
    for s in suites::box_suites(n) {
        let mut rows = box_rows::<f32>(&s.cases, passes);
        rows.extend(box_rows::<f64>(&s.cases, passes));
        families.push(family("slab", &s, rows));
    }
    // The render kernels on a whole scene, and the forms on that scene's own rays.
    let default = Scene::load(None).expect("the embedded scene parses");
    let mut render_scene = scene.cloned().unwrap_or(default);
    if config.quick {
        let [x, y] = render_scene.camera.resolution;
        let scale = (f64::from(x.max(y)) / 320.0).max(1.0);
        let size = [
            (f64::from(x) / scale).max(1.0) as u32,
            (f64::from(y) / scale).max(1.0) as u32,
        ];
        render_scene
            .set_resolution(size)
            .expect("a smaller size is valid");
    }
    let [x, y] = render_scene.camera.resolution;
    let mut rows = render_rows::<f32>(&render_scene, passes);
    rows.extend(render_rows::<f64>(&render_scene, passes));
    families.push(Family {
        stage: "render",
        name: format!("render kernels: {}", render_scene.source.name),
        description: format!(
            "the whole closest-hit loop on every pixel of {} at {x}×{y} ({} objects); error on a sample of pixels",
            render_scene.source.name,
            render_scene.object_count()
        ),
        generator: serde_json::json!({ "scene": render_scene.source.name, "size": [x, y] }),
        cases: x as usize * y as usize,
        reference: ["f64", "dd"],
        rows,
    });
    if let Some(scene) = scene {
        families.extend(scene_families(scene, passes));
    }
    Report {
        quick: config.quick,
        cases_per_family: n,
        seed: suites::SEED,
        passes,
        threads: rayon::current_num_threads(),
        families,
    }
}

/// The forms on a user's scene: its own primary rays against its own spheres and boxes,
/// every pixel (up to 2²⁰, evenly spread).
fn scene_families(scene: &Scene, passes: usize) -> Vec<Family> {
    let c = &scene.camera;
    let Ok(frame) = camera_frame(c.eye, c.coi, c.up) else {
        return Vec::new();
    };
    let plane = ImagePlane::<f64>::new(c, &frame);
    let [x, y] = c.resolution;
    let total = u64::from(x) * u64::from(y);
    let take = total.min(1 << 20);
    let pixels: Vec<(u32, u32)> = (0..take)
        .map(|k| {
            let p = k * total / take;
            ((p % u64::from(x)) as u32, (p / u64::from(x)) as u32)
        })
        .collect();
    let name = &scene.source.name;
    let mut out = Vec::new();
    let ray_case = RayCase {
        eye: c.eye,
        coi: c.coi,
        up: c.up,
        fov_y: c.fov_y,
        resolution: c.resolution,
        pixels: pixels.clone(),
    };
    let mut rows = ray_rows::<f32>(std::slice::from_ref(&ray_case), passes);
    rows.extend(ray_rows::<f64>(std::slice::from_ref(&ray_case), passes));
    out.push(Family {
        stage: "rays",
        name: format!("{name}: its rays"),
        description: format!("the scene's own pixels ({} of {total})", pixels.len()),
        generator: serde_json::json!({ "scene": name }),
        cases: pixels.len(),
        reference: ["f64", "dd"],
        rows,
    });
    // Every (pixel ray, object) pair of the scene, rays from the f64 camera.
    let rays: Vec<glam::DVec3> = pixels
        .iter()
        .map(|&(i, j)| direction_camera(&plane, i, j))
        .collect();
    let cap = 1 << 20;
    if !scene.spheres.is_empty() {
        let cases: Vec<SphereCase> = rays
            .iter()
            .flat_map(|&D| {
                scene.spheres.iter().map(move |s| SphereCase {
                    e: c.eye,
                    D,
                    c: s.center,
                    R: s.radius,
                })
            })
            .take(cap)
            .collect();
        let mut rows = sphere_rows::<f32>(&cases, passes);
        rows.extend(sphere_rows::<f64>(&cases, passes));
        out.push(Family {
            stage: "sphere",
            name: format!("{name}: its spheres"),
            description: "every pixel ray of the scene against every sphere".to_string(),
            generator: serde_json::json!({ "scene": name }),
            cases: cases.len(),
            reference: ["f64", "dd"],
            rows,
        });
    }
    if !scene.boxes.is_empty() {
        let cases: Vec<BoxCase> = rays
            .iter()
            .flat_map(|&D| {
                scene.boxes.iter().map(move |b| BoxCase {
                    o: c.eye,
                    D,
                    lo: b.min,
                    hi: b.max,
                })
            })
            .take(cap)
            .collect();
        let mut rows = box_rows::<f32>(&cases, passes);
        rows.extend(box_rows::<f64>(&cases, passes));
        out.push(Family {
            stage: "slab",
            name: format!("{name}: its boxes"),
            description: "every pixel ray of the scene against every box".to_string(),
            generator: serde_json::json!({ "scene": name }),
            cases: cases.len(),
            reference: ["f64", "dd"],
            rows,
        });
    }
    out
}

/// `x` in a table: 3 significant digits, or 0.
fn sci(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-2..1e4).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// `report.md`.
pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Speed against error\n");
    let _ = writeln!(
        md,
        "Written by `tracer report{}`: {} cases per family (seed {:#x}), the fastest of {} passes; the \
         forms on one thread, the render kernels on {}. Errors are against the same computation one \
         precision higher from the same rounded inputs (f64 for f32 rows, double-double for f64 rows). \
         `t` errors are relative (median / p99 / max) and in ulps of the row's precision (p99); \
         *surface* is the hit point's distance from the surface in units of the object's size (p99); \
         *band* counts disagreements where the precision cannot decide (not errors). \
         *ops* are arithmetic operations per test (+ − × ÷ √), counted in the source.\n",
        if report.quick { " --quick" } else { "" },
        report.cases_per_family,
        report.seed,
        report.passes,
        report.threads,
    );
    for stage in ["rays", "sphere", "slab", "render"] {
        let families: Vec<&Family> = report
            .families
            .iter()
            .filter(|f| f.stage == stage)
            .collect();
        if families.is_empty() {
            continue;
        }
        let title = match stage {
            "rays" => "Ray directions: lecture `s − e` against camera-space `D`",
            "sphere" => "Spheres: lecture, Hearn–Baker, Press, stable",
            "slab" => "Boxes: lecture slab loop against the robust form",
            _ => "The render kernels",
        };
        let _ = writeln!(md, "## {title}\n");
        for f in families {
            let _ = writeln!(
                md,
                "### {}\n\n{} ({} cases)\n",
                f.name, f.description, f.cases
            );
            match stage {
                "rays" => {
                    let _ = writeln!(
                        md,
                        "| form | precision | error, pitches: median / p99 / max | ops | M rays/s |"
                    );
                    let _ = writeln!(md, "|---|---|---|---|---|");
                }
                "render" => {
                    let _ = writeln!(
                        md,
                        "| kernel | precision | t error: median / p99 / max | false hits | false misses | band | tests/ray | Mrays/s (threads) |"
                    );
                    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
                }
                _ => {
                    let _ = writeln!(
                        md,
                        "| form | precision | t error: median / p99 / max | p99 ulps | surface p99 | false hits | false misses | band | ops | M tests/s |"
                    );
                    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
                }
            }
            for r in &f.rows {
                let ops = r
                    .ops_per_test
                    .map_or("—".to_string(), |o| format!("{:.0}", o.flops()));
                match &r.accuracy {
                    Accuracy::Angle { error_pitch: e } => {
                        let _ = writeln!(
                            md,
                            "| {} | {} | {} / {} / {} | {ops} | {:.1} |",
                            r.form,
                            r.precision,
                            sci(e.median),
                            sci(e.p99),
                            sci(e.max),
                            r.speed.mtests_per_second
                        );
                    }
                    Accuracy::Hits(a) => {
                        let t = &a.t_relative_error;
                        if stage == "render" {
                            let _ = writeln!(
                                md,
                                "| {} | {} | {} / {} / {} | {} | {} | {} | {:.2} | {:.1} ({}) |",
                                r.form,
                                r.precision,
                                sci(t.median),
                                sci(t.p99),
                                sci(t.max),
                                a.false_hits,
                                a.false_misses,
                                a.disagreements_in_band,
                                r.tests_per_ray.unwrap_or(0.0),
                                r.speed.mtests_per_second,
                                r.speed.threads
                            );
                        } else {
                            let _ = writeln!(
                                md,
                                "| {} | {} | {} / {} / {} | {} | {} | {} | {} | {} | {ops} | {:.1} |",
                                r.form,
                                r.precision,
                                sci(t.median),
                                sci(t.p99),
                                sci(t.max),
                                sci(a.t_error_ulps.p99),
                                sci(a.surface_distance.p99),
                                a.false_hits,
                                a.false_misses,
                                a.disagreements_in_band,
                                r.speed.mtests_per_second
                            );
                        }
                    }
                }
            }
            let _ = writeln!(md);
        }
    }
    md
}

/// Run `tracer report`: check the inputs, measure, write `report.md`, `report.json`,
/// `report.speed_error.svg` and `.png`. Returns the files written and the summary line.
pub fn run(config: &ReportConfig) -> Result<(Vec<PathBuf>, String)> {
    let start = Instant::now();
    let scene = match &config.scene {
        Some(path) => {
            let scene = Scene::load(Some(path))?;
            let c = &scene.camera;
            camera_frame(c.eye, c.coi, c.up)
                .map_err(|e| scene.error_at(e.field(), &e.to_string()))?;
            Some(scene)
        }
        None => None,
    };
    if config.out.exists() && !config.out.is_dir() {
        return Err(Error::Input(format!(
            "error: --out {}: exists and is not a directory",
            config.out.display()
        )));
    }
    let report = build(config, scene.as_ref());
    let (png, svg) = plot::speed_error(&report);
    let meta = Metadata {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene
            .as_ref()
            .map_or("(suites only)".to_string(), |s| s.source.name.clone()),
        stage: "report".to_string(),
        precision: "f32, f64".to_string(),
        size: scene.as_ref().map_or([0, 0], |s| s.camera.resolution),
    };
    let json = serde_json::to_value(&report).expect("the report serialises");
    let artifacts = vec![
        Artifact::text("report.md", markdown(&report)),
        Artifact::json("report.json", json),
        Artifact::text("report.speed_error.svg", svg),
        Artifact::png("report.speed_error.png", png),
    ];
    let written: Vec<PathBuf> = output::write_all(&config.out, artifacts, &meta)?
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    let line = format!(
        "tracer report → {} ({} files) in {:.1} s · {} families, {} cases each{}, {} threads",
        config.out.display(),
        written.len(),
        start.elapsed().as_secs_f64(),
        report.families.len(),
        report.cases_per_family,
        if config.quick { " (--quick)" } else { "" },
        report.threads
    );
    Ok((written, line))
}
