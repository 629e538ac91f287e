//! An independent reference for the lit render (`shading = "phong"` and `"blinn_phong"`),
//! written from docs/shading.md, docs/camera.md, docs/rays.md, docs/sphere.md,
//! docs/slab3d.md and the README's Conventions alone: its own camera and rays, its own
//! ray–sphere and ray–box tests, its own shading with shadow rays, all in `f64`.
//!
//! Each scene is rendered by the binary (`--png-encoding linear`, so `render.png` holds
//! `round(255·x)` of the linear colour clamped to [0, 1]), in the default precision and
//! in `f64`, and every pixel away from a silhouette or a shadow edge must agree with the
//! reference to 1 of 255 in every channel.
#![allow(non_snake_case)]

use std::path::Path;
use std::process::Command;

type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Component by component (colours).
fn mul(a: V3, b: V3) -> V3 {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}

fn unit(a: V3) -> V3 {
    scale(a, 1.0 / length(a))
}

fn max3(a: V3) -> f64 {
    a[0].max(a[1]).max(a[2])
}

fn toml_v3(a: V3) -> String {
    format!("[{:?}, {:?}, {:?}]", a[0], a[1], a[2])
}

// ---------------------------------------------------------------------------------------
// The scene, as this test describes it (and writes it to TOML).
// ---------------------------------------------------------------------------------------

/// A material; `None` leaves the field out of the TOML, and the reference then uses
/// Inventor's default from docs/shading.md.
#[derive(Clone, Copy, Default)]
struct Material {
    color: Option<V3>,
    ambient: Option<V3>,
    specular: Option<V3>,
    emissive: Option<V3>,
    shininess: Option<f64>,
}

impl Material {
    fn k_d(&self) -> V3 {
        self.color.unwrap_or([0.8; 3])
    }
    fn k_a(&self) -> V3 {
        self.ambient.unwrap_or([0.2; 3])
    }
    fn k_s(&self) -> V3 {
        self.specular.unwrap_or([0.0; 3])
    }
    fn k_e(&self) -> V3 {
        self.emissive.unwrap_or([0.0; 3])
    }
    /// `n = 128 · shininess`, default shininess 0.2.
    fn exponent(&self) -> f64 {
        128.0 * self.shininess.unwrap_or(0.2)
    }
    fn toml(&self) -> String {
        let mut s = String::new();
        for (key, value) in [
            ("color", self.color),
            ("ambient", self.ambient),
            ("specular", self.specular),
            ("emissive", self.emissive),
        ] {
            if let Some(v) = value {
                s += &format!("{key} = {}\n", toml_v3(v));
            }
        }
        if let Some(x) = self.shininess {
            s += &format!("shininess = {x:?}\n");
        }
        s
    }
}

#[derive(Clone, Copy)]
enum Shape {
    Sphere { c: V3, R: f64 },
    Cuboid { lo: V3, hi: V3 },
}

#[derive(Clone, Copy)]
struct Object {
    shape: Shape,
    mat: Material,
}

fn sphere(c: V3, R: f64, mat: Material) -> Object {
    Object {
        shape: Shape::Sphere { c, R },
        mat,
    }
}

