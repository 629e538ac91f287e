//! The `--pixel I,J` trace: every lecture quantity of one pixel's ray, in the lecture's
//! symbols and order, as text (for students) or as one JSON object (for autograders,
//! the README documents its keys).
//!
//! Values are printed at the run's precision with the shortest digits that round-trip
//! (`0.1` for the `f32` nearest to 0.1), so a student's own computation at that
//! precision can be compared digit for digit. The camera frame is computed in `f64` and
//! shown rounded to the run's precision, as the ray uses it. Non-finite numbers are
//! written as the strings `"inf"`, `"-inf"` (and `"nan"`, which no accepted input
//! produces).
#![allow(non_snake_case)] // lecture symbols

use std::fmt::Write as _;

use serde::{Serialize, Serializer};

use crate::precision::{Real, Vector3};
use crate::scene::{PixelAt, Scene, Shading};
use crate::stages::camera::{Frame, ImagePlane};
use crate::stages::slab2d::Interval;
use crate::stages::slab3d;
use crate::stages::sphere::{self, SphereAt, SphereCase};
use crate::stages::{rays, render};

/// A number at its own precision, JSON-safe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num<T: Real>(pub T);

impl<T: Real> Serialize for Num<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let x = self.0;
        if x.is_finite() {
            x.serialize_number(s)
        } else if x.is_nan() {
            s.serialize_str("nan")
        } else if x > T::ZERO {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<T: Real> std::fmt::Display for Num<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// A 3-vector of [`Num`]s, serialised as `[x, y, z]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(bound(serialize = ""))]
pub struct Vec3Num<T: Real>(pub [Num<T>; 3]);

impl<T: Real> Vec3Num<T> {
    /// From a vector of the run's precision.
    pub fn of(v: T::V3) -> Self {
        Vec3Num(v.to_array().map(Num))
    }
}

impl<T: Real> std::fmt::Display for Vec3Num<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({x}, {y}, {z})")
    }
}

/// The camera block: frame and image plane.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct CameraTrace<T: Real> {
    /// `N = e − COI`.
    pub N: Vec3Num<T>,
    /// `n = N/|N|`.
    pub n: Vec3Num<T>,
    /// `U = V_up × n`.
    pub U: Vec3Num<T>,
    /// `u = U/|U|`.
    pub u: Vec3Num<T>,
    /// `v = n × u`.
    pub v: Vec3Num<T>,
    /// Image-plane distance `d`.
    pub d: Num<T>,
    /// `H = 2·d·tan(θv/2)`.
    pub H: Num<T>,
    /// `W = H·aspect`.
    pub W: Num<T>,
    /// `C = e − d·n`.
    pub C: Vec3Num<T>,
    /// `L = C − u·W/2 − v·H/2`.
    pub L: Vec3Num<T>,
}

/// The ray block.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct RayTrace<T: Real> {
    /// The eye `e`, the ray's origin.
    pub origin: Vec3Num<T>,
    /// `s(i,j) = L + u·(i+½)·W/X + v·(j+½)·H/Y`.
    pub s: Vec3Num<T>,
    /// The direction the tracer uses: the camera-space form `D`.
    pub direction: Vec3Num<T>,
    /// The lecture form `s − e`.
    pub direction_lecture: Vec3Num<T>,
}

/// The whole trace of one pixel (its JSON keys are documented in the README).
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct PixelTrace<T: Real> {
    /// `[i, j]`, `j = 0` the bottom row.
    pub pixel: [u32; 2],
    /// `"f32"` or `"f64"`.
    pub precision: &'static str,
    /// `"center"` or `"corner"`: where in the pixel its ray passes (`--pixel-at`).
    pub pixel_at: &'static str,
    /// `[X, Y]`, the image's size in pixels (so that a grader knows the image a pixel
    /// belongs to, and which row `Y − 1 − j` mirrors row `j`).
    pub resolution: [u32; 2],
    /// Frame and image plane.
    pub camera: CameraTrace<T>,
    /// The pixel's ray.
    pub ray: RayTrace<T>,
    /// Per-object intersection quantities, in object-id order (filled by the object
    /// stages that ran).
    pub objects: Vec<ObjectTrace<T>>,
    /// The nearest hit over the traced objects, or `null`.
    pub hit: Option<HitTrace<T>>,
    /// The final pixel, when the render stage ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub render: Option<RenderTrace>,
}

