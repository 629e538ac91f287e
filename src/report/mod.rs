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

pub mod advice;
pub mod count;
pub mod placed;
pub mod plot;
pub mod suites;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::arch::{Element, Isa};
use crate::error::Result;
use crate::measure::{ErrorStats, FormReport, Tally};
use crate::output::{self, Artifact, Metadata};
use crate::precision::{Real, Vector3, box_error_scale, sphere_error_scale, widen};
use crate::scene::{CameraSpec, Scene};
use crate::stages::camera::{ImagePlane, camera_frame};
use crate::stages::rays::{angle_between, direction_camera, direction_lecture};
use crate::stages::render::{self, Kernel, RenderScene, bvh::Bvh};
use crate::stages::slab3d::{self, BoxAt, BoxForm, SlabRay};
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
    /// Only these stages or forms (all when empty).
    pub forms: Vec<FormName>,
}

/// A stage of the report (all its forms), or one form of it, as `--form` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormName {
    /// Both ray-direction forms.
    #[value(name = "rays")]
    Rays,
    /// The lecture's `D = s − e`.
    #[value(name = "rays.lecture")]
    RaysLecture,
    /// The camera-space `D = −d·n + x·u + y·v`.
    #[value(name = "rays.camera")]
    RaysCamera,
    /// Every sphere form.
    #[value(name = "sphere")]
    Sphere,
    /// The lecture discriminant and roots.
    #[value(name = "sphere.lecture")]
    SphereLecture,
    /// Hearn–Baker's discriminant `4a(R² − |l|²)`, `l = f − (f·D̂)D̂`.
    #[value(name = "sphere.hearn_baker")]
    SphereHearnBaker,
    /// Press's roots `q = −½(b + sign(b)√disc)`, `t0 = c'/q`, `t1 = q/a`.
    #[value(name = "sphere.press")]
    SpherePress,
    /// The stable form: Hearn–Baker's discriminant with Press's roots.
    #[value(name = "sphere.stable")]
    SphereStable,
    /// Both slab forms.
    #[value(name = "slab")]
    Slab,
    /// The lecture's division loop.
    #[value(name = "slab.lecture")]
    SlabLecture,
    /// The robust form (reciprocal, IEEE infinities, `tfar·(1 + 2γ₃)`).
    #[value(name = "slab.robust")]
    SlabRobust,
    /// Every form for objects under a transform.
    #[value(name = "transform")]
    Transform,
    /// The homogeneous `M⁻¹·(e, 1)`, then the unit shape's lecture form.
    #[value(name = "transform.lecture")]
    TransformLecture,
    /// An ellipsoid's world-space quadric `(p − c)ᵀQ(p − c) = 1`.
    #[value(name = "transform.quadric")]
    TransformQuadric,
    /// `A⁻¹(e − c)`, then the unit shape's robust form (the renderer's).
    #[value(name = "transform.robust")]
    TransformRobust,
    /// Every render kernel.
    #[value(name = "render")]
    Render,
    /// Every way to start a shadow ray, on the shadow stage's hard scenes.
    #[value(name = "shadow")]
    Shadow,
    /// The teaching loop, one ray at a time.
    #[value(name = "render.scalar")]
    RenderScalar,
    /// The SIMD packet kernel over every object.
    #[value(name = "render.packet")]
    RenderPacket,
    /// The SIMD packet kernel with the BVH.
    #[value(name = "render.bvh")]
    RenderBvh,
}

impl FormName {
    /// The name on the command line and in `report.json`: `stage`, or `stage.form` as
    /// in [`Row::id`].
    pub fn id(self) -> &'static str {
        match self {
            FormName::Rays => "rays",
            FormName::RaysLecture => "rays.lecture",
            FormName::RaysCamera => "rays.camera",
            FormName::Sphere => "sphere",
            FormName::SphereLecture => "sphere.lecture",
            FormName::SphereHearnBaker => "sphere.hearn_baker",
            FormName::SpherePress => "sphere.press",
            FormName::SphereStable => "sphere.stable",
            FormName::Slab => "slab",
            FormName::SlabLecture => "slab.lecture",
            FormName::SlabRobust => "slab.robust",
            FormName::Transform => "transform",
            FormName::TransformLecture => "transform.lecture",
            FormName::TransformQuadric => "transform.quadric",
            FormName::TransformRobust => "transform.robust",
            FormName::Render => "render",
            FormName::Shadow => "shadow",
            FormName::RenderScalar => "render.scalar",
            FormName::RenderPacket => "render.packet",
            FormName::RenderBvh => "render.bvh",
        }
    }

    /// Whether this name selects the row `id` (`sphere` selects `sphere.stable`).
    pub fn selects(self, id: &str) -> bool {
        let me = self.id();
        id == me
            || id
                .strip_prefix(me)
                .is_some_and(|rest| rest.starts_with('.'))
    }
}

/// Whether `forms` (empty: everything) selects the row `id`, or with `id` a stage, any
/// form of it.
fn selected(forms: &[FormName], id: &str) -> bool {
    forms.is_empty()
        || forms
            .iter()
            .any(|f| f.selects(id) || f.id().split('.').next() == Some(id))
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
    /// A way to start a shadow ray, judged on (pixel, light) pairs
    /// ([`crate::stages::shadow`]).
    Shadow {
        /// Pairs judged against the reference.
        judged: u64,
        /// Lit pairs the method found in shadow.
        acne: u64,
        /// Shadowed pairs the method found lit.
        leaks: u64,
    },
}

