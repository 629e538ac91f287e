//! The invariants that the fuzz targets (`fuzz/`, cargo-fuzz on nightly) and the
//! property tests (`tests/fuzz_inputs.rs`, stable, in `cargo test`) check on arbitrary
//! input. One file, included by both, so that the two can never check different things.
#![allow(non_snake_case, dead_code)] // D is the lecture's symbol.

use tracer::arch::{Element, Isa};
use tracer::precision::Real;
use tracer::scene::{
    ASPECT_RANGE, FOV_Y_RANGE, MAX_COORDINATE, MAX_PIXELS, MAX_SIDE, MIN_LENGTH, Scene,
};
use tracer::stages::camera::{ImagePlane, camera_frame};
use tracer::stages::rays::direction_camera;
use tracer::stages::render::bvh::Bvh;
use tracer::stages::render::{
    Hits, Kernel, RenderScene, closest_hit, exr_values, render_samples, trace,
};

/// The name fuzzed scenes are reported under.
pub const NAME: &str = "fuzz.toml";

/// Longest message a rejection may print: twenty errors with their snippets (each line
/// cut to 100 characters) come to well under this.
const MAX_MESSAGE_BYTES: usize = 32 * 1024;

/// Any bytes into the scene loader: no panic; a rejection is an input error (exit 2)
/// in which every error names `fuzz.toml:line:col`, prints no control character raw, and
/// is bounded in length; an accepted scene holds only values within the limits.
/// Returns whether the scene was accepted.
pub fn check_scene_bytes(data: &[u8]) -> bool {
    match Scene::parse_bytes(NAME, data.to_vec()) {
        Ok(scene) => {
            check_scene_limits(&scene);
            true
        }
        Err(e) => {
            check_rejection(&e);
            false
        }
    }
}

/// A rejection: exit status 2, every error located, nothing raw or unbounded.
pub fn check_rejection(e: &tracer::error::Error) {
    assert_eq!(e.exit_code(), 2, "{e}");
    let m = e.to_string();
    assert!(m.len() < MAX_MESSAGE_BYTES, "{} bytes of message", m.len());
    for block in m.split("\n\n") {
        let located = block
            .strip_prefix("error: fuzz.toml:")
            .and_then(|rest| rest.split_once(": "))
            .is_some_and(|(at, _)| {
                let mut parts = at.split(':');
                let line = parts.next().and_then(|l| l.parse::<usize>().ok());
                let col = parts.next().and_then(|c| c.parse::<usize>().ok());
                line.is_some() && col.is_some() && parts.next().is_none()
            });
        let summary = block.starts_with("error: fuzz.toml has ");
        assert!(located || summary, "an error without a location:\n{block}");
    }
    assert!(
        !m.chars().any(|c| c.is_control() && c != '\n'),
        "a raw control character in {m:?}"
    );
}

/// Every value of an accepted scene is within the documented limits.
pub fn check_scene_limits(scene: &Scene) {
    let c = &scene.camera;
    let coord = |x: f64| x.is_finite() && x.abs() <= MAX_COORDINATE;
    let length = |x: f64| (MIN_LENGTH..=MAX_COORDINATE).contains(&x);
    for v in [c.eye, c.coi, c.up] {
        assert!(v.to_array().into_iter().all(coord), "{v:?}");
    }
    assert!((FOV_Y_RANGE.0..=FOV_Y_RANGE.1).contains(&c.fov_y));
    assert!(length(c.distance));
    let [x, y] = c.resolution;
    assert!((1..=MAX_SIDE).contains(&x) && (1..=MAX_SIDE).contains(&y));
    assert!(u64::from(x) * u64::from(y) <= MAX_PIXELS);
    if let Some(a) = c.aspect {
        assert!((ASPECT_RANGE.0..=ASPECT_RANGE.1).contains(&a));
    }
    camera_frame(c.eye, c.coi, c.up).expect("an accepted camera has a frame");
    for s in &scene.spheres {
        assert!(s.center.to_array().into_iter().all(coord) && length(s.radius));
        assert!(
            s.color
                .to_array()
                .into_iter()
                .all(|x| x.is_finite() && x >= 0.0)
        );
    }
    for b in &scene.boxes {
        assert!(b.min.to_array().into_iter().all(coord));
        assert!(b.max.to_array().into_iter().all(coord));
        assert!(b.min.cmple(b.max).all());
    }
    let bg = scene.background.to_array();
    assert!(bg.into_iter().all(|x| x.is_finite() && x >= 0.0));
}