/// The pixel as the render stage writes it.
#[derive(Clone, Debug, Serialize)]
pub struct RenderTrace {
    /// Linear RGB (the winner's colour, shaded as the scene asks, or the background).
    pub color: [f32; 3],
    /// Object id of the winner, −1 for the background.
    pub id: i32,
    /// The shading (`flat`, `facing`, `normal_z`, `phong`, `blinn_phong`).
    pub shading: Shading,
    /// For a lit shading and a hit, how its colour was lit, light by light, with each
    /// shadow ray's offset origin and what it hit ([`crate::shading::lit_trace`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lit: Option<crate::shading::LitTrace>,
}

/// One object's part of the trace.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged, bound(serialize = ""))]
pub enum ObjectTrace<T: Real> {
    /// A sphere.
    Sphere(SphereTrace<T>),
    /// An axis-aligned box.
    Box(BoxTrace<T>),
    /// An object placed by a transform (an ellipsoid, an oriented box, a cylinder, a cone).
    Placed(PlacedTrace<T>),
}

/// An object placed by a transform: the ray in its own space and the unit shape's test.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct PlacedTrace<T: Real> {
    /// Always `"placed"`.
    pub kind: &'static str,
    /// The unit shape: `"sphere"`, `"box"`, `"cylinder"` or `"cone"`.
    pub shape: &'static str,
    /// Object id (after the boxes).
    pub index: usize,
    /// The rows of `A`, the linear part of `M` (object → world).
    pub A: [Vec3Num<T>; 3],
    /// `c`, the translation of `M`.
    pub c: Vec3Num<T>,
    /// The rows of `A⁻¹`.
    pub A_inv: [Vec3Num<T>; 3],
    /// The condition number `‖A‖∞·‖A⁻¹‖∞`, which multiplies the rounding of the ray.
    pub kappa: f64,
    /// `e′ = A⁻¹(e − c)`, the eye in object space (used).
    pub e_object: Vec3Num<T>,
    /// `D′ = A⁻¹D`, not normalised: `t` is the world ray's.
    pub D_object: Vec3Num<T>,
    /// The lecture's `M⁻¹(e, 1) = A⁻¹e − A⁻¹c`.
    pub e_object_lecture: Vec3Num<T>,
    /// The discriminant of the unit shape's quadric where it has one (the sphere's stable
    /// form, the cylinder's circle, the cone's `B′² − AC`).
    pub disc: Option<Num<T>>,
    /// Its rounding bound: `|disc|` at or below it is a graze.
    pub disc_bound: Option<Num<T>>,
    /// Where the line is inside the unit solid, `[tnear, tfar]`, or `null`.
    pub interval: Option<[Num<T>; 2]>,
    /// The hit kept (smallest `t > 0` of a drawn surface), or `null`.
    pub t: Option<Num<T>>,
    /// The surface hit: `sphere`, a face `-X … +Z`, or a part `side`, `top`, `bottom`.
    pub surface: Option<String>,
    /// The lecture forms' hit (the homogeneous `M⁻¹`, then the lecture's quadratic or
    /// slab loop).
    pub t_lecture: Option<Num<T>>,
    /// The unit shape's outward normal `n′` at the hit, in object space.
    pub normal_object: Option<Vec3Num<T>>,
    /// `N = A⁻ᵀn′`, normalised: the world normal (used).
    pub normal: Option<Vec3Num<T>>,
    /// `A·n′`, normalised: the wrong normal (a tangent's rule), for comparison.
    pub normal_wrong: Option<Vec3Num<T>>,
}

/// A box's slab intervals, robust form (used) and lecture form.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct BoxTrace<T: Real> {
    /// Always `"box"`.
    pub kind: &'static str,
    /// Object id (after the spheres, in file order).
    pub index: usize,
    /// `(x1, y1, z1)`.
    pub min: Vec3Num<T>,
    /// `(x2, y2, z2)`.
    pub max: Vec3Num<T>,
    /// `[t1, t2]` of the x-slab (robust form; `±inf` for a ray parallel to it).
    pub x: [Num<T>; 2],
    /// `[t1, t2]` of the y-slab.
    pub y: [Num<T>; 2],
    /// `[t1, t2]` of the z-slab.
    pub z: [Num<T>; 2],
    /// Largest entry.
    pub tnear: Num<T>,
    /// Smallest exit.
    pub tfar: Num<T>,
    /// The hit distance (`tnear`, or `tfar` from inside), or `null`.
    pub t: Option<Num<T>>,
    /// Hit or miss.
    pub hit: bool,
    /// The verdict in words.
    pub verdict: String,
    /// The face hit, `-X +X -Y +Y -Z +Z`, or `null`.
    pub face: Option<&'static str>,
    /// The lecture form's `tnear`.
    pub tnear_lecture: Num<T>,
    /// The lecture form's `tfar`.
    pub tfar_lecture: Num<T>,
    /// The lecture form's hit distance.
    pub t_lecture: Option<Num<T>>,
    /// The lecture form's verdict in words.
    pub verdict_lecture: String,
}