impl Accuracy {
    /// The error the plot puts on its x axis: the p99 relative `t` error, or the p99
    /// angular error in pitches.
    pub fn headline(&self) -> f64 {
        match self {
            Accuracy::Hits(r) => r.t_relative_error.p99,
            Accuracy::Angle { error_pitch } => error_pitch.p99,
            // The share of pairs decided wrong.
            Accuracy::Shadow {
                judged,
                acne,
                leaks,
            } => (acne + leaks) as f64 / (*judged).max(1) as f64,
        }
    }

    /// False hits plus false misses (0 for ray directions).
    pub fn wrong_verdicts(&self) -> u64 {
        match self {
            Accuracy::Hits(r) => r.false_hits + r.false_misses,
            Accuracy::Angle { .. } => 0,
            Accuracy::Shadow { acne, leaks, .. } => acne + leaks,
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
    /// For the BVH row: the seconds of building the BVH, once per render (not in
    /// `seconds`, which is the trace alone).
    pub setup_seconds: Option<f64>,
}

/// One form at one precision on one family.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// `stage.form`, as `--form` names it (`sphere.stable`, `render.bvh`).
    pub id: String,
    /// The form, as the tables print it.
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
    /// For a fast render kernel measured beside the teaching loop: whether its hits are
    /// the teaching loop's, bit for bit (then its error is the teaching loop's, not
    /// measured again).
    pub identical_to_teaching_loop: Option<bool>,
    /// For the `f32` sphere and slab rows: the measured relative `t` error of each hit
    /// outside the band divided by the scale of `--precision auto`'s a-priori bound,
    /// `ε·(|e| + |c| + |c − e| + R)/d` ([`crate::precision::f32_error_scale`]) — the
    /// constant `K` the bound needs on these cases (it assumes [`AUTO_K`]).
    ///
    /// [`AUTO_K`]: crate::precision::AUTO_K
    pub bound_ratio: Option<ErrorStats>,
    /// For the transform rows: the angle in degrees between the form's normal at its hit
    /// and the reference's at the reference's hit, where both hit outside the band.
    pub normal_degrees: Option<ErrorStats>,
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
    /// The family is the user's scene (`--scene`), not a suite.
    pub of_scene: bool,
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
    /// The least duration of a pass: the work is repeated to fill it ([`Timing`]).
    pub min_pass_seconds: f64,
    /// Threads of the render kernels (the forms run on one).
    pub threads: usize,
    /// With `--scene`: the scene, and the precision `--precision auto` chooses for it.
    pub scene_choice: Option<SceneChoice>,
    /// The families, stage by stage.
    pub families: Vec<Family>,
}

/// The user's scene and what `--precision auto` makes of it.
#[derive(Clone, Debug, Serialize)]
pub struct SceneChoice {
    /// The scene's name (its path).
    pub scene: String,
    /// The choice and its reason.
    pub chosen: crate::precision::Chosen,
}

/// How forms are timed: the fastest of `passes` passes, each repeating the work until
/// it has run for at least `min_pass` seconds. A pass of one family is a millisecond or
/// two; repeated to 20 ms it is long against the clock's resolution and a scheduler's
/// time slice, so the fastest pass is the work's own speed.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    /// Passes; the fastest is kept.
    pub passes: usize,
    /// The least duration of a pass, in seconds.
    pub min_pass: f64,
}

impl Timing {
    /// Seconds per run of `work` (which returns a value to keep the work alive).
    fn time(self, mut work: impl FnMut() -> f64) -> f64 {
        let mut sink = 0.0;
        let mut best = f64::INFINITY;
        for _ in 0..self.passes.max(1) {
            let start = Instant::now();
            let mut runs = 0u32;
            loop {
                sink += work();
                runs += 1;
                let elapsed = start.elapsed().as_secs_f64();
                if elapsed >= self.min_pass {
                    best = best.min(elapsed / f64::from(runs));
                    break;
                }
            }
        }
        std::hint::black_box(sink);
        best
    }
}

fn speed(tests: u64, seconds: f64, threads: usize) -> Speed {
    Speed {
        tests,
        seconds,
        mtests_per_second: tests as f64 / seconds.max(1e-12) / 1e6,
        threads,
        setup_seconds: None,
    }
}

/// A ray and a sphere at precision `T`.
type SphereInput<T> = (<T as Real>::V3, <T as Real>::V3, SphereAt<T>);

/// Seconds per pass of `solve` over `cases`. `solve` is a function item or closure, not a
/// pointer, so each form is compiled into its own loop, as a renderer would inline it.
fn time_sphere<T: Real>(
    timing: Timing,
    cases: &[SphereInput<T>],
    solve: impl Fn(T::V3, T::V3, T::V3, T, T) -> sphere::SphereSolve<T>,
) -> f64 {
    timing.time(|| {
        cases
            .iter()
            .map(|(e, D, s)| {
                solve(*e, *D, s.center, s.radius, T::ZERO)
                    .t
                    .map_or(0.0, T::to_f64)
            })
            .sum()
    })
}