/// Reads numbers and choices off the front of the fuzzer's bytes (zeros once they run
/// out), shaped towards the cases that are hard: exact grid values and ties, a
/// log-uniform spread over 10^±8, the limits themselves, and raw bit patterns.
pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    /// The next byte, or 0.
    pub fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    fn bits(&mut self, n: usize) -> u64 {
        (0..n).fold(0, |acc, _| acc << 8 | u64::from(self.byte()))
    }

    /// A number for a scene.
    pub fn number(&mut self) -> f64 {
        match self.byte() % 16 {
            // A grid of quarter units: exact ties, edges, corners, tangents.
            0..=6 => f64::from(self.byte() as i8) / 4.0,
            // Log-uniform magnitudes over 10^[−8, 6], either sign.
            7..=12 => {
                let m = self.bits(2) as f64 / 65536.0 * 2.0 - 1.0;
                let e = i32::from(self.byte() % 15) - 8;
                m * 10f64.powi(e)
            }
            // The limits and their neighbours.
            13 | 14 => {
                let special = [
                    0.0,
                    -0.0,
                    MAX_COORDINATE,
                    -MAX_COORDINATE,
                    MIN_LENGTH,
                    MIN_LENGTH.next_down(),
                    MAX_COORDINATE.next_up(),
                    1.0,
                    -1.0,
                    f64::MIN_POSITIVE,
                ];
                special[usize::from(self.byte()) % special.len()]
            }
            // Anything at all (mostly out of range, which must be rejected).
            _ => f64::from_bits(self.bits(8)),
        }
    }
}

/// A TOML number that reads back as exactly `x` (`NaN` and infinities as TOML spells
/// them).
fn toml_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

fn toml_vec(v: [f64; 3]) -> String {
    format!(
        "[{}, {}, {}]",
        toml_number(v[0]),
        toml_number(v[1]),
        toml_number(v[2])
    )
}