/// A sphere's quadratic, both forms.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct SphereTrace<T: Real> {
    /// Always `"sphere"`.
    pub kind: &'static str,
    /// Object id (spheres first, in file order).
    pub index: usize,
    /// Centre `c`.
    pub center: Vec3Num<T>,
    /// Radius `R`.
    pub radius: Num<T>,
    /// `a = D·D`.
    pub a: Num<T>,
    /// `b = 2·D·(e−c)`.
    pub b: Num<T>,
    /// `c' = (e−c)·(e−c) − R²`, the constant term of `a·t² + b·t + c' = 0` — written
    /// `c_prime` in JSON, so that it is not read as the centre `c`.
    #[serde(rename = "c_prime")]
    pub c: Num<T>,
    /// The stable form's discriminant `4a(R − |l|)(R + |l|)`.
    pub disc: Num<T>,
    /// Its rounding bound (the graze band).
    pub disc_bound: Num<T>,
    /// `miss`, `two` or `graze` (stable form).
    pub case: SphereCase,
    /// Both roots of the stable form, `null` on a miss.
    pub roots: Option<[Num<T>; 2]>,
    /// The kept root (smallest `t > 0`), or `null`.
    pub t: Option<Num<T>>,
    /// `c' < 0`: the eye is inside, the kept root is the exit.
    pub eye_inside: bool,
    /// The lecture form's `b² − 4ac'`.
    pub disc_lecture: Num<T>,
    /// The lecture form's case.
    pub case_lecture: SphereCase,
    /// The lecture form's roots `(−b ± √disc)/2a`.
    pub roots_lecture: Option<[Num<T>; 2]>,
    /// The lecture form's kept root.
    pub t_lecture: Option<Num<T>>,
}

/// What a trace holds, by the stages of the run: the objects' tests when the sphere,
/// slab3d or render stage runs, the final pixel with the render; built once for a run
/// and used for every pixel it traces.
pub struct Tracer<'a, T: Real> {
    scene: &'a Scene,
    frame: &'a Frame,
    plane: &'a ImagePlane<T>,
    spheres: bool,
    boxes: bool,
    /// The placed objects' tests (the transform or the render stage).
    placed: bool,
    /// The final pixel (the render stage).
    render: bool,
    /// The render's flat scene, when the transform or the render stage runs.
    flat: Option<render::RenderScene<T>>,
}

impl<'a, T: Real> Tracer<'a, T> {
    /// The tracer of a run of `stages`.
    pub fn new(
        scene: &'a Scene,
        frame: &'a Frame,
        plane: &'a ImagePlane<T>,
        stages: &[crate::stages::Stage],
    ) -> Tracer<'a, T> {
        use crate::stages::Stage;
        let render = stages.contains(&Stage::Render);
        Tracer {
            scene,
            frame,
            plane,
            spheres: render || stages.contains(&Stage::Sphere),
            boxes: render || stages.contains(&Stage::Slab3d),
            placed: render || stages.contains(&Stage::Transform),
            render,
            flat: (render || stages.contains(&Stage::Transform))
                .then(|| render::RenderScene::new(scene)),
        }
    }

    /// The trace of pixel `(i, j)`.
    pub fn trace(&self, i: u32, j: u32) -> PixelTrace<T> {
        let mut t = PixelTrace::new(self.frame, self.plane, i, j);
        if self.spheres {
            t.add_spheres(self.scene, self.plane);
        }
        if self.boxes {
            t.add_boxes(self.scene, self.plane);
        }
        if let Some(flat) = &self.flat {
            if self.placed {
                t.add_placed(self.scene, flat, self.plane);
            }
            if self.render {
                t.add_render(self.scene, flat, self.plane);
            }
        }
        t
    }
}