/// The sphere forms at precision `T` on one family.
fn sphere_rows<T: Real>(cases: &[SphereCase], timing: Timing, forms: &[FormName]) -> Vec<Row> {
    let rounded: Vec<SphereInput<T>> = cases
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
    let mut ratios: [Vec<f64>; 4] = Default::default();
    for ((e, D, s), case) in rounded.iter().zip(cases) {
        let m = sphere::measure_ray(std::slice::from_ref(s), &[s.widen()], *e, *D);
        let scale = sphere_error_scale(case.e, case.c, case.R);
        for ((tally, judged), ratio) in tallies.iter_mut().zip(&m.judged).zip(&mut ratios) {
            tally.add(judged);
            if let (Some((rel, _)), false) = (judged.t, m.in_band) {
                ratio.push(rel / scale);
            }
        }
    }
    SphereForm::ALL
        .iter()
        .zip(tallies)
        .zip(ratios)
        .filter(|((form, _), _)| selected(forms, &format!("sphere.{}", form.name())))
        .map(|((&form, tally), ratio)| {
            let seconds = match form {
                SphereForm::Lecture => time_sphere(timing, &rounded, sphere::sphere_lecture::<T>),
                SphereForm::HearnBaker => {
                    time_sphere(timing, &rounded, sphere::sphere_hearn_baker::<T>)
                }
                SphereForm::Press => time_sphere(timing, &rounded, sphere::sphere_press::<T>),
                SphereForm::Stable => time_sphere(timing, &rounded, sphere::sphere_stable::<T>),
            };
            Row {
                id: format!("sphere.{}", form.name()),
                form: form.name().to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Hits(tally.report()),
                speed: speed(cases.len() as u64, seconds, 1),
                ops_per_test: Some(solve_counted(form, cases)),
                tests_per_ray: None,
                identical_to_teaching_loop: None,
                bound_ratio: (T::NAME == "f32").then(|| ErrorStats::of(&ratio)),
                normal_degrees: None,
            }
        })
        .collect()
}

/// The operations per test of a sphere form over the cases, counted on the same source
/// run in `f64` arithmetic (a branch that goes another way in `f32` may count a few
/// operations differently).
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

/// A ray and a box at precision `T`.
type BoxInput<T> = (<T as Real>::V3, <T as Real>::V3, BoxAt<T>);

/// Seconds per pass of `test` over `cases` (monomorphic, as [`time_sphere`]).
fn time_box<T: Real>(
    timing: Timing,
    cases: &[BoxInput<T>],
    test: impl Fn(T::V3, T::V3, &BoxAt<T>) -> crate::stages::slab2d::Slabs<T, 3>,
) -> f64 {
    timing.time(|| {
        cases
            .iter()
            .map(|(o, D, b)| test(*o, *D, b).t.map_or(0.0, T::to_f64))
            .sum()
    })
}

/// The slab forms at precision `T` on one family.
fn box_rows<T: Real>(cases: &[BoxCase], timing: Timing, forms: &[FormName]) -> Vec<Row> {
    let rounded: Vec<BoxInput<T>> = cases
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
    let mut ratios: [Vec<f64>; 2] = Default::default();
    for ((o, D, b), case) in rounded.iter().zip(cases) {
        let (judged, in_band) = slab3d::measure_ray(std::slice::from_ref(b), &[b.widen()], *o, *D);
        let scale = box_error_scale(case.o, case.lo, case.hi);
        for ((tally, judged), ratio) in tallies.iter_mut().zip(&judged).zip(&mut ratios) {
            tally.add(judged);
            if let (Some((rel, _)), false) = (judged.t, in_band) {
                ratio.push(rel / scale);
            }
        }
    }
    BoxForm::ALL
        .iter()
        .zip(tallies)
        .zip(ratios)
        .filter(|((form, _), _)| selected(forms, &format!("slab.{}", form.name())))
        .map(|((&form, tally), ratio)| {
            let seconds = match form {
                BoxForm::Lecture => time_box(timing, &rounded, |o, D, b: &BoxAt<T>| {
                    slab3d::box_lecture(o, D, b.min, b.max)
                }),
                BoxForm::Robust => time_box(timing, &rounded, |o, D, b: &BoxAt<T>| {
                    slab3d::box_robust(&SlabRay::new(o, D), b.min, b.max)
                }),
            };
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
                id: format!("slab.{}", form.name()),
                form: form.name().to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Hits(tally.report()),
                speed: speed(cases.len() as u64, seconds, 1),
                ops_per_test: Some(ops),
                tests_per_ray: None,
                identical_to_teaching_loop: None,
                bound_ratio: (T::NAME == "f32").then(|| ErrorStats::of(&ratio)),
                normal_degrees: None,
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
        pixel_at: crate::scene::PixelAt::Center,
    }
}

/// A camera's image plane, its angular pixel pitch, and the pixels to trace.
type PlaneCase<'a, T> = (ImagePlane<T>, f64, &'a [(u32, u32)]);