/// The scene text the fuzzer's bytes describe: a camera, up to three spheres and two
/// boxes, a crowd, up to three placed objects (transformed spheres and boxes,
/// cylinders), a tiny image (1…8 pixels a side), either shading.
pub fn scene_text(data: &[u8]) -> String {
    let mut b = Bytes(data);
    let v3 = |b: &mut Bytes<'_>| [b.number(), b.number(), b.number()];
    let eye = v3(&mut b);
    let coi = v3(&mut b);
    let up = v3(&mut b);
    let fov = 1.0 + f64::from(b.byte() % 170);
    let size = [1 + b.byte() % 8, 1 + b.byte() % 8];
    let shading = if b.byte() % 2 == 0 { "flat" } else { "facing" };
    let background = v3(&mut b).map(f64::abs);
    let mut text = format!(
        "shading = \"{shading}\"\nbackground = {}\n[camera]\neye = {}\ncoi = {}\nup = {}\nfov_y = {fov}\nresolution = [{}, {}]\n",
        toml_vec(background),
        toml_vec(eye),
        toml_vec(coi),
        toml_vec(up),
        size[0],
        size[1]
    );
    // Sometimes the image-plane distance and an explicit aspect ratio too.
    if b.byte() % 2 == 1 {
        text += &format!("distance = {}\n", toml_number(b.number().abs()));
    }
    if b.byte() % 2 == 1 {
        text += &format!("aspect = {}\n", toml_number(b.number().abs()));
    }
    // Colours (HDR ones included) on some objects: with facing shading, a huge colour
    // times a zero facing ratio must not make a NaN.
    let color = |b: &mut Bytes<'_>| {
        if b.byte() % 2 == 1 {
            format!("color = {}\n", toml_vec(v3(b).map(f64::abs)))
        } else {
            String::new()
        }
    };
    for _ in 0..b.byte() % 4 {
        let center = v3(&mut b);
        let radius = b.number().abs();
        let color = color(&mut b);
        text += &format!(
            "[[sphere]]\ncenter = {}\nradius = {}\n{color}",
            toml_vec(center),
            toml_number(radius)
        );
    }
    for _ in 0..b.byte() % 3 {
        let min = v3(&mut b);
        // Extents of zero (flat boxes) are as likely as any other grid value.
        let ext = v3(&mut b).map(f64::abs);
        let max = [min[0] + ext[0], min[1] + ext[1], min[2] + ext[2]];
        let color = color(&mut b);
        text += &format!(
            "[[box]]\nmin = {}\nmax = {}\n{color}",
            toml_vec(min),
            toml_vec(max)
        );
    }
    // Sometimes a crowd: up to 15 more spheres in rows one behind the other along the
    // view, so that a tile's BVH walk hands its candidates over in several chunks and culls
    // by the hits it has (`Bvh::walk`). Read last, so that an input that ends before it
    // still means the scene it meant. The step and radius are kept in a range where the
    // crowd is a valid scene whenever the rest is (the checks would reject the whole
    // scene for one bad sphere).
    let crowd = b.byte() % 16;
    if crowd > 0 {
        let finite = |x: f64| if x.is_finite() { x } else { 1.0 };
        let (step, radius) = (
            finite(b.number()).clamp(-4.0, 4.0),
            finite(b.number()).abs().clamp(1e-3, 1e3),
        );
        for k in 0..crowd {
            let across = f64::from(k % 4) - 1.5;
            let c = [
                eye[0] + (coi[0] - eye[0]) * (1.0 + f64::from(k / 4) * step) + across * radius,
                eye[1] + (coi[1] - eye[1]) * (1.0 + f64::from(k / 4) * step),
                eye[2] + (coi[2] - eye[2]) * (1.0 + f64::from(k / 4) * step),
            ];
            text += &format!(
                "[[sphere]]\ncenter = {}\nradius = {}\n",
                toml_vec(c),
                toml_number(radius)
            );
        }
    }
    // Then up to three placed objects — a sphere or box with a transform, or a cylinder
    // with some of its parts — with any numbers in the transform (a zero or huge scale,
    // a zero axis: the checks must refuse what cannot be placed). Read after the crowd,
    // so that older inputs keep the scenes they meant.
    for _ in 0..b.byte() % 4 {
        let kind = b.byte() % 4;
        let (scale, axis, angle, at) = (v3(&mut b), v3(&mut b), b.number(), v3(&mut b));
        let transform = format!(
            "transform = {{ scale = {}, rotate = {{ axis = {}, angle = {} }}, translate = {} }}\n",
            toml_vec(scale),
            toml_vec(axis),
            toml_number(angle),
            toml_vec(at)
        );
        let color = color(&mut b);
        text += &match kind {
            0 => format!("[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n{transform}{color}"),
            1 => format!("[[box]]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n{transform}{color}"),
            kind => {
                let bits = b.byte();
                let names: &[(&str, u8)] = if kind == 2 {
                    &[("sides", 1), ("top", 2), ("bottom", 4)]
                } else {
                    &[("sides", 1), ("bottom", 4)]
                };
                let parts: Vec<&str> = names
                    .iter()
                    .filter(|(_, bit)| bits & bit != 0)
                    .map(|(p, _)| *p)
                    .collect();
                let table = if kind == 2 { "cylinder" } else { "cone" };
                format!("[[{table}]]\nparts = {parts:?}\n{transform}{color}")
            }
        };
    }
    text
}

/// The scene the bytes describe, through the scene checks; on an accepted one, the
/// kernel invariants at both precisions. Returns whether the scene was accepted.
pub fn check_kernels_on_bytes(data: &[u8]) -> bool {
    let text = scene_text(data);
    let scene = match Scene::parse(NAME, &text) {
        Ok(scene) => scene,
        Err(e) => {
            check_rejection(&e);
            return false;
        }
    };
    check_scene_limits(&scene);
    check_kernels::<f32>(&scene, &text);
    check_kernels::<f64>(&scene, &text);
    true
}