/// The winning hit.
#[derive(Clone, Debug, Serialize)]
#[serde(bound(serialize = ""))]
pub struct HitTrace<T: Real> {
    /// Object id.
    pub index: usize,
    /// `"sphere"` or `"box"`.
    pub kind: &'static str,
    /// The kept root.
    pub t: Num<T>,
    /// `p = e + t·D`.
    pub point: Vec3Num<T>,
    /// Outward unit normal at `p`.
    pub normal: Vec3Num<T>,
}

impl<T: Real> PixelTrace<T> {
    /// The camera and ray part of the trace of pixel `(i, j)`.
    pub fn new(frame: &Frame, plane: &ImagePlane<T>, i: u32, j: u32) -> PixelTrace<T> {
        let r = |v: glam::DVec3| Vec3Num::<T>::of(T::V3::from_dvec3(v));
        let camera = CameraTrace {
            N: r(frame.N),
            n: Vec3Num::of(plane.n),
            U: r(frame.U),
            u: Vec3Num::of(plane.u),
            v: Vec3Num::of(plane.v),
            d: Num(plane.d),
            H: Num(plane.H),
            W: Num(plane.W),
            C: Vec3Num::of(plane.C),
            L: Vec3Num::of(plane.L),
        };
        let ray = RayTrace {
            origin: Vec3Num::of(plane.e),
            s: Vec3Num::of(rays::pixel_point(plane, i, j)),
            direction: Vec3Num::of(rays::direction_camera(plane, i, j)),
            direction_lecture: Vec3Num::of(rays::direction_lecture(plane, i, j)),
        };
        PixelTrace {
            pixel: [i, j],
            precision: T::NAME,
            pixel_at: if plane.pixel_at == 0.0 {
                PixelAt::Corner.name()
            } else {
                PixelAt::Center.name()
            },
            resolution: [plane.X, plane.Y],
            camera,
            ray,
            objects: Vec::new(),
            hit: None,
            render: None,
        }
    }

    /// Add the render stage's result for the pixel (`flat` is the scene as the render
    /// holds it, built once for every pixel traced).
    pub fn add_render(
        &mut self,
        scene: &Scene,
        flat: &render::RenderScene<T>,
        plane: &ImagePlane<T>,
    ) {
        let [i, j] = self.pixel;
        let sample = render::trace_pixel(flat, plane, i, j);
        let lit = matches!(flat.shading, Shading::Phong | Shading::BlinnPhong)
            .then(|| {
                let D = rays::direction_camera(plane, i, j);
                let (t, id) = render::closest_hit(flat, plane.e, D)?;
                let N = render::hit_normal(flat, plane.e, D, t, id);
                Some(crate::shading::lit_trace(flat, plane.e, D, t, id, N))
            })
            .flatten();
        self.render = Some(RenderTrace {
            color: sample.rgb,
            id: sample.id,
            shading: scene.shading,
            lit,
        });
    }

    /// Add every placed object of the scene (with the render: no lecture stage of its own
    /// yet shows them).
    pub fn add_placed(
        &mut self,
        scene: &Scene,
        flat: &render::RenderScene<T>,
        plane: &ImagePlane<T>,
    ) {
        let [i, j] = self.pixel;
        let (e, D) = (plane.e, rays::direction_camera(plane, i, j));
        let first = scene.spheres.len() + scene.boxes.len();
        for (k, o) in flat.placed.iter().enumerate() {
            let (object, hit) = placed_trace(first + k, o, e, D);
            self.objects.push(object);
            offer_hit(&mut self.hit, hit);
        }
    }

    /// Add every box of the scene (stage `slab3d`).
    pub fn add_boxes(&mut self, scene: &Scene, plane: &ImagePlane<T>) {
        let [i, j] = self.pixel;
        let (e, D) = (plane.e, rays::direction_camera(plane, i, j));
        for (k, b) in scene.boxes.iter().enumerate() {
            self.add_box(scene.spheres.len() + k, b, e, D);
        }
    }

    /// Add one box, object id `index`, met by the ray `e + t·D`.
    pub fn add_box(&mut self, index: usize, b: &crate::scene::AxisBox, e: T::V3, D: T::V3) {
        let (object, hit) = box_trace(index, b, e, D);
        self.objects.push(object);
        offer_hit(&mut self.hit, hit);
    }