/// Seconds per pass of the ray form `form` over every pixel of `planes` (monomorphic,
/// as [`time_sphere`]; the whole direction is kept alive, not one component).
fn time_rays<T: Real>(
    timing: Timing,
    planes: &[PlaneCase<T>],
    form: impl Fn(&ImagePlane<T>, u32, u32) -> T::V3,
) -> f64 {
    timing.time(|| {
        let mut acc = 0.0;
        for (plane, _, pixels) in planes {
            for &(i, j) in *pixels {
                acc += std::hint::black_box(form(plane, i, j)).axis(0).to_f64();
            }
        }
        acc
    })
}

/// The ray forms at precision `T` on one family.
fn ray_rows<T: Real>(cases: &[RayCase], timing: Timing, forms: &[FormName]) -> Vec<Row> {
    let planes: Vec<PlaneCase<T>> = cases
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
    let all: [(&str, Form<T>, Form<Counted>); 2] = [
        (
            "lecture",
            direction_lecture::<T>,
            direction_lecture::<Counted>,
        ),
        ("camera", direction_camera::<T>, direction_camera::<Counted>),
    ];
    all.iter()
        .filter(|f| selected(forms, &format!("rays.{}", f.0)))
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
            let seconds = if name == "lecture" {
                time_rays(timing, &planes, direction_lecture::<T>)
            } else {
                time_rays(timing, &planes, direction_camera::<T>)
            };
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
                id: format!("rays.{name}"),
                form: name.to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Angle {
                    error_pitch: ErrorStats::of(&errors),
                },
                speed: speed(rays as u64, seconds, 1),
                ops_per_test: Some(ops),
                tests_per_ray: None,
                identical_to_teaching_loop: None,
                bound_ratio: None,
                normal_degrees: None,
            }
        })
        .collect()
}

/// The render kernels at precision `T` on `scene`.
fn render_rows<T: Element>(scene: &Scene, timing: Timing, forms: &[FormName]) -> Vec<Row> {
    let c = &scene.camera;
    let Ok(frame) = camera_frame(c.eye, c.coi, c.up) else {
        return Vec::new();
    };
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(scene);
    let isa = Isa::fastest();
    let kernels = [
        (
            "scalar",
            "teaching loop (scalar)".to_string(),
            Kernel::Scalar,
            false,
        ),
        (
            "packet",
            format!("packet {isa}"),
            Kernel::Packet(isa),
            false,
        ),
        (
            "bvh",
            format!("packet {isa} + BVH"),
            Kernel::Packet(isa),
            true,
        ),
    ];
    let rays = u64::from(plane.X) * u64::from(plane.Y);
    // The teaching loop's hits and measured error: a kernel with the very same hits has
    // the very same error, so it is not measured again (on a scene of 10⁵ objects the
    // error sample is most of a row's time); any other kernel is measured itself.
    let mut teaching: Option<(render::Hits<T>, render::RenderError)> = None;
    kernels
        .into_iter()
        .filter(|k| selected(forms, &format!("render.{}", k.0)))
        .map(|(id, name, kernel, use_bvh)| {
            let build = Instant::now();
            let bvh = use_bvh.then(|| Bvh::build(&rs, plane.e));
            let build_seconds = build.elapsed().as_secs_f64();
            let mut hits = render::Hits::new(plane.X, plane.Y);
            let mut cost = render::TraceCost::default();
            let seconds = timing.time(|| {
                cost = render::trace_into(&mut hits, &rs, &plane, kernel, bvh.as_ref(), &|| ());
                0.0
            });
            let (error, identical) = match &teaching {
                Some((t_hits, t_error)) if t_hits.identical(&hits) => (t_error.clone(), Some(true)),
                Some(_) => (
                    render::measure_error(&rs, &plane, &hits, bvh.as_ref()),
                    Some(false),
                ),
                None => (
                    render::measure_error(&rs, &plane, &hits, bvh.as_ref()),
                    None,
                ),
            };
            if kernel == Kernel::Scalar {
                teaching = Some((hits, error.clone()));
            }
            Row {
                id: format!("render.{id}"),
                form: name,
                precision: T::NAME,
                accuracy: Accuracy::Hits(error.accuracy),
                speed: Speed {
                    setup_seconds: use_bvh.then_some(build_seconds),
                    ..speed(rays, seconds, rayon::current_num_threads())
                },
                ops_per_test: None,
                tests_per_ray: Some(cost.tests_per_ray()),
                identical_to_teaching_loop: identical,
                bound_ratio: None,
                normal_degrees: None,
            }
        })
        .collect()
}

/// Each way to start a shadow ray at precision `T` on one of the shadow stage's hard
/// scenes: its acne and leaks over the judged pairs, and the speed of its shadow rays
/// (every hit's, towards every light, on one thread; the primary rays are not timed).
fn shadow_rows<T: Element>(h: &crate::stages::shadow::HardScene, timing: Timing) -> Vec<Row> {
    use crate::stages::shadow::{Method, judge_hard, send_all};
    let judged = judge_hard::<T>(h);
    Method::ALL
        .iter()
        .map(|&m| {
            let c = judged.counts.of(m);
            let mut sent = 0;
            let seconds = timing.time(|| {
                let (n, blocked) = send_all(&judged, m);
                sent = n;
                blocked as f64
            });
            Row {
                id: format!("shadow.{}", m.id()),
                form: m.label().to_string(),
                precision: T::NAME,
                accuracy: Accuracy::Shadow {
                    judged: judged.counts.judged,
                    acne: c.acne,
                    leaks: c.leaks,
                },
                speed: speed(sent, seconds, 1),
                ops_per_test: None,
                tests_per_ray: None,
                identical_to_teaching_loop: None,
                bound_ratio: None,
                normal_degrees: None,
            }
        })
        .collect()
}