/// The teaching loop's hits, row 0 at the top as [`Hits`] keeps them, checked as they
/// come: no NaN, `t ≥ 0` on every hit (`text` names the scene in a failure).
pub fn teaching_loop<T: Real>(rs: &RenderScene<T>, plane: &ImagePlane<T>, text: &str) -> Hits<T> {
    let (x, y) = (plane.X, plane.Y);
    let mut t = Vec::new();
    let mut id = Vec::new();
    for r in 0..y {
        for i in 0..x {
            let D = direction_camera(plane, i, y - 1 - r);
            match closest_hit(rs, plane.e, D) {
                Some((hit, k)) => {
                    let h = hit.to_f64();
                    // t = 0 is a hit at the eye: an eye on a box's face (docs: slab3d).
                    assert!(
                        h.is_finite() && h >= 0.0,
                        "t = {h} at ({i}, {r}) in\n{text}"
                    );
                    t.push(hit);
                    id.push(k as i32);
                }
                None => {
                    t.push(T::INFINITY);
                    id.push(-1);
                }
            }
        }
    }
    Hits { X: x, Y: y, t, id }
}

/// The packet kernel on every instruction set, with and without the BVH, is bit for
/// bit the teaching loop; no image channel is NaN.
fn check_kernels<T: Element>(scene: &Scene, text: &str) {
    let c = &scene.camera;
    let frame = camera_frame(c.eye, c.coi, c.up).unwrap();
    let plane = ImagePlane::<T>::new(c, &frame);
    let rs = RenderScene::<T>::new(scene);
    let want = teaching_loop(&rs, &plane, text);
    let bvh = Bvh::build(&rs, plane.e);
    for isa in Isa::available() {
        for accel in [None, Some(&bvh)] {
            let (got, _) = trace(&rs, &plane, Kernel::Packet(isa), accel, &|| ());
            for k in 0..want.t.len() {
                assert!(
                    got.id[k] == want.id[k]
                        && got.t[k].to_f64().to_bits() == want.t[k].to_f64().to_bits(),
                    "{} {isa} bvh={}: pixel {k}: ({:?}, {}) against the loop's ({:?}, {})\n{text}",
                    T::NAME,
                    accel.is_some(),
                    got.t[k],
                    got.id[k],
                    want.t[k],
                    want.id[k]
                );
            }
        }
    }
    check_lecture_lanes(&rs, &plane, text);
    // render.lecture.png: the lecture forms on every instruction set's lanes, with and
    // without the BVH, are the scalar lecture loop's.
    let srgb = tracer::output::colormap::PngEncoding::Srgb;
    let lecture = |bvh, kernel| {
        tracer::stages::render::lecture_render(&rs, &plane, &want, srgb, bvh, kernel)
            .map(|(img, d)| (img.into_raw(), d))
    };
    let scalar = lecture(None, Kernel::Scalar);
    for isa in Isa::available() {
        for accel in [None, Some(&bvh)] {
            assert!(
                lecture(accel, Kernel::Packet(isa)) == scalar,
                "{} {isa} bvh={}: the lecture render differs from the scalar loop\n{text}",
                T::NAME,
                accel.is_some()
            );
        }
    }
    for s in render_samples(&rs, &plane) {
        let v = exr_values(&s);
        assert!(v.iter().all(|x| !x.is_nan()), "NaN in {v:?}\n{text}");
    }
}