    /// Add one sphere, object id `index`, met by the ray `e + t·D`.
    pub fn add_sphere(&mut self, index: usize, s: &crate::scene::Sphere, e: T::V3, D: T::V3) {
        let (object, hit) = sphere_trace(index, s, e, D);
        self.objects.push(object);
        offer_hit(&mut self.hit, hit);
    }
    /// Add every sphere of the scene (stage `sphere`).
    pub fn add_spheres(&mut self, scene: &Scene, plane: &ImagePlane<T>) {
        let [i, j] = self.pixel;
        let (e, D) = (plane.e, rays::direction_camera(plane, i, j));
        for (index, s) in scene.spheres.iter().enumerate() {
            self.add_sphere(index, s, e, D);
        }
    }

    /// The JSON object, one line.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a trace always serialises")
    }

    /// The step-by-step text a student reads.
    pub fn to_text(&self, scene_name: &str, size: [u32; 2]) -> String {
        let c = &self.camera;
        let r = &self.ray;
        let [i, j] = self.pixel;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "pixel (i, j) = ({i}, {j}) of {} × {} (j = 0 is the bottom row), precision {}, scene {scene_name}",
            size[0], size[1], self.precision
        );
        let row = |t: &mut String, lhs: &str, value: &dyn std::fmt::Display| {
            let _ = writeln!(t, "  {lhs:<36} = {value}");
        };
        let _ = writeln!(
            t,
            "\ncamera frame (computed in f64, shown at {})",
            self.precision
        );
        row(&mut t, "N = e − COI", &c.N);
        row(&mut t, "n = N / |N|", &c.n);
        row(&mut t, "U = V_up × n", &c.U);
        row(&mut t, "u = U / |U|", &c.u);
        row(&mut t, "v = n × u", &c.v);
        let _ = writeln!(t, "\nimage plane and ray");
        row(&mut t, "d", &c.d);
        row(&mut t, "H = 2·d·tan(θv/2)", &c.H);
        row(&mut t, "W = H·aspect", &c.W);
        row(&mut t, "C = e − d·n", &c.C);
        row(&mut t, "L = C − u·W/2 − v·H/2", &c.L);
        let at = if self.pixel_at == PixelAt::Corner.name() {
            PixelAt::Corner
        } else {
            PixelAt::Center
        };
        row(&mut t, at.formula(), &r.s);
        row(&mut t, "e (ray origin)", &r.origin);
        row(&mut t, "s − e  (lecture direction)", &r.direction_lecture);
        row(&mut t, "D = −d·n + u·(…) + v·(…)  (used)", &r.direction);
        for object in &self.objects {
            match object {
                ObjectTrace::Sphere(s) => {
                    let _ = writeln!(
                        t,
                        "\nsphere {}: c = {}, R = {}",
                        s.index, s.center, s.radius
                    );
                    row(&mut t, "a = D·D", &s.a);
                    row(&mut t, "b = 2·D·(e−c)", &s.b);
                    row(&mut t, "c' = (e−c)·(e−c) − R²", &s.c);
                    let _ = writeln!(t, "  lecture form");
                    row(
                        &mut t,
                        "disc = b² − 4ac'",
                        &format!("{} → {}", s.disc_lecture, s.case_lecture),
                    );
                    row(&mut t, "roots (−b ± √disc)/2a", &roots(&s.roots_lecture));
                    row(&mut t, "t (nearest root > 0)", &opt(&s.t_lecture));
                    let _ = writeln!(t, "  stable form (used)");
                    row(
                        &mut t,
                        "disc = 4a(R − |l|)(R + |l|)",
                        &format!("{} → {}", s.disc, s.case),
                    );
                    row(&mut t, "graze band |disc| ≤", &s.disc_bound);
                    row(&mut t, "roots c'/q, q/a", &roots(&s.roots));
                    let inside = if s.eye_inside {
                        "  (eye inside: exit root)"
                    } else {
                        ""
                    };
                    row(
                        &mut t,
                        "t (nearest root > 0)",
                        &format!("{}{inside}", opt(&s.t)),
                    );
                }
                ObjectTrace::Box(b) => {
                    let _ = writeln!(t, "\nbox {}: min = {}, max = {}", b.index, b.min, b.max);
                    let iv = |v: &[Num<T>; 2]| format!("[{}, {}]", v[0], v[1]);
                    let face = b.face.map_or(String::new(), |f| format!(", face {f}"));
                    row(&mut t, "x: [t1, t2], t = (x1,2 − ex)/Dx", &iv(&b.x));
                    row(&mut t, "y: [t1, t2]", &iv(&b.y));
                    row(&mut t, "z: [t1, t2]", &iv(&b.z));
                    row(&mut t, "tnear = max(t1)", &b.tnear);
                    row(&mut t, "tfar = min(t2)", &b.tfar);
                    row(
                        &mut t,
                        "verdict (robust, used)",
                        &format!("{}{face}", b.verdict),
                    );
                    row(&mut t, "t", &opt(&b.t));
                    row(
                        &mut t,
                        "lecture form: tnear, tfar",
                        &format!("{}, {}", b.tnear_lecture, b.tfar_lecture),
                    );
                    row(
                        &mut t,
                        "lecture form: verdict, t",
                        &format!("{}, {}", b.verdict_lecture, opt(&b.t_lecture)),
                    );
                }
                ObjectTrace::Placed(p) => {
                    let _ = writeln!(
                        t,
                        "\n{} {} (placed: intersected in its own space, κ = {:.3e})",
                        p.shape, p.index, p.kappa
                    );
                    for (k, r) in p.A.iter().enumerate() {
                        row(&mut t, &format!("A row {k}"), r);
                    }
                    row(&mut t, "c (M's translation)", &p.c);
                    row(&mut t, "e′ = A⁻¹(e − c)  (used)", &p.e_object);
                    row(&mut t, "e′ = M⁻¹(e, 1)  (lecture)", &p.e_object_lecture);
                    row(&mut t, "D′ = A⁻¹D  (not normalised)", &p.D_object);
                    if let (Some(d), Some(b)) = (p.disc, p.disc_bound) {
                        row(&mut t, "disc (robust form)", &d);
                        row(&mut t, "graze band |disc| ≤", &b);
                    }
                    if let Some([a, b]) = p.interval {
                        row(
                            &mut t,
                            "[tnear, tfar] in the unit solid",
                            &format!("[{a}, {b}]"),
                        );
                    }
                    let surface = p.surface.as_deref().unwrap_or("none");
                    row(
                        &mut t,
                        "t (robust, used), surface",
                        &format!("{}, {surface}", opt(&p.t)),
                    );
                    row(&mut t, "t (lecture forms)", &opt(&p.t_lecture));
                    if let (Some(n1), Some(n), Some(w)) =
                        (p.normal_object, p.normal, p.normal_wrong)
                    {
                        row(&mut t, "n′ (unit shape's normal)", &n1);
                        row(&mut t, "N = A⁻ᵀn′ / |…|  (used)", &n);
                        row(&mut t, "A·n′ / |…|  (wrong)", &w);
                        let [n, w] =
                            [n, w].map(|v| glam::DVec3::from_array(v.0.map(|x| x.0.to_f64())));
                        row(
                            &mut t,
                            "angle between them",
                            &format!("{}°", crate::stages::transform::angle_degrees(n, w) as f32),
                        );
                    }
                }
            }
        }
        if !self.objects.is_empty() {
            match &self.hit {
                Some(h) => {
                    let _ = writeln!(t, "\nhit: {} {} at t = {}", h.kind, h.index, h.t);
                    row(&mut t, "p = e + t·D", &h.point);
                    row(&mut t, "N (outward unit normal)", &h.normal);
                }
                None => {
                    let _ = writeln!(t, "\nhit: none (background)");
                }
            }
        }
        if let Some(r) = &self.render {
            let [red, green, blue] = r.color;
            let shading = match r.shading {
                Shading::Flat => "flat",
                Shading::Facing => "facing: colour × |N̂·D̂|",
                Shading::NormalZ => "normal_z: colour × |N̂_z|",
                Shading::Phong => {
                    "phong: k_e + 0.2·k_a + Σ S·I_L(k_d·max(N·L, 0) + k_s·max(R·V, 0)ⁿ)"
                }
                Shading::BlinnPhong => {
                    "blinn_phong: k_e + 0.2·k_a + Σ S·I_L(k_d·max(N·L, 0) + k_s·max(N·H, 0)ⁿ)"
                }
            };
            let _ = writeln!(t, "\nrender ({shading} shading)");
            row(
                &mut t,
                "colour (linear RGB)",
                &format!("({red}, {green}, {blue})"),
            );
            row(&mut t, "object id", &r.id);
            if let Some(l) = &r.lit {
                let v = |a: [f64; 3]| format!("({}, {}, {})", a[0], a[1], a[2]);
                row(&mut t, "p = e + t·D", &v(l.p));
                row(&mut t, "N (facing the eye)", &v(l.N));
                row(&mut t, "V = −D/|D|", &v(l.V));
                row(&mut t, "δ (shadow-ray offset)", &l.offset);
                row(&mut t, "k_e + 0.2·k_a", &v(l.ambient));
                for term in &l.lights {
                    let _ = writeln!(t, "  light {}", term.light);
                    row(&mut t, "  L (unit, towards the light)", &v(term.L));
                    row(&mut t, "  N·L", &term.N_dot_L);
                    if term.spot != 1.0 {
                        row(&mut t, "  spot fall-off", &term.spot);
                    }
                    match (term.origin, term.direction) {
                        (Some(o), Some(d)) => {
                            row(&mut t, "  shadow ray o = p + δN", &v(o));
                            row(&mut t, "  shadow ray direction", &v(d));
                            match term.blocked_by {
                                Some((id, bt)) => row(
                                    &mut t,
                                    "  blocked by",
                                    &format!("object {id} at t = {bt}: in shadow"),
                                ),
                                None => row(&mut t, "  blocked by", &"nothing: lit"),
                            }
                        }
                        _ => row(
                            &mut t,
                            "  shadow ray",
                            &"none (N·L ≤ 0, or outside the spot)",
                        ),
                    }
                    row(&mut t, "  adds", &v(term.adds));
                }
            }
        }
        t
    }
}