/// Cases per family at the defaults, and with `--quick`.
pub const CASES: usize = 100_000;
/// Cases per family with `--quick`.
pub const CASES_QUICK: usize = 2000;

/// The render kernels' budget of teaching-loop ray–object tests per pass: the scene is
/// traced at a size (aspect kept) with at most this many pixels × objects, and at most
/// 2²⁰ pixels, so a huge scene or resolution keeps the report to seconds and its memory
/// to a few tens of MB (12 B per pixel, [`render::Hits`]).
const RENDER_TEST_BUDGET: f64 = (1u64 << 26) as f64;
/// [`RENDER_TEST_BUDGET`] with `--quick` (and at most 320 × 240 pixels).
const RENDER_TEST_BUDGET_QUICK: f64 = (1u64 << 22) as f64;

/// The size the render kernels are measured at: the scene's own, scaled down (aspect
/// kept) to at most `max_pixels`.
fn render_size([x, y]: [u32; 2], max_pixels: f64) -> [u32; 2] {
    let scale = (f64::from(x) * f64::from(y) / max_pixels).sqrt().max(1.0);
    let fit = |side: u32, other: u32| {
        let side = (f64::from(side) / scale).floor().max(1.0);
        // A side that cannot shrink below one pixel gives its share to the other.
        let other = (f64::from(other) / scale)
            .floor()
            .max(1.0)
            .min((max_pixels / side).floor().max(1.0));
        [side as u32, other as u32]
    };
    if x <= y {
        fit(x, y)
    } else {
        let [b, a] = fit(y, x);
        [a, b]
    }
}

/// Measure everything `config.forms` selects (everything when it is empty).
pub fn build(config: &ReportConfig, scene: Option<&Scene>) -> Report {
    let n = if config.quick { CASES_QUICK } else { CASES };
    let timing = if config.quick {
        Timing {
            passes: 2,
            min_pass: 0.002,
        }
    } else {
        Timing {
            passes: 5,
            min_pass: 0.02,
        }
    };
    let forms = config.forms.as_slice();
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
            of_scene: false,
        }
    }
    if selected(forms, "rays") {
        for s in suites::ray_suites(n) {
            let mut rows = ray_rows::<f32>(&s.cases, timing, forms);
            rows.extend(ray_rows::<f64>(&s.cases, timing, forms));
            let mut f = family("rays", &s, rows);
            f.cases = s.cases.iter().map(|c| c.pixels.len()).sum();
            families.push(f);
        }
    }
    if selected(forms, "sphere") {
        for s in suites::sphere_suites(n) {
            let mut rows = sphere_rows::<f32>(&s.cases, timing, forms);
            rows.extend(sphere_rows::<f64>(&s.cases, timing, forms));
            families.push(family("sphere", &s, rows));
        }
    }
    if selected(forms, "slab") {
        for s in suites::box_suites(n) {
            let mut rows = box_rows::<f32>(&s.cases, timing, forms);
            rows.extend(box_rows::<f64>(&s.cases, timing, forms));
            families.push(family("slab", &s, rows));
        }
    }
    if selected(forms, "transform") {
        for s in placed::placed_suites(n) {
            let mut rows = placed::placed_rows::<f32>(&s.cases, timing, forms);
            rows.extend(placed::placed_rows::<f64>(&s.cases, timing, forms));
            families.push(family("transform", &s, rows));
        }
    }
    // The render kernels on a whole scene, and the forms on that scene's own rays.
    if selected(forms, "render") {
        let mut render_scene = match scene {
            Some(s) => s.clone(),
            None => Scene::load(None).expect("the embedded scene parses"),
        };
        let (budget, most) = if config.quick {
            (RENDER_TEST_BUDGET_QUICK, 320.0 * 240.0)
        } else {
            (RENDER_TEST_BUDGET, (1u64 << 20) as f64)
        };
        let objects = render_scene.object_count();
        let max_pixels = (budget / objects.max(1) as f64).clamp(64.0, most);
        let size = render_size(render_scene.camera.resolution, max_pixels);
        render_scene
            .set_resolution(size)
            .expect("a smaller size is valid");
        let [x, y] = size;
        let mut rows = render_rows::<f32>(&render_scene, timing, forms);
        rows.extend(render_rows::<f64>(&render_scene, timing, forms));
        let sample = render::error_sample_size(u64::from(x) * u64::from(y), objects);
        families.push(Family {
            stage: "render",
            name: format!("render kernels: {}", render_scene.source.name),
            description: format!(
                "the whole closest-hit loop on every pixel of {} at {x}×{y} ({}; speed over every pixel, error on a sample of {sample} of them)",
                render_scene.source.name,
                output::count(objects, "object", "objects"),
            ),
            generator: serde_json::json!({ "scene": render_scene.source.name, "size": [x, y] }),
            cases: x as usize * y as usize,
            reference: ["f64", "dd"],
            rows,
            of_scene: scene.is_some(),
        });
    }
    if selected(forms, "shadow") {
        for h in crate::stages::shadow::hard_scenes() {
            let mut rows = shadow_rows::<f32>(&h, timing);
            rows.extend(shadow_rows::<f64>(&h, timing));
            families.push(Family {
                stage: "shadow",
                name: format!("shadow: {}", h.name),
                description: h.description.clone(),
                generator: serde_json::json!({
                    "scene": h.name,
                    "size": [crate::stages::shadow::HARD_SIZE, crate::stages::shadow::HARD_SIZE],
                }),
                cases: rows.first().map_or(0, |r| match r.accuracy {
                    Accuracy::Shadow { judged, .. } => judged as usize,
                    _ => 0,
                }),
                reference: ["f64", "dd"],
                rows,
                of_scene: false,
            });
        }
    }
    if let Some(scene) = scene {
        let cap = if config.quick { 1 << 14 } else { 1 << 20 };
        families.extend(scene_families(scene, timing, forms, cap));
    }
    for f in &mut families {
        f.rows.retain(|r| selected(forms, &r.id));
    }
    families.retain(|f| !f.rows.is_empty());
    Report {
        quick: config.quick,
        cases_per_family: n,
        seed: suites::SEED,
        passes: timing.passes,
        min_pass_seconds: timing.min_pass,
        threads: rayon::current_num_threads(),
        scene_choice: scene.map(|s| SceneChoice {
            scene: s.source.name.clone(),
            chosen: crate::precision::Precision::choose(s),
        }),
        families,
    }
}