/// The lecture forms on every instruction set's lanes ([`LectureTile`]) against the
/// scalar lecture loop, pixel by pixel: the same `t` bits and the same object, over every
/// object and over the odd ids alone (`text` names the scene in a failure).
///
/// [`LectureTile`]: tracer::stages::render::packet::LectureTile
pub fn check_lecture_lanes<T: Element>(rs: &RenderScene<T>, plane: &ImagePlane<T>, text: &str) {
    use tracer::stages::render::packet::{LectureScene, LectureTile};
    use tracer::stages::render::{closest_hit_lecture, closest_hit_lecture_among};
    let (x, y) = (plane.X, plane.Y);
    let dirs: Vec<_> = (0..y)
        .flat_map(|r| (0..x).map(move |i| (i, y - 1 - r)))
        .map(|(i, j)| tracer::stages::rays::direction_lecture(plane, i, j))
        .collect();
    let objects = (rs.spheres.len() + rs.boxes.len()) as u32;
    let odd: Vec<u32> = (0..objects).filter(|k| k % 2 == 1).collect();
    let ls = LectureScene::new(rs, plane.e);
    for isa in Isa::available() {
        for ids in [None, Some(&odd[..])] {
            let (mut t, mut id) = (vec![T::ZERO; dirs.len()], vec![0u32; dirs.len()]);
            T::dispatch(
                isa,
                LectureTile {
                    scene: &ls,
                    dirs: &dirs,
                    cols: x as usize,
                    ids,
                    t: &mut t,
                    id: &mut id,
                },
            );
            for (k, &D) in dirs.iter().enumerate() {
                let want = match ids {
                    None => closest_hit_lecture(rs, plane.e, D),
                    Some(ids) => {
                        closest_hit_lecture_among(rs, plane.e, D, ids.iter().map(|&i| i as usize))
                    }
                };
                let got = (id[k] != u32::MAX).then(|| (t[k], id[k] as usize));
                let same = match (got, want) {
                    (None, None) => true,
                    (Some((a, i)), Some((b, j))) => {
                        i == j && a.to_f64().to_bits() == b.to_f64().to_bits()
                    }
                    _ => false,
                };
                assert!(
                    same,
                    "{} {isa} ids={:?}: lecture pixel {k}: {got:?} against the loop's {want:?}\n{text}",
                    T::NAME,
                    ids.map(|i| i.len())
                );
            }
        }
    }
}

/// Any reference and submission into `tracer compare`, in memory (`assignment` picks
/// no rules or one assignment's): no panic; bad input is an input error (exit 2) that
/// starts with `error: ` and names a file, prints no control character raw and is
/// bounded in length; a verdict scores at most its total, and a pass is every pixel
/// right. Returns whether a verdict was reached.
pub fn check_compare_bytes(reference: &[u8], submission: &[u8], assignment: Option<u32>) -> bool {
    use tracer::compare::{CompareConfig, Input, Rules, grade_input, load_reference_from};
    let rules = Rules::of(&CompareConfig {
        assignment,
        ..CompareConfig::default()
    })
    .expect("the rules of every assignment are valid");
    let rejected = |e: tracer::error::Error| {
        assert_eq!(e.exit_code(), 2, "{e}");
        let m = e.to_string();
        assert!(m.starts_with("error: "), "{m}");
        assert!(
            m.contains("ref.jsonl") || m.contains("sub.jsonl") || m.contains("assignment"),
            "no file named: {m}"
        );
        assert!(m.len() < MAX_MESSAGE_BYTES, "{} bytes of message", m.len());
        assert!(
            !m.chars().any(|c| c.is_control() && c != '\n'),
            "a raw control character in {m:?}"
        );
        false
    };
    let input = |name: &str, bytes: &[u8]| {
        Input::new(name.to_string(), std::io::Cursor::new(bytes.to_vec()))
    };
    let loaded = match input("ref.jsonl", reference).and_then(|i| load_reference_from(i, &rules)) {
        Ok(l) => l,
        Err(e) => return rejected(e),
    };
    match input("sub.jsonl", submission)
        .and_then(|i| grade_input(&loaded, "ref.jsonl", i, &rules, None))
    {
        Ok(o) => {
            assert!(o.right <= o.total, "{} of {}", o.right, o.total);
            if o.pass {
                assert_eq!(o.right, o.total, "a pass with pixels wrong:\n{}", o.text);
                assert!(o.reason.is_empty());
            } else {
                assert!(
                    !o.reason.is_empty(),
                    "a failure without a reason:\n{}",
                    o.text
                );
            }
            assert!(o.json.get("pass").is_some());
            true
        }
        Err(e) => rejected(e),
    }
}

/// The cargo-fuzz target's input, `[rules][reference length, u32 LE][reference]
/// [submission]`, into [`check_compare_bytes`]; `rules` picks no rules (0) or an
/// assignment's (1–7).
pub fn check_compare_input(data: &[u8]) -> bool {
    let Some((&rules, rest)) = data.split_first() else {
        return false;
    };
    let Some((len, rest)) = rest.split_first_chunk::<4>() else {
        return false;
    };
    let len = (u32::from_le_bytes(*len) as usize).min(rest.len());
    let (reference, submission) = rest.split_at(len);
    let assignment = match rules % 8 {
        0 => None,
        n => Some(u32::from(n)),
    };
    check_compare_bytes(reference, submission, assignment)
}