/// `t0, t1` or `none`.
fn roots<T: Real>(r: &Option<[Num<T>; 2]>) -> String {
    r.map_or("none".to_string(), |[a, b]| format!("{a}, {b}"))
}

/// A value or `none`.
fn opt<T: Real>(x: &Option<Num<T>>) -> String {
    x.map_or("none".to_string(), |x| x.to_string())
}

/// One box's part of a trace, object id `index`, met by the ray `e + t·D` (a pixel's,
/// or any other: a grader asks what a mistaken ray would have given), and its hit.
pub fn box_trace<T: Real>(
    index: usize,
    b: &crate::scene::AxisBox,
    e: T::V3,
    D: T::V3,
) -> (ObjectTrace<T>, Option<HitTrace<T>>) {
    let ray = slab3d::SlabRay::new(e, D);
    let pair = |iv: Interval<T>| [Num(iv.t1), Num(iv.t2)];
    let b = slab3d::BoxAt::<T>::new(b);
    let r = slab3d::box_robust(&ray, b.min, b.max);
    let l = slab3d::box_lecture(e, D, b.min, b.max);
    let face = slab3d::hit_face(&r, D.to_array());
    let object = ObjectTrace::Box(BoxTrace {
        kind: "box",
        index,
        min: Vec3Num(b.min.map(Num)),
        max: Vec3Num(b.max.map(Num)),
        x: pair(r.intervals[0]),
        y: pair(r.intervals[1]),
        z: pair(r.intervals[2]),
        tnear: Num(r.tnear),
        tfar: Num(r.tfar),
        t: r.t.map(Num),
        hit: r.verdict.is_hit(),
        verdict: r.verdict.describe(),
        face: face.map(|f| ["-X", "+X", "-Y", "+Y", "-Z", "+Z"][f]),
        tnear_lecture: Num(l.tnear),
        tfar_lecture: Num(l.tfar),
        t_lecture: l.t.map(Num),
        verdict_lecture: l.verdict.describe(),
    });
    let hit = match (r.t, face) {
        (Some(t), Some(f)) => Some(HitTrace {
            index,
            kind: "box",
            t: Num(t),
            point: Vec3Num::of(e + D * t),
            normal: Vec3Num::of(T::V3::from_dvec3(slab3d::face_normal(f))),
        }),
        _ => None,
    };
    (object, hit)
}