/// The forms on a user's scene: its own primary rays against its own spheres and boxes,
/// every pixel up to `cap` (evenly spread beyond), and at most `cap` (ray, object) pairs.
fn scene_families(scene: &Scene, timing: Timing, forms: &[FormName], cap: usize) -> Vec<Family> {
    let c = &scene.camera;
    let Ok(frame) = camera_frame(c.eye, c.coi, c.up) else {
        return Vec::new();
    };
    let plane = ImagePlane::<f64>::new(c, &frame);
    let [x, y] = c.resolution;
    let total = u64::from(x) * u64::from(y);
    let take = total.min(cap as u64);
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
    if selected(forms, "rays") {
        let mut rows = ray_rows::<f32>(std::slice::from_ref(&ray_case), timing, forms);
        rows.extend(ray_rows::<f64>(
            std::slice::from_ref(&ray_case),
            timing,
            forms,
        ));
        out.push(Family {
            stage: "rays",
            name: format!("{name}: its rays"),
            description: format!("the scene's own pixels ({} of {total})", pixels.len()),
            generator: serde_json::json!({ "scene": name }),
            cases: pixels.len(),
            reference: ["f64", "dd"],
            rows,
            of_scene: true,
        });
    }
    // Every (pixel ray, object) pair of the scene, rays from the f64 camera.
    let rays: Vec<glam::DVec3> = pixels
        .iter()
        .map(|&(i, j)| direction_camera(&plane, i, j))
        .collect();
    // At most `cap` (ray, object) pairs: every object against evenly spread rays.
    let spread = |objects: usize| -> Vec<glam::DVec3> {
        let keep = (cap / objects.max(1)).clamp(1, rays.len());
        (0..keep).map(|k| rays[k * rays.len() / keep]).collect()
    };
    if !scene.spheres.is_empty() && selected(forms, "sphere") {
        let cases: Vec<SphereCase> = spread(scene.spheres.len())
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
        let mut rows = sphere_rows::<f32>(&cases, timing, forms);
        rows.extend(sphere_rows::<f64>(&cases, timing, forms));
        out.push(Family {
            stage: "sphere",
            name: format!("{name}: its spheres"),
            description: format!(
                "{} of the scene's pixel rays, evenly spread, against every sphere",
                cases.len() / scene.spheres.len().min(cap)
            ),
            generator: serde_json::json!({ "scene": name }),
            cases: cases.len(),
            reference: ["f64", "dd"],
            rows,
            of_scene: true,
        });
    }
    if !scene.boxes.is_empty() && selected(forms, "slab") {
        let cases: Vec<BoxCase> = spread(scene.boxes.len())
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
        let mut rows = box_rows::<f32>(&cases, timing, forms);
        rows.extend(box_rows::<f64>(&cases, timing, forms));
        out.push(Family {
            stage: "slab",
            name: format!("{name}: its boxes"),
            description: format!(
                "{} of the scene's pixel rays, evenly spread, against every box",
                cases.len() / scene.boxes.len().min(cap)
            ),
            generator: serde_json::json!({ "scene": name }),
            cases: cases.len(),
            reference: ["f64", "dd"],
            rows,
            of_scene: true,
        });
    }
    out
}

/// Text for a Markdown table cell: a `|` would end the cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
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