fn cuboid(lo: V3, hi: V3, mat: Material) -> Object {
    Object {
        shape: Shape::Cuboid { lo, hi },
        mat,
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Point {
        position: V3,
    },
    Directional {
        direction: V3,
    },
    Spot {
        position: V3,
        direction: V3,
        /// Degrees; `None`: the default 45°.
        cut_off: Option<f64>,
        /// `None`: the default 0.
        drop_off: Option<f64>,
    },
}

#[derive(Clone, Copy)]
struct Light {
    kind: Kind,
    color: Option<V3>,
    intensity: Option<f64>,
    on: bool,
}

fn light(kind: Kind, color: Option<V3>, intensity: Option<f64>) -> Light {
    Light {
        kind,
        color,
        intensity,
        on: true,
    }
}

impl Light {
    /// `I_L` before a spot's fall-off: `color × intensity`.
    fn I_L(&self) -> V3 {
        scale(
            self.color.unwrap_or([1.0; 3]),
            self.intensity.unwrap_or(1.0),
        )
    }
    fn toml(&self) -> String {
        let mut s = String::from("[[light]]\n");
        match self.kind {
            Kind::Point { position } => {
                s += "kind = \"point\"\n";
                s += &format!("position = {}\n", toml_v3(position));
            }
            Kind::Directional { direction } => {
                s += "kind = \"directional\"\n";
                s += &format!("direction = {}\n", toml_v3(direction));
            }
            Kind::Spot {
                position,
                direction,
                cut_off,
                drop_off,
            } => {
                s += "kind = \"spot\"\n";
                s += &format!("position = {}\n", toml_v3(position));
                s += &format!("direction = {}\n", toml_v3(direction));
                if let Some(x) = cut_off {
                    s += &format!("cut_off = {x:?}\n");
                }
                if let Some(x) = drop_off {
                    s += &format!("drop_off = {x:?}\n");
                }
            }
        }
        if let Some(c) = self.color {
            s += &format!("color = {}\n", toml_v3(c));
        }
        if let Some(x) = self.intensity {
            s += &format!("intensity = {x:?}\n");
        }
        if !self.on {
            s += "on = false\n";
        }
        s
    }
}

struct Camera {
    eye: V3,
    coi: V3,
    up: V3,
    fov_y: f64,
    distance: f64,
    resolution: [usize; 2],
}

struct Scene {
    name: &'static str,
    background: V3,
    blinn: bool,
    camera: Camera,
    objects: Vec<Object>,
    lights: Vec<Light>,
}

impl Scene {
    fn toml(&self) -> String {
        let c = &self.camera;
        let mut s = format!(
            "background = {}\nshading = \"{}\"\n\n[camera]\neye = {}\ncoi = {}\nup = {}\n\
             fov_y = {:?}\ndistance = {:?}\nresolution = [{}, {}]\n",
            toml_v3(self.background),
            if self.blinn { "blinn_phong" } else { "phong" },
            toml_v3(c.eye),
            toml_v3(c.coi),
            toml_v3(c.up),
            c.fov_y,
            c.distance,
            c.resolution[0],
            c.resolution[1],
        );
        for l in &self.lights {
            s += "\n";
            s += &l.toml();
        }
        for o in &self.objects {
            s += "\n";
            match o.shape {
                Shape::Sphere { c, R } => {
                    s += &format!("[[sphere]]\ncenter = {}\nradius = {R:?}\n", toml_v3(c));
                }
                Shape::Cuboid { lo, hi } => {
                    s += &format!("[[box]]\nmin = {}\nmax = {}\n", toml_v3(lo), toml_v3(hi));
                }
            }
            s += &o.mat.toml();
        }
        s
    }
}

// ---------------------------------------------------------------------------------------
// The reference: camera rays (docs/camera.md, docs/rays.md), intersections
// (docs/sphere.md, docs/slab3d.md), shading (docs/shading.md).
// ---------------------------------------------------------------------------------------

/// The primary rays: `D(i, j) = −d·n + u·((i+½)·W/X − W/2) + v·((j+½)·H/Y − H/2)`.
struct Rays {
    e: V3,
    n: V3,
    u: V3,
    v: V3,
    d: f64,
    W: f64,
    H: f64,
    X: usize,
    Y: usize,
}

impl Rays {
    fn new(c: &Camera) -> Rays {
        let N = sub(c.eye, c.coi);
        let n = unit(N);
        let U = cross(c.up, n);
        let u = unit(U);
        let v = cross(n, u);
        let [X, Y] = c.resolution;
        let H = 2.0 * c.distance * (c.fov_y.to_radians() / 2.0).tan();
        let W = H * (X as f64 / Y as f64);
        Rays {
            e: c.eye,
            n,
            u,
            v,
            d: c.distance,
            W,
            H,
            X,
            Y,
        }
    }

    fn D(&self, i: usize, j: usize) -> V3 {
        let a = (i as f64 + 0.5) * self.W / self.X as f64 - self.W / 2.0;
        let b = (j as f64 + 0.5) * self.H / self.Y as f64 - self.H / 2.0;
        add(
            scale(self.n, -self.d),
            add(scale(self.u, a), scale(self.v, b)),
        )
    }
}

/// The two roots of the ray–sphere quadratic, smaller first, or `None` when
/// `disc < 0` (the stable form of docs/sphere.md: `q = −½(b + sign(b)·√disc)`).
fn sphere_roots(o: V3, D: V3, c: V3, R: f64) -> Option<(f64, f64)> {
    let f = sub(o, c);
    let a = dot(D, D);
    let b = 2.0 * dot(D, f);
    let c_prime = dot(f, f) - R * R;
    let disc = b * b - 4.0 * a * c_prime;
    if disc < 0.0 {
        return None;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (t0, t1) = (q / a, c_prime / q);
    Some((t0.min(t1), t0.max(t1)))
}

/// The slab intervals of a ray against a box: `(tnear, tnear's axis, tfar, tfar's axis)`,
/// or `None` when the ray is parallel to a slab and outside it, or `tnear > tfar`.
fn box_interval(o: V3, D: V3, lo: V3, hi: V3) -> Option<(f64, usize, f64, usize)> {
    let (mut tnear, mut near_axis) = (f64::NEG_INFINITY, 0);
    let (mut tfar, mut far_axis) = (f64::INFINITY, 0);
    for k in 0..3 {
        if D[k] == 0.0 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let mut t1 = (lo[k] - o[k]) / D[k];
        let mut t2 = (hi[k] - o[k]) / D[k];
        if t1 > t2 {
            std::mem::swap(&mut t1, &mut t2);
        }
        if t1 > tnear {
            tnear = t1;
            near_axis = k;
        }
        if t2 < tfar {
            tfar = t2;
            far_axis = k;
        }
    }
    (tnear <= tfar).then_some((tnear, near_axis, tfar, far_axis))
}

/// The closest hit of a primary ray: `(t, object, face, outward unit normal)`; `face` is
/// 0 for a sphere, `1 + 2·axis + (normal positive)` for a box face.
fn closest_hit(objects: &[Object], e: V3, D: V3) -> Option<(f64, usize, u8, V3)> {
    let mut best: Option<(f64, usize, u8, V3)> = None;
    for (id, o) in objects.iter().enumerate() {
        let hit = match o.shape {
            Shape::Sphere { c, R } => sphere_roots(e, D, c, R).and_then(|(t0, t1)| {
                // The nearest root t > 0 (the exit root from inside).
                let t = if t0 > 0.0 { t0 } else { t1 };
                (t > 0.0).then(|| (t, 0u8, scale(sub(add(e, scale(D, t)), c), 1.0 / R)))
            }),
            Shape::Cuboid { lo, hi } => {
                box_interval(e, D, lo, hi).and_then(|(tnear, na, tfar, fa)| {
                    if tfar < 0.0 {
                        return None;
                    }
                    // Entering through the face of tnear; from inside, leaving by tfar's.
                    let (t, axis, entering) = if tnear >= 0.0 {
                        (tnear, na, true)
                    } else {
                        (tfar, fa, false)
                    };
                    let positive = (D[axis] > 0.0) != entering;
                    let mut N = [0.0; 3];
                    N[axis] = if positive { 1.0 } else { -1.0 };
                    Some((t, 1 + 2 * axis as u8 + positive as u8, N))
                })
            }
        };
        if let Some((t, face, N)) = hit
            && best.is_none_or(|b| t < b.0)
        {
            best = Some((t, id, face, N));
        }
    }
    best
}

/// Whether the segment `o + t·dir`, `0 < t < t_max`, meets any object but `skip` (the
/// hit object itself: a sphere or a box is convex and seen from outside, so a ray leaving
/// its surface with `N·L > 0` does not meet it again).
fn blocked(objects: &[Object], skip: usize, o: V3, dir: V3, t_max: f64) -> bool {
    objects.iter().enumerate().any(|(id, obj)| {
        if id == skip {
            return false;
        }
        let interval = match obj.shape {
            Shape::Sphere { c, R } => sphere_roots(o, dir, c, R),
            Shape::Cuboid { lo, hi } => box_interval(o, dir, lo, hi).map(|(a, _, b, _)| (a, b)),
        };
        interval.is_some_and(|(t0, t1)| t0 < t_max && t1 > 0.0)
    })
}

/// What a light does at a pixel (the edge test compares these between neighbours).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum LightState {
    /// `N·L ≤ 0`: adds nothing, no shadow ray.
    Away,
    /// A spot light, and the point is outside its cone.
    OutsideCone,
    /// The shadow ray is blocked.
    Shadowed,
    Lit,
}

/// Variations of the model, for the negative checks.
#[derive(Clone, Copy)]
struct Model {
    /// Inventor's 0.2 (docs/shading.md).
    ambient_factor: f64,
    shadows: bool,
    /// `None`: the scene's own shading; `Some(b)`: Blinn–Phong or not, whatever it says.
    blinn: Option<bool>,
    /// A spot light's `cos(α)^(128·drop_off)` inside its cone.
    fall_off: bool,
    /// `0⁰ = 1` in the highlight (docs/shading.md); `false`: no highlight where its base
    /// `max(R·V, 0)` (or `max(N·H, 0)`) is 0, whatever the exponent.
    zero_power_zero_is_one: bool,
}

const DOCUMENTED: Model = Model {
    ambient_factor: 0.2,
    shadows: true,
    blinn: None,
    fall_off: true,
    zero_power_zero_is_one: true,
};

/// One reference pixel.
#[derive(Clone)]
struct Pixel {
    /// `round(255·clamp(I))`.
    rgb: [u8; 3],
    /// `(object, face)`, or `None` for the background.
    surface: Option<(usize, u8)>,
    states: Vec<LightState>,
    /// The largest channel of the specular light it received.
    specular: f64,
    /// The largest channel of what its shadowed lights would have added.
    shadowed_light: f64,
    /// The largest channel of what the fall-off of its lit spot lights took away.
    fall_off_loss: f64,
    /// The largest channel of the highlight it owes to `0⁰ = 1` alone.
    zero_power_gain: f64,
}

fn quantise(x: f64) -> u8 {
    (255.0 * x.clamp(0.0, 1.0)).round() as u8
}

fn shade(scene: &Scene, model: Model, rays: &Rays, i: usize, j: usize) -> Pixel {
    let e = rays.e;
    let D = rays.D(i, j);
    let lights: Vec<&Light> = scene.lights.iter().filter(|l| l.on).collect();
    let Some((t, id, face, normal)) = closest_hit(&scene.objects, e, D) else {
        return Pixel {
            rgb: scene.background.map(quantise),
            surface: None,
            states: vec![],
            specular: 0.0,
            shadowed_light: 0.0,
            fall_off_loss: 0.0,
            zero_power_gain: 0.0,
        };
    };
    let mat = scene.objects[id].mat;
    let blinn = model.blinn.unwrap_or(scene.blinn);
    let p = add(e, scale(D, t));
    // The normal turned to face the eye.
    let N = if dot(normal, D) > 0.0 {
        scale(normal, -1.0)
    } else {
        normal
    };
    let V = scale(D, -1.0 / length(D));
    let n = mat.exponent();
    let mut I = add(mat.k_e(), scale(mat.k_a(), model.ambient_factor));
    let mut states = Vec::with_capacity(lights.len());
    let mut specular = [0.0; 3];
    let (mut shadowed_light, mut fall_off_loss, mut zero_power_gain) = (0.0f64, 0.0f64, 0.0f64);
    for l in lights {
        // L, a spot's fall-off, the shadow ray's direction and its range of t, and
        // whether the point is inside a spot's cone.
        let (L, fall_off, shadow_dir, t_max, in_cone) = match l.kind {
            Kind::Point { position } => {
                let to = sub(position, p);
                (unit(to), 1.0, to, 1.0, true)
            }
            Kind::Directional { direction } => {
                let L = unit(scale(direction, -1.0));
                (L, 1.0, L, f64::INFINITY, true)
            }
            Kind::Spot {
                position,
                direction,
                cut_off,
                drop_off,
            } => {
                let to = sub(position, p);
                let L = unit(to);
                let cos_alpha = dot(unit(direction), scale(L, -1.0));
                let alpha = cos_alpha.clamp(-1.0, 1.0).acos();
                let inside = alpha <= cut_off.unwrap_or(45.0).to_radians();
                let fall_off = cos_alpha.powf(128.0 * drop_off.unwrap_or(0.0));
                (L, fall_off, to, 1.0, inside)
            }
        };
        let NL = dot(N, L);
        if NL <= 0.0 {
            states.push(LightState::Away);
            continue;
        }
        if !in_cone {
            states.push(LightState::OutsideCone);
            continue;
        }
        let base = if blinn {
            let H = unit(add(L, V));
            dot(N, H).max(0.0)
        } else {
            let R = sub(scale(N, 2.0 * NL), L);
            dot(R, V).max(0.0)
        };
        let highlight = if base == 0.0 && !model.zero_power_zero_is_one {
            0.0
        } else {
            base.powf(n)
        };
        let diffuse = scale(mat.k_d(), NL);
        let spec = scale(mat.k_s(), highlight);
        let I_L = scale(l.I_L(), if model.fall_off { fall_off } else { 1.0 });
        let added = mul(I_L, add(diffuse, spec));
        let unfallen = mul(l.I_L(), add(diffuse, spec));
        if model.shadows && blocked(&scene.objects, id, p, shadow_dir, t_max) {
            states.push(LightState::Shadowed);
            shadowed_light = shadowed_light.max(max3(added));
            continue;
        }
        states.push(LightState::Lit);
        fall_off_loss = fall_off_loss.max(max3(scale(unfallen, 1.0 - fall_off)));
        if base == 0.0 && n == 0.0 {
            zero_power_gain = zero_power_gain.max(max3(mul(I_L, spec)));
        }
        I = add(I, added);
        specular = add(specular, mul(I_L, spec));
    }
    Pixel {
        rgb: I.map(quantise),
        surface: Some((id, face)),
        states,
        specular: max3(specular),
        shadowed_light,
        fall_off_loss,
        zero_power_gain,
    }
}

/// The reference image, `pixels[j][i]` with `j = 0` the bottom row.
fn reference(scene: &Scene, model: Model) -> Vec<Vec<Pixel>> {
    let rays = Rays::new(&scene.camera);
    (0..rays.Y)
        .map(|j| {
            (0..rays.X)
                .map(|i| shade(scene, model, &rays, i, j))
                .collect()
        })
        .collect()
}

/// Pixels near a silhouette or a shadow edge: some pixel of the 3×3 neighbourhood sees
/// another surface (another object, another face of a box, or the background), or
/// differs in what a light does there (facing away, outside a spot's cone, blocked).
fn edges(image: &[Vec<Pixel>]) -> Vec<Vec<bool>> {
    let (Y, X) = (image.len(), image[0].len());
    (0..Y)
        .map(|j| {
            (0..X)
                .map(|i| {
                    let me = &image[j][i];
                    (j.saturating_sub(1)..(j + 2).min(Y)).any(|jj| {
                        (i.saturating_sub(1)..(i + 2).min(X)).any(|ii| {
                            let other = &image[jj][ii];
                            other.surface != me.surface || other.states != me.states
                        })
                    })
                })
                .collect()
        })
        .collect()
}

/// Run the tracer on `scene` (with `extra` flags) and decode its `render.png` into
/// `[j][i]` rows, `j = 0` the bottom row (PNG row `r` holds `j = Y − 1 − r`).
fn render(dir: &Path, scene: &Scene, extra: &[&str]) -> (Vec<Vec<[u8; 3]>>, serde_json::Value) {
    let file = dir.join(format!("{}.toml", scene.name));
    std::fs::write(&file, scene.toml()).unwrap();
    let out = dir.join(format!("{}{}", scene.name, extra.join("")));
    let o = Command::new(env!("CARGO_BIN_EXE_tracer"))
        .args(["--stage", "render", "--scene"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--png-encoding", "linear"])
        .args(extra)
        .output()
        .expect("the tracer binary runs");
    assert!(
        o.status.success(),
        "{}: {}",
        scene.name,
        String::from_utf8_lossy(&o.stderr)
    );
    let png = image::open(out.join("render.png")).unwrap().to_rgb8();
    let [X, Y] = scene.camera.resolution;
    assert_eq!((png.width() as usize, png.height() as usize), (X, Y));
    let rows = (0..Y)
        .map(|j| {
            (0..X)
                .map(|i| png.get_pixel(i as u32, (Y - 1 - j) as u32).0)
                .collect()
        })
        .collect();
    let json = std::fs::read_to_string(out.join("render.json")).unwrap();
    (rows, serde_json::from_str(&json).unwrap())
}

fn difference(a: [u8; 3], b: [u8; 3]) -> u8 {
    (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap()
}

/// How the tracer's image compares with a reference, over the pixels off the edges.
struct Comparison {
    compared: usize,
    /// Skipped (edge) pixels more than 1 of 255 off: not asserted, for the record.
    skipped_beyond: usize,
    max_difference: u8,
    /// Compared pixels more than 1 of 255 off, with the first few for the message.
    beyond: usize,
    examples: Vec<String>,
}

fn compare(tracer: &[Vec<[u8; 3]>], reference: &[Vec<Pixel>], skip: &[Vec<bool>]) -> Comparison {
    let mut c = Comparison {
        compared: 0,
        skipped_beyond: 0,
        max_difference: 0,
        beyond: 0,
        examples: vec![],
    };
    for (j, row) in reference.iter().enumerate() {
        for (i, px) in row.iter().enumerate() {
            if skip[j][i] {
                c.skipped_beyond += usize::from(difference(tracer[j][i], px.rgb) > 1);
                continue;
            }
            c.compared += 1;
            let d = difference(tracer[j][i], px.rgb);
            c.max_difference = c.max_difference.max(d);
            if d > 1 {
                c.beyond += 1;
                if c.examples.len() < 12 {
                    c.examples.push(format!(
                        "({i}, {j}): tracer {:?}, reference {:?}, surface {:?}, lights {:?}",
                        tracer[j][i], px.rgb, px.surface, px.states
                    ));
                }
            }
        }
    }
    c
}

// ---------------------------------------------------------------------------------------
// The scenes.
// ---------------------------------------------------------------------------------------

fn floor(mat: Material) -> Object {
    cuboid([-7.0, -0.5, -7.0], [7.0, 0.0, 7.0], mat)
}

/// Phong; a point and a directional light; spheres and a box above a floor; materials
/// with every field set, one object on Inventor's defaults, and one of shininess 0.
fn point_and_directional() -> Scene {
    Scene {
        name: "point_directional",
        background: [0.1, 0.1, 0.15],
        blinn: false,
        camera: Camera {
            eye: [0.0, 3.0, 8.0],
            coi: [0.0, 0.6, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 50.0,
            distance: 1.0,
            resolution: [160, 120],
        },
        lights: vec![
            light(
                Kind::Point {
                    position: [4.0, 6.0, 5.0],
                },
                None,
                Some(0.7),
            ),
            light(
                Kind::Directional {
                    direction: [-0.4, -1.0, -0.3],
                },
                Some([1.0, 0.95, 0.8]),
                Some(0.45),
            ),
        ],
        objects: vec![
            sphere(
                [-1.3, 1.0, 0.0],
                1.0,
                Material {
                    color: Some([0.8, 0.2, 0.2]),
                    ambient: Some([0.3, 0.1, 0.1]),
                    specular: Some([0.7, 0.7, 0.7]),
                    emissive: None,
                    shininess: Some(0.35),
                },
            ),
            sphere(
                [1.4, 0.9, 1.2],
                0.6,
                Material {
                    color: Some([0.2, 0.3, 0.9]),
                    ambient: Some([0.1, 0.1, 0.4]),
                    specular: Some([1.0, 1.0, 1.0]),
                    emissive: Some([0.05, 0.02, 0.1]),
                    shininess: Some(0.8),
                },
            ),
            // Every field at Inventor's default.
            sphere([0.3, 0.75, -1.2], 0.5, Material::default()),
            // 0⁰ = 1: a highlight as wide as the lit side.
            sphere(
                [-3.3, 1.4, -2.5],
                0.8,
                Material {
                    color: Some([0.6, 0.5, 0.2]),
                    specular: Some([0.3, 0.3, 0.3]),
                    shininess: Some(0.0),
                    ..Material::default()
                },
            ),
            cuboid(
                [0.8, 0.0, -3.0],
                [2.4, 1.4, -2.0],
                Material {
                    color: Some([0.2, 0.7, 0.3]),
                    ambient: Some([0.4, 0.6, 0.2]),
                    specular: Some([0.4, 0.4, 0.4]),
                    emissive: None,
                    shininess: Some(0.1),
                },
            ),
            floor(Material {
                color: Some([0.75, 0.75, 0.7]),
                ambient: Some([0.3, 0.3, 0.3]),
                specular: Some([0.15, 0.15, 0.15]),
                emissive: None,
                shininess: Some(0.05),
            }),
        ],
    }
}

/// Phong; a spot light with a fall-off and a dim coloured point light; a sphere and a
/// tall emissive box over a floor, a black background.
fn spot() -> Scene {
    Scene {
        name: "spot",
        background: [0.0, 0.0, 0.0],
        blinn: false,
        camera: Camera {
            eye: [2.0, 4.0, 7.0],
            coi: [0.0, 0.5, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 55.0,
            distance: 1.0,
            resolution: [160, 120],
        },
        lights: vec![
            light(
                Kind::Spot {
                    position: [0.0, 5.0, 1.0],
                    direction: [0.1, -1.0, -0.2],
                    cut_off: Some(40.0),
                    drop_off: Some(0.25),
                },
                None,
                Some(1.0),
            ),
            light(
                Kind::Point {
                    position: [-5.0, 4.0, 3.0],
                },
                Some([0.3, 0.4, 0.6]),
                Some(0.5),
            ),
        ],
        objects: vec![
            sphere(
                [0.0, 1.2, 0.0],
                0.9,
                Material {
                    color: Some([0.9, 0.8, 0.3]),
                    ambient: Some([0.2, 0.2, 0.1]),
                    specular: Some([0.8, 0.8, 0.8]),
                    emissive: None,
                    shininess: Some(0.5),
                },
            ),
            cuboid(
                [-2.2, 0.0, -1.2],
                [-1.2, 2.0, -0.2],
                Material {
                    color: Some([0.6, 0.6, 0.9]),
                    ambient: Some([0.5, 0.5, 0.5]),
                    specular: Some([0.5, 0.5, 0.5]),
                    emissive: Some([0.0, 0.05, 0.0]),
                    shininess: Some(0.3),
                },
            ),
            floor(Material {
                color: Some([0.7, 0.7, 0.7]),
                specular: Some([0.3, 0.3, 0.3]),
                shininess: Some(0.15),
                ..Material::default()
            }),
        ],
    }
}

/// Blinn–Phong; a point, a directional and a spot light (cut-off and drop-off left at
/// their defaults), and a strong light that is not `on`; the image plane at `d = 2`.
fn blinn_three_lights() -> Scene {
    Scene {
        name: "blinn_three",
        background: [0.2, 0.25, 0.3],
        blinn: true,
        camera: Camera {
            eye: [-3.0, 2.5, 6.0],
            coi: [0.3, 0.5, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 45.0,
            distance: 2.0,
            resolution: [160, 120],
        },
        lights: vec![
            light(
                Kind::Point {
                    position: [3.0, 5.0, 4.0],
                },
                None,
                Some(0.5),
            ),
            light(
                Kind::Directional {
                    direction: [0.5, -1.0, -0.5],
                },
                Some([0.9, 0.9, 1.0]),
                Some(0.3),
            ),
            light(
                Kind::Spot {
                    position: [-2.0, 4.0, 2.0],
                    direction: [0.4, -1.0, -0.4],
                    cut_off: None,
                    drop_off: None,
                },
                Some([1.0, 0.8, 0.6]),
                Some(0.6),
            ),
            Light {
                on: false,
                ..light(
                    Kind::Point {
                        position: [0.0, 3.0, 3.0],
                    },
                    None,
                    Some(5.0),
                )
            },
        ],
        objects: vec![
            sphere(
                [0.0, 1.0, 0.0],
                1.0,
                Material {
                    color: Some([0.3, 0.8, 0.4]),
                    ambient: Some([0.1, 0.3, 0.1]),
                    specular: Some([0.9, 0.9, 0.9]),
                    emissive: None,
                    shininess: Some(0.6),
                },
            ),
            sphere(
                [-1.8, 0.7, 1.2],
                0.6,
                Material {
                    emissive: Some([0.1, 0.1, 0.0]),
                    specular: Some([0.5, 0.4, 0.3]),
                    shininess: Some(0.25),
                    ..Material::default()
                },
            ),
            cuboid(
                [1.2, 0.0, -1.5],
                [2.4, 1.0, -0.3],
                Material {
                    color: Some([0.8, 0.4, 0.2]),
                    specular: Some([0.5, 0.5, 0.5]),
                    shininess: Some(0.2),
                    ..Material::default()
                },
            ),
            floor(Material {
                color: Some([0.6, 0.65, 0.7]),
                ambient: Some([0.25, 0.25, 0.25]),
                specular: Some([0.2, 0.2, 0.2]),
                emissive: None,
                shininess: Some(0.1),
            }),
        ],
    }
}

// ---------------------------------------------------------------------------------------
// The test.
// ---------------------------------------------------------------------------------------

/// How far off a negative check must be: at least this share of the pixels it is about.
const MUST_DISAGREE: f64 = 0.5;

#[test]
fn lit_render_matches_an_independent_reference() {
    let dir = tempfile::tempdir().unwrap();
    // Per mistake, over the scenes: the pixels it is about, and those it gets wrong.
    let mut seen: Vec<(&str, usize, usize)> = vec![];
    for scene in [point_and_directional(), spot(), blinn_three_lights()] {
        let reference_image = reference(&scene, DOCUMENTED);
        let skip = edges(&reference_image);
        let [X, Y] = scene.camera.resolution;
        let total = X * Y;

        // What the comparison covers: shadowed and highlighted pixels off the edges.
        let off_edge = || {
            reference_image
                .iter()
                .zip(&skip)
                .flat_map(|(row, s)| row.iter().zip(s))
                .filter(|(_, skipped)| !**skipped)
                .map(|(px, _)| px)
        };
        let shadowed = off_edge()
            .filter(|px| px.shadowed_light >= 8.0 / 255.0)
            .count();
        let highlighted = off_edge().filter(|px| px.specular >= 0.05).count();
        let lit_surface = off_edge().filter(|px| px.surface.is_some()).count();
        let spot_fall_off = off_edge()
            .filter(|px| px.fall_off_loss >= 8.0 / 255.0)
            .count();
        let zero_power = off_edge()
            .filter(|px| px.zero_power_gain >= 8.0 / 255.0)
            .count();
        println!(
            "{}: {} of {total} pixels compared ({} skipped as edges), {lit_surface} on a \
             surface, {shadowed} in a visible shadow, {highlighted} with a highlight ≥ 0.05, \
             {spot_fall_off} dimmed visibly by a spot's fall-off, {zero_power} lit by 0⁰ = 1",
            scene.name,
            off_edge().count(),
            total - off_edge().count(),
        );
        assert!(shadowed >= 100, "{}: too few shadow pixels", scene.name);
        assert!(
            highlighted >= 20,
            "{}: too few highlight pixels",
            scene.name
        );

        for extra in [&[][..], &["--precision", "f64"][..]] {
            let (image, json) = render(dir.path(), &scene, extra);
            let precision = json["precision"].as_str().unwrap().to_owned();
            if !extra.is_empty() {
                assert_eq!(precision, "f64");
            }
            assert_eq!(
                json["shading"].as_str(),
                Some(if scene.blinn { "blinn_phong" } else { "phong" })
            );
            let c = compare(&image, &reference_image, &skip);
            println!(
                "{} ({precision}): {} compared, max difference {} of 255, {} beyond 1; \
                 {} of the {} skipped edge pixels beyond 1",
                scene.name,
                c.compared,
                c.max_difference,
                c.beyond,
                c.skipped_beyond,
                total - c.compared
            );
            assert!(
                c.compared as f64 >= 0.8 * total as f64,
                "{}: only {} of {total} pixels compared",
                scene.name,
                c.compared
            );
            assert!(
                c.beyond == 0,
                "{} ({precision}): {} pixels differ by more than 1 of 255 (max {}):\n{}",
                scene.name,
                c.beyond,
                c.max_difference,
                c.examples.join("\n")
            );

            if !extra.is_empty() {
                continue;
            }
            // The comparison has teeth: the usual mistakes are seen. Each model keeps the
            // documented edge map, so exactly the same pixels are compared.
            let mistakes = [
                (
                    "ambient k_a instead of 0.2·k_a",
                    Model {
                        ambient_factor: 1.0,
                        ..DOCUMENTED
                    },
                    lit_surface,
                ),
                (
                    "no shadow rays",
                    Model {
                        shadows: false,
                        ..DOCUMENTED
                    },
                    shadowed,
                ),
                (
                    "the other highlight (Phong ↔ Blinn–Phong)",
                    Model {
                        blinn: Some(!scene.blinn),
                        ..DOCUMENTED
                    },
                    highlighted,
                ),
                (
                    "no spot fall-off",
                    Model {
                        fall_off: false,
                        ..DOCUMENTED
                    },
                    spot_fall_off,
                ),
                (
                    "0⁰ = 0 in the highlight",
                    Model {
                        zero_power_zero_is_one: false,
                        ..DOCUMENTED
                    },
                    zero_power,
                ),
            ];
            for (what, model, about) in mistakes {
                let wrong = compare(&image, &reference(&scene, model), &skip);
                match seen.iter_mut().find(|s| s.0 == what) {
                    Some(s) => (s.1, s.2) = (s.1 + about, s.2 + wrong.beyond),
                    None => seen.push((what, about, wrong.beyond)),
                }
                println!(
                    "{}: with {what}, {} pixels beyond 1 (max {}), of {about} it is about",
                    scene.name, wrong.beyond, wrong.max_difference
                );
                assert!(
                    wrong.beyond as f64 >= MUST_DISAGREE * about as f64,
                    "{}: a reference with {what} disagrees on only {} pixels",
                    scene.name,
                    wrong.beyond
                );
            }
        }
    }
    // Every mistake is shown by some scene, on enough pixels to matter.
    assert_eq!(seen.len(), 5);
    for (what, about, wrong) in seen {
        println!("all scenes: with {what}, {wrong} pixels beyond 1, of {about} it is about");
        assert!(about >= 50, "too few pixels would show {what}: {about}");
    }
}