/// One sphere's part of a trace, object id `index`, met by the ray `e + t·D`, and its
/// hit.
pub fn sphere_trace<T: Real>(
    index: usize,
    s: &crate::scene::Sphere,
    e: T::V3,
    D: T::V3,
) -> (ObjectTrace<T>, Option<HitTrace<T>>) {
    let t_min = T::from_f64(sphere::T_MIN_PRIMARY);
    let pair = |r: Option<[T; 2]>| r.map(|[a, b]| [Num(a), Num(b)]);
    let s = SphereAt::<T>::new(s);
    let st = sphere::sphere_stable(e, D, s.center, s.radius, t_min);
    let lec = sphere::sphere_lecture(e, D, s.center, s.radius, t_min);
    let object = ObjectTrace::Sphere(SphereTrace {
        kind: "sphere",
        index,
        center: Vec3Num::of(s.center),
        radius: Num(s.radius),
        a: Num(st.a),
        b: Num(st.b),
        c: Num(st.c),
        disc: Num(st.disc),
        disc_bound: Num(st.disc_bound),
        case: st.case,
        roots: pair(st.roots),
        t: st.t.map(Num),
        eye_inside: st.eye_inside(),
        disc_lecture: Num(lec.disc),
        case_lecture: lec.case,
        roots_lecture: pair(lec.roots),
        t_lecture: lec.t.map(Num),
    });
    let hit = st.t.map(|t| HitTrace {
        index,
        kind: "sphere",
        t: Num(t),
        point: Vec3Num::of(e + D * t),
        normal: Vec3Num::of(sphere::sphere_normal(e, D, s.center, t)),
    });
    (object, hit)
}