/// One family's table (and its heading) in `report.md`.
fn family_table(md: &mut String, f: &Family, quick: bool) {
    let _ = writeln!(
        md,
        "### {}\n\n{} ({} cases)\n",
        f.name, f.description, f.cases
    );
    let header = match f.stage {
        "rays" => {
            "| form | precision | error, pitches: median / p99 / max | ops | M rays/s |\n|---|---|---|---|---|"
        }
        "shadow" => {
            "| method | precision | pairs judged | acne | leaks | M shadow rays/s |\n|---|---|---|---|---|---|"
        }
        "render" => {
            "| kernel | precision | t error: median / p99 / max | false hits | false misses | band (misses) | tests/ray | Mrays/s (threads) | BVH build, ms |\n|---|---|---|---|---|---|---|---|---|"
        }
        _ => {
            "| form | precision | t error: median / p99 / max | p99 ulps | surface p99 | false hits | false misses | band (misses) | ops | M tests/s |\n|---|---|---|---|---|---|---|---|---|---|"
        }
    };
    // Under --quick the speeds are noise: their column says so.
    let header = if quick {
        header
            .replace("| M rays/s |", "| M rays/s (indicative) |")
            .replace("| M tests/s |", "| M tests/s (indicative) |")
            .replace("| M shadow rays/s |", "| M shadow rays/s (indicative) |")
            .replace("| Mrays/s (threads) |", "| Mrays/s (threads, indicative) |")
    } else {
        header.to_string()
    };
    let _ = writeln!(md, "{header}");
    for r in &f.rows {
        let ops = r
            .ops_per_test
            .map_or("—".to_string(), |o| format!("{:.0}", o.flops()));
        let cells = match &r.accuracy {
            Accuracy::Shadow {
                judged,
                acne,
                leaks,
            } => format!(
                "{judged} | {acne} | {leaks} | {:.1}",
                r.speed.mtests_per_second
            ),
            Accuracy::Angle { error_pitch: e } => format!(
                "{} / {} / {} | {ops} | {:.1}",
                sci(e.median),
                sci(e.p99),
                sci(e.max),
                r.speed.mtests_per_second
            ),
            Accuracy::Hits(a) => {
                let t = &a.t_relative_error;
                let verdicts = format!(
                    "{} | {} | {} ({})",
                    a.false_hits, a.false_misses, a.disagreements_in_band, a.misses_in_band
                );
                let errors = format!("{} / {} / {}", sci(t.median), sci(t.p99), sci(t.max));
                if f.stage == "render" {
                    format!(
                        "{errors} | {verdicts} | {:.2} | {:.1} ({}) | {}",
                        r.tests_per_ray.unwrap_or(0.0),
                        r.speed.mtests_per_second,
                        r.speed.threads,
                        r.speed
                            .setup_seconds
                            .map_or("—".to_string(), |s| format!("{:.3}", s * 1e3))
                    )
                } else {
                    format!(
                        "{errors} | {} | {} | {verdicts} | {ops} | {:.1}",
                        sci(a.t_error_ulps.p99),
                        sci(a.surface_distance.p99),
                        r.speed.mtests_per_second
                    )
                }
            }
        };
        let _ = writeln!(md, "| {} | {} | {cells} |", cell(&r.form), r.precision);
    }
    let _ = writeln!(md);
}

/// `report.md`: the user's scene first (with `--scene`), then the suites stage by stage.
pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Speed against error\n");
    // The conclusions first: one line a family, by the rule of `advice`.
    let _ = writeln!(
        md,
        "## What to use\n\nFor each family, the form and precision to use: of the forms with no false \
         hit or miss and a p99 error within budget (1/16 of a pixel pitch for ray directions, 1e-4 \
         relative for t, the tolerance a grader allows), f32 when one is there, else f64, and of \
         those the fewest operations (the render kernels: the fewest intersection tests a ray). \
         Counted, not timed: the choice is the same on every machine.\n"
    );
    let scene_first = report
        .families
        .iter()
        .filter(|f| f.of_scene)
        .chain(report.families.iter().filter(|f| !f.of_scene));
    for f in scene_first {
        let _ = writeln!(md, "- {}", advice::conclusion(f));
    }
    let _ = writeln!(md);
    if report.quick {
        let _ = writeln!(
            md,
            "**Speeds are indicative only**: under `--quick` each form is timed in {} passes of {} ms \
             on {} cases, too short to rank forms whose speeds are close; run `tracer report` \
             without `--quick` to measure them.\n",
            report.passes,
            report.min_pass_seconds * 1e3,
            report.cases_per_family
        );
    }
    let _ = writeln!(md, "## How it was measured\n");
    let _ = writeln!(
        md,
        "Written by `tracer report{}`: {} cases per family (seed {:#x}), the fastest of {} passes; the \
         forms on one thread, the render kernels on {}. Errors are against the same computation one \
         precision higher from the same rounded inputs (f64 for f32 rows, double-double for f64 rows). \
         `t` errors are relative (median / p99 / max) and in ulps of the row's precision (p99); \
         *surface* is the hit point's distance from the surface in units of the object's size (p99); \
         *band* counts disagreements where the row's precision cannot decide (not errors), and in \
         brackets the misses among them. *ops* are arithmetic operations per test (+ − × ÷ √), \
         counted in the source.\n",
        if report.quick { " --quick" } else { "" },
        report.cases_per_family,
        report.seed,
        report.passes,
        report.threads,
    );
    const STAGES: [&str; 6] = ["rays", "sphere", "slab", "transform", "render", "shadow"];
    if let Some(choice) = &report.scene_choice {
        let _ = writeln!(md, "## Your scene: {}\n", choice.scene);
        let _ = writeln!(
            md,
            "`--precision auto` chooses **{}** for it: {}.\n",
            choice.chosen.precision.name(),
            choice.chosen.reason
        );
        for stage in STAGES {
            for f in report
                .families
                .iter()
                .filter(|f| f.of_scene && f.stage == stage)
            {
                family_table(&mut md, f, report.quick);
            }
        }
    }
    for stage in STAGES {
        let mut families = report
            .families
            .iter()
            .filter(|f| !f.of_scene && f.stage == stage)
            .peekable();
        if families.peek().is_none() {
            continue;
        }
        let title = match stage {
            "rays" => "Ray directions: lecture `s − e` against camera-space `D`",
            "sphere" => "Spheres: lecture, Hearn–Baker, Press, stable",
            "slab" => "Boxes: lecture slab loop against the robust form",
            "transform" => "Objects under a transform: lecture, quadric, robust",
            "shadow" => {
                "Shadow rays: no offset, fixed epsilons, integer ulps and the derived offset"
            }
            _ => "The render kernels",
        };
        let _ = writeln!(md, "## {title}\n");
        for f in families {
            family_table(&mut md, f, report.quick);
        }
    }
    let bound_rows: Vec<(&Family, &Row, &ErrorStats)> = report
        .families
        .iter()
        .flat_map(|f| f.rows.iter().map(move |r| (f, r)))
        .filter(|(_, r)| r.id == "sphere.stable" || r.id == "slab.robust")
        .filter_map(|(f, r)| Some((f, r, r.bound_ratio.as_ref()?)))
        .filter(|(_, _, b)| b.count > 0)
        .collect();
    if !bound_rows.is_empty() {
        let _ = writeln!(
            md,
            "## The bound behind `--precision auto`\n\n\
             For the forms the renderer uses, in `f32`: each hit's relative `t` error (outside the \
             band) divided by `ε·(|e| + |c| + |c − e| + R)/d`, the scale of the a-priori bound \
             that `--precision auto` multiplies by K = {}.\n\n\
             | family | form | hits | median | p99 | max |\n|---|---|---|---|---|---|",
            crate::precision::AUTO_K
        );
        for (f, r, b) in bound_rows {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} |",
                cell(&f.name),
                cell(&r.form),
                b.count,
                sci(b.median),
                sci(b.p99),
                sci(b.max)
            );
        }
        let _ = writeln!(md);
    }
    let normal_rows: Vec<(&Family, &Row, &ErrorStats)> = report
        .families
        .iter()
        .flat_map(|f| f.rows.iter().map(move |r| (f, r)))
        .filter_map(|(f, r)| Some((f, r, r.normal_degrees.as_ref()?)))
        .filter(|(_, _, n)| n.count > 0)
        .collect();
    if !normal_rows.is_empty() {
        let _ = writeln!(
            md,
            "## The normal of a placed object\n\n\
             The angle, in degrees, between each form's normal at its own hit and the \
             reference's at the reference's hit, where both hit outside the band. The lecture \
             and robust forms take the unit shape's normal at their hit back by `A⁻ᵀ`; the \
             quadric's is its gradient `Q(p − c)`.\n\n\
             | family | form | precision | hits | median | p99 | max |\n|---|---|---|---|---|---|---|"
        );
        for (f, r, n) in normal_rows {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} |",
                cell(&f.name),
                cell(&r.form),
                r.precision,
                n.count,
                sci(n.median),
                sci(n.p99),
                sci(n.max)
            );
        }
        let _ = writeln!(md);
    }
    md
}

/// Run `tracer report`: check the inputs, measure, write `report.md`, `report.json`,
/// `report.speed_error.svg` and `.png`. Returns the files written and the summary line.
pub fn run(config: &ReportConfig) -> Result<(Vec<PathBuf>, String)> {
    let start = Instant::now();
    // Loading checks the camera frame too, with the scene's other errors.
    let scene = config
        .scene
        .as_deref()
        .map(|path| Scene::load(Some(path)))
        .transpose()?;
    crate::output::check_out_dir(&config.out)?;
    if let Some(scene) = &config.scene {
        crate::output::check_inputs_kept(&config.out, &[("--scene", scene)], &["report."], &[])?;
    }
    let stale = output::temporaries::remove_stale(&config.out);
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
        "tracer report → {} ({}) in {:.1} s · {} families, {} cases each{}, {}",
        crate::scene::printable_path(&config.out),
        output::count(written.len(), "file", "files"),
        start.elapsed().as_secs_f64(),
        report.families.len(),
        report.cases_per_family,
        if config.quick { " (--quick)" } else { "" },
        output::count(report.threads, "thread", "threads")
    ) + &stale.note();
    Ok((written, line))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum as _;

    #[test]
    fn form_ids_are_the_command_line_names() {
        for v in FormName::value_variants() {
            assert_eq!(v.to_possible_value().unwrap().get_name(), v.id());
        }
    }

    #[test]
    fn render_size_keeps_the_aspect_and_the_budget() {
        assert_eq!(render_size([640, 480], 1e9), [640, 480]);
        let [x, y] = render_size([16384, 2048], (1u64 << 20) as f64);
        assert!(x * y <= 1 << 20 && (f64::from(x) / f64::from(y) - 8.0).abs() < 0.01);
        assert_eq!(render_size([1, 16384], 4096.0), [1, 4096]);
    }
}