/// One placed object's part of a trace, object id `index`, met by the world ray
/// `e + t·D`, and its hit.
pub fn placed_trace<T: Real>(
    index: usize,
    o: &crate::shapes::placed::PlacedAt<T>,
    e: T::V3,
    D: T::V3,
) -> (ObjectTrace<T>, Option<HitTrace<T>>) {
    use crate::shapes::placed::{
        Surface, placed_hit_surface, placed_lecture, placed_object_normal, unit_solve,
    };
    let p = &o.placement;
    let t_min = T::from_f64(sphere::T_MIN_PRIMARY);
    let (e1, D1) = p.to_object(e, D);
    let solve = unit_solve(o.shape, e1, D1);
    let found = placed_hit_surface(o, e, D, t_min);
    let surface = found.map(|(_, s)| match s {
        Surface::Sphere => "sphere".to_string(),
        Surface::Face(f) => ["-X", "+X", "-Y", "+Y", "-Z", "+Z"][f].to_string(),
        Surface::Part(part) => format!("{part:?}").to_lowercase(),
    });
    let normals = found.map(|(t, _)| {
        let n1 = placed_object_normal(o, e, D, t);
        (n1, p.normal_to_world(n1), p.normal_as_tangent(n1))
    });
    let object = ObjectTrace::Placed(PlacedTrace {
        kind: "placed",
        shape: o.shape.name(),
        index,
        A: p.A.map(Vec3Num::of),
        c: Vec3Num::of(p.c),
        A_inv: p.inv.map(Vec3Num::of),
        kappa: p.kappa,
        e_object: Vec3Num::of(e1),
        D_object: Vec3Num::of(D1),
        e_object_lecture: Vec3Num::of(p.to_object_lecture(e, D).0),
        disc: solve.disc.map(Num),
        disc_bound: solve.disc_bound.map(Num),
        interval: solve.interval.map(|(a, b)| [Num(a), Num(b)]),
        t: found.map(|(t, _)| Num(t)),
        surface,
        t_lecture: placed_lecture(o, e, D, t_min).map(Num),
        normal_object: normals.map(|n| Vec3Num::of(n.0)),
        normal: normals.map(|n| Vec3Num::of(n.1)),
        normal_wrong: normals.map(|n| Vec3Num::of(n.2)),
    });
    let hit = found.zip(normals).map(|((t, _), (_, N, _))| HitTrace {
        index,
        kind: o.shape.name(),
        t: Num(t),
        point: Vec3Num::of(e + D * t),
        normal: Vec3Num::of(N),
    });
    (object, hit)
}

/// Offer a hit to the nearest so far: it replaces `best` if nearer (the first of equal
/// hits stays: spheres before boxes, in id order).
pub fn offer_hit<T: Real>(best: &mut Option<HitTrace<T>>, hit: Option<HitTrace<T>>) {
    if let Some(hit) = hit
        && best.as_ref().is_none_or(|h| hit.t.0 < h.t.0)
    {
        *best = Some(hit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_serialise_at_their_own_precision() {
        assert_eq!(serde_json::to_string(&Num(0.1f32)).unwrap(), "0.1");
        assert_eq!(serde_json::to_string(&Num(0.1f64)).unwrap(), "0.1");
        assert_eq!(
            serde_json::to_string(&Num(f32::INFINITY)).unwrap(),
            "\"inf\""
        );
        assert_eq!(
            serde_json::to_string(&Num(f64::NEG_INFINITY)).unwrap(),
            "\"-inf\""
        );
    }
}
