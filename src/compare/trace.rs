//! Trace comparison: a student's per-pixel values (JSON Lines as `--pixels` writes
//! them, `--pixel --json` objects, or one JSON array of them) against the tracer's,
//! quantity by quantity in the lecture's order, naming the first that differs and the
//! formula to check.
//!
//! The reference is read whole and indexed by pixel (each trace is parsed again when a
//! submitted pixel asks for it); the submission is read one trace at a time and never
//! held, so a hostile submission costs the memory of its largest trace, whatever its
//! size. What is kept of it is bounded: the first [`MAX_LISTED`] differences, counts,
//! and one line number per reference pixel (for duplicates).

use std::collections::{BTreeSet, HashMap};
use std::io::BufRead;
use std::path::Path;

use serde_json::Value;

use super::jsonl::Items;
use super::mistakes::{self, Mistake};
use crate::error::{Error, Result};
use crate::scene::printable_path;

/// The lecture's quantities in its order: where each is in a trace object, and the
/// formula a student should check when it differs. Per-object quantities are under
/// `objects[k]`, matched by `index`.
pub const QUANTITIES: &[(&str, &str)] = &[
    ("camera.N", "N = e − COI"),
    ("camera.n", "n = N / |N|"),
    ("camera.U", "U = V_up × n"),
    ("camera.u", "u = U / |U|"),
    ("camera.v", "v = n × u"),
    ("camera.d", "d, the image-plane distance"),
    ("camera.H", "H = 2·d·tan(θv/2)"),
    ("camera.W", "W = H·aspect"),
    ("camera.C", "C = e − d·n"),
    ("camera.L", "L = C − u·W/2 − v·H/2"),
    ("ray.origin", "the ray starts at e"),
    (
        "ray.s",
        "s = L + u·(i+½)·W/X + v·(j+½)·H/Y (or --pixel-at corner: s = L + u·i·W/X + v·j·H/Y)",
    ),
    ("ray.direction_lecture", "D = s − e"),
    (
        "ray.direction",
        "D = −d·n + u·((i+½)·W/X − W/2) + v·((j+½)·H/Y − H/2)",
    ),
];

/// Per-object quantities, in order, with their formulas.
pub const OBJECT_QUANTITIES: &[(&str, &str)] = &[
    ("a", "a = D·D"),
    ("b", "b = 2·D·(e − c)"),
    ("c_prime", "c' = (e − c)·(e − c) − R²"),
    ("disc", "disc = b² − 4ac'"),
    (
        "case",
        "disc < 0: miss, disc = 0: graze, disc > 0: two roots",
    ),
    ("roots", "t = (−b ± √disc) / 2a, smaller first"),
    (
        "x",
        "the x-slab interval [t1, t2] = sorted((x1 − o.x)/D.x, (x2 − o.x)/D.x)",
    ),
    ("y", "the y-slab interval, as x"),
    ("z", "the z-slab interval, as x"),
    ("tnear", "tnear = the largest entry t1"),
    ("tfar", "tfar = the smallest exit t2"),
    (
        "t",
        "the kept t: the smallest root > 0, or tnear (tfar from inside); none when tnear > tfar or tfar < 0",
    ),
];

/// The closing quantities: the nearest hit and the pixel's colour.
pub const HIT_QUANTITIES: &[(&str, &str)] = &[
    (
        "hit.index",
        "the nearest object over all of them (smallest t > 0)",
    ),
    ("hit.t", "the nearest t over all objects"),
    ("hit.point", "p(t) = e + t·D"),
    ("hit.normal", "the unit normal at the hit point"),
    ("render.color", "the hit object's colour, or the background"),
];

/// The keys a trace object may have at its top level (`tracer --pixel --json`).
pub const TOP_KEYS: &[&str] = &[
    "pixel",
    "precision",
    "pixel_at",
    "resolution",
    "camera",
    "ray",
    "objects",
    "hit",
    "render",
];
/// The keys of `camera`.
pub const CAMERA_KEYS: &[&str] = &["N", "n", "U", "u", "v", "d", "H", "W", "C", "L"];
/// The keys of `ray`.
pub const RAY_KEYS: &[&str] = &["origin", "s", "direction", "direction_lecture"];
/// The keys of a sphere in `objects`.
pub const SPHERE_KEYS: &[&str] = &[
    "kind",
    "index",
    "center",
    "radius",
    "a",
    "b",
    "c_prime",
    "disc",
    "disc_bound",
    "case",
    "roots",
    "t",
    "eye_inside",
    "disc_lecture",
    "case_lecture",
    "roots_lecture",
    "t_lecture",
];
/// The keys of a box in `objects`.
pub const BOX_KEYS: &[&str] = &[
    "kind",
    "index",
    "min",
    "max",
    "x",
    "y",
    "z",
    "tnear",
    "tfar",
    "t",
    "hit",
    "verdict",
    "face",
    "tnear_lecture",
    "tfar_lecture",
    "t_lecture",
    "verdict_lecture",
];
/// The keys of `hit`.
pub const HIT_KEYS: &[&str] = &["index", "kind", "t", "point", "normal"];
/// The keys of `render`.
pub const RENDER_KEYS: &[&str] = &["color", "id", "shading"];

/// Names students use for the tracer's quantities, and the tracer's name for each.
const ALIASES: &[(&str, &str)] = &[
    ("discriminant", "disc"),
    ("delta", "disc"),
    ("c", "c_prime` (the constant term c'; the centre is `center"),
    ("cprime", "c_prime"),
    ("t0", "roots"),
    ("t1", "roots"),
    ("tmin", "tnear"),
    ("tmax", "tfar"),
    ("eye", "origin"),
    ("colour", "color"),
];

/// At most this many differing pixels are listed (all of them are counted).
pub const MAX_LISTED: usize = 20;

/// A trace larger than this is not read (a 640 × 480 dump of the default scene is 698
/// MB).
pub const MAX_TRACE_BYTES: usize = super::MAX_TRACE_BYTES;

/// One pixel whose values differ.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Difference {
    /// `[i, j]`.
    pub pixel: [u64; 2],
    /// The line of the submission it is on.
    pub line: usize,
    /// The first quantity that differs, in the lecture's order (`camera.u`,
    /// `objects[0].disc`).
    pub quantity: String,
    /// The tracer's value.
    pub expected: Value,
    /// The submission's.
    pub got: Value,
    /// The formula to check.
    pub check: String,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pixel ({},{}): {} differs: expected {}, got {} — check {}",
            self.pixel[0],
            self.pixel[1],
            self.quantity,
            show(&self.expected),
            show(&self.got),
            self.check
        )
    }
}

/// Something wrong with what a submission carries (not its numbers): a key the tracer
/// does not know, a required quantity left out, an object that is not in the scene.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Problem {
    /// The quantity or key, generic over objects (`objects[].cprime`).
    pub quantity: String,
    /// What is wrong, for a student.
    pub message: String,
    /// The first pixel it is seen on.
    pub pixel: [u64; 2],
    /// The line of that pixel.
    pub line: usize,
    /// How many pixels have it.
    pub pixels: usize,
    /// The last pixel counted (a pixel is counted once, whatever its objects).
    #[serde(skip)]
    last: [u64; 2],
}

/// Count `quantity` (generic) wrong on pixel `p`, one entry per quantity, each pixel
/// once.
fn add_problem(
    problems: &mut Vec<Problem>,
    quantity: String,
    message: impl FnOnce() -> String,
    p: [u64; 2],
    line: usize,
) {
    match problems.iter_mut().find(|q| q.quantity == quantity) {
        Some(q) if q.last == p => {}
        Some(q) => {
            q.pixels += 1;
            q.last = p;
        }
        None => problems.push(Problem {
            quantity,
            message: message(),
            pixel: p,
            line,
            pixels: 1,
            last: p,
        }),
    }
}

/// Pixels of one kind, counted, with the first few.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PixelList {
    /// How many.
    pub count: usize,
    /// The first [`PixelList::SHOWN`], with their submission lines (0 for a reference
    /// pixel the submission lacks).
    pub first: Vec<([u64; 2], usize)>,
}

impl PixelList {
    /// How many are kept to show.
    pub const SHOWN: usize = 5;

    fn add(&mut self, pixel: [u64; 2], line: usize) {
        self.count += 1;
        if self.first.len() < Self::SHOWN {
            self.first.push((pixel, line));
        }
    }

    fn shown(&self) -> String {
        let shown: Vec<String> = self
            .first
            .iter()
            .map(|(p, _)| format!("({},{})", p[0], p[1]))
            .collect();
        let more = if self.count > self.first.len() {
            ", …"
        } else {
            ""
        };
        format!("{}{more}", shown.join(", "))
    }
}

/// A known mistake that explains the submission's differences.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Recognised {
    /// Its short name (`rows_from_top`).
    pub mistake: &'static str,
    /// The line a student reads.
    pub message: String,
    /// Differing pixels it explains, of those it was tried on.
    pub explained: usize,
    /// Differing pixels it was tried on.
    pub tried: usize,
}

/// The result of comparing traces.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct TraceDiff {
    /// Pixels the reference traces.
    pub reference_pixels: usize,
    /// Traces in the submission.
    pub pixels: usize,
    /// Reference pixels the submission has right: submitted once, every required
    /// quantity given, every quantity given within the tolerance, no unknown key.
    pub right: usize,
    /// Submitted pixels with a value beyond the tolerance.
    pub differ: usize,
    /// The first [`MAX_LISTED`] of them, each with its first difference.
    pub differences: Vec<Difference>,
    /// A known mistake that explains (nearly) every difference.
    pub mistake: Option<Recognised>,
    /// The quantities every pixel must carry.
    pub required: Vec<String>,
    /// What is wrong with what the submission carries, one entry a kind.
    pub problems: Vec<Problem>,
    /// Reference pixels the submission does not have.
    pub missing_pixels: PixelList,
    /// Submitted pixels outside the image.
    pub outside: PixelList,
    /// Submitted pixels inside the image that the reference did not trace.
    pub unmatched: PixelList,
    /// Submitted pixels that carry none of the reference's quantities.
    pub empty_pixels: PixelList,
    /// Quantities the reference has and the submission never carries (not graded).
    pub not_graded: Vec<String>,
    /// Quantities the submission carries and the reference lacks (made with fewer
    /// stages: not graded).
    pub not_in_reference: Vec<String>,
    /// Quantities compared, over all pixels.
    pub compared: usize,
    /// Of them, within the tolerance.
    pub agreed: usize,
    /// The relative tolerance.
    pub tolerance: f64,
    /// The tolerance as it was written (`1e-4`).
    pub tolerance_text: String,
    /// The image's size, when the reference gives it.
    pub resolution: Option<[u64; 2]>,
}

impl TraceDiff {
    /// Every reference pixel is submitted once and right, nothing else is submitted, and
    /// something was graded.
    pub fn pass(&self) -> bool {
        self.differ == 0
            && self.problems.is_empty()
            && self.missing_pixels.count == 0
            && self.outside.count == 0
            && self.unmatched.count == 0
            && self.empty_pixels.count == 0
            && self.compared > 0
    }

    /// The first reason the submission fails, in one line (for a score sheet).
    pub fn first_reason(&self) -> String {
        if let Some(m) = &self.mistake {
            return m.message.clone();
        }
        if let Some(p) = self.problems.first() {
            return format!(
                "pixel ({},{}): {} (line {})",
                p.pixel[0], p.pixel[1], p.message, p.line
            );
        }
        if let Some(d) = self.differences.first() {
            return d.to_string();
        }
        if let Some(text) = self.pixel_lines().into_iter().next() {
            return text;
        }
        if self.compared == 0 {
            return "nothing to grade: no quantity of the reference is in the submission"
                .to_string();
        }
        String::new()
    }

    /// Lines about pixels that are missing, outside, unmatched or empty.
    fn pixel_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if self.outside.count > 0 {
            let size = self
                .resolution
                .map(|[x, y]| format!("{x} × {y}"))
                .unwrap_or_default();
            let (p, line) = self.outside.first[0];
            lines.push(format!(
                "pixel ({},{}) (line {line}) is outside the {size} image{}: i counts 0 … X − 1 from the left, j 0 … Y − 1 from the bottom",
                p[0],
                p[1],
                if self.outside.count > 1 {
                    format!(", and {} more pixels are", self.outside.count - 1)
                } else {
                    String::new()
                }
            ));
        }
        if self.missing_pixels.count > 0 {
            lines.push(format!(
                "{} reference {} not in the submission: {}",
                self.missing_pixels.count,
                if self.missing_pixels.count == 1 {
                    "pixel is"
                } else {
                    "pixels are"
                },
                self.missing_pixels.shown()
            ));
        }
        if self.unmatched.count > 0 {
            lines.push(format!(
                "{} submitted {} not among the reference's: {} (the assignment asks for {})",
                self.unmatched.count,
                if self.unmatched.count == 1 {
                    "pixel is"
                } else {
                    "pixels are"
                },
                self.unmatched.shown(),
                if self.reference_pixels == 1 {
                    "one pixel".to_string()
                } else {
                    format!("{} pixels", self.reference_pixels)
                }
            ));
        }
        if self.empty_pixels.count > 0 {
            lines.push(format!(
                "{} submitted pixels carry none of the reference's quantities: {}",
                self.empty_pixels.count,
                self.empty_pixels.shown()
            ));
        }
        lines
    }

    /// The report a student reads: a summary line, then what is wrong.
    pub fn text(&self, test: &str, reference: &str) -> String {
        let mut lines = vec![format!(
            "compare: {test} against {reference} — {} of {} pixels right ({} of {} quantities within the relative tolerance {})",
            self.right, self.reference_pixels, self.agreed, self.compared, self.tolerance_text
        )];
        if !self.required.is_empty() {
            lines.push(format!("required: {}", self.required.join(", ")));
        }
        if let Some(m) = &self.mistake {
            lines.push(format!("likely mistake: {}", m.message));
        }
        for p in &self.problems {
            lines.push(format!(
                "pixel ({},{}) (line {}): {}{}",
                p.pixel[0],
                p.pixel[1],
                p.line,
                p.message,
                if p.pixels > 1 {
                    format!(" — and in {} more pixels", p.pixels - 1)
                } else {
                    String::new()
                }
            ));
        }
        for d in &self.differences {
            lines.push(d.to_string());
        }
        if self.differ > self.differences.len() {
            lines.push(format!(
                "… and {} more pixels differ ({} in all)",
                self.differ - self.differences.len(),
                self.differ
            ));
        }
        lines.extend(self.pixel_lines());
        if !self.not_graded.is_empty() {
            lines.push(format!(
                "not graded (the submission never gives them): {}",
                self.not_graded.join(", ")
            ));
        }
        if !self.not_in_reference.is_empty() {
            lines.push(format!(
                "not graded (the reference does not have them; make it with the stage that computes them): {}",
                self.not_in_reference.join(", ")
            ));
        }
        if self.compared == 0 && self.pixels > 0 {
            lines.push(
                "nothing to grade: no quantity of the reference is in the submission".to_string(),
            );
        }
        if self.pixels == 0 {
            lines.push("the submission holds no trace: it is empty".to_string());
        }
        lines.join("\n")
    }
}

/// The quantity names `--require` takes: `camera.u`, `ray.s`, `objects.disc` (every
/// object of the reference that has a `disc`), `hit` (the hit or `null`), `hit.t`,
/// `render.color`.
pub fn requirement_names() -> Vec<String> {
    QUANTITIES
        .iter()
        .map(|(p, _)| p.to_string())
        .chain(
            OBJECT_QUANTITIES
                .iter()
                .map(|(q, _)| format!("objects.{q}")),
        )
        .chain(std::iter::once("hit".to_string()))
        .chain(HIT_QUANTITIES.iter().map(|(p, _)| p.to_string()))
        .collect()
}

/// Check `--require`'s names; an unknown one is an error with the closest name.
pub fn check_requirements(names: &[String]) -> Result<Vec<String>> {
    let known = requirement_names();
    let known_refs: Vec<&str> = known.iter().map(String::as_str).collect();
    let mut out = Vec::new();
    for name in names {
        let name = name.trim();
        if name.is_empty() {
            continue;
        }
        if !known.iter().any(|k| k == name) {
            let hint = crate::suggest::closest(name, &known_refs)
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            return Err(Error::Input(format!(
                "error: --require: `{}` is not a quantity of a trace{hint}; the quantities are {}",
                crate::scene::printable(name, 60),
                known.join(", ")
            )));
        }
        if !out.iter().any(|o: &String| o == name) {
            out.push(name.to_string());
        }
    }
    Ok(out)
}

pub use crate::pixels::pixel_of;

/// A pixel coordinate or object index in JSON (the rule of [`pixel_of`]).
fn whole(x: &Value) -> Option<u64> {
    crate::pixels::json_coordinate(x)
}

/// The value at a dotted path (`camera.u`, `hit.t`).
fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, key| v.get(key))
}

/// Whether two values agree: numbers within `tol` relative (`|got − expected| ≤
/// tol·max(|expected|, 1)`: relative for magnitudes over 1, absolute under), arrays
/// element by element, `"inf"` and `null` exactly, other values equal (strings without
/// regard to case).
pub fn agrees(expected: &Value, got: &Value, tol: f64) -> bool {
    match (expected, got) {
        (Value::Number(a), Value::Number(b)) => match (a.as_f64(), b.as_f64()) {
            (Some(a), Some(b)) => (a - b).abs() <= tol * a.abs().max(1.0),
            _ => false,
        },
        (Value::Array(a), Value::Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| agrees(x, y, tol))
        }
        (Value::String(a), Value::String(b)) => a.eq_ignore_ascii_case(b),
        (a, b) => a == b,
    }
}

/// Every quantity, in the lecture's order, with its path and formula, for one
/// reference trace (its objects by index). `hit` stands for itself, where it is `null`
/// on one side only (a hit where there is none, or none where there is one).
fn quantities(reference: &Value) -> Vec<(String, &'static str)> {
    let mut out: Vec<(String, &'static str)> = QUANTITIES
        .iter()
        .map(|&(p, f)| (p.to_string(), f))
        .collect();
    if let Some(objects) = reference.get("objects").and_then(Value::as_array) {
        for (k, o) in objects.iter().enumerate() {
            let index = o.get("index").and_then(Value::as_u64).unwrap_or(k as u64);
            for &(q, f) in OBJECT_QUANTITIES {
                if o.get(q).is_some() {
                    out.push((format!("objects[{index}].{q}"), f));
                }
            }
        }
    }
    out.push((
        "hit".to_string(),
        "the nearest hit over all objects, or none",
    ));
    out.extend(HIT_QUANTITIES.iter().map(|&(p, f)| (p.to_string(), f)));
    out
}

/// The object of a trace whose `index` is `k` — by position only in a list that gives
/// no indices.
fn object(v: &Value, k: u64) -> Option<&Value> {
    let objects = v.get("objects")?.as_array()?;
    if objects.iter().any(|o| o.get("index").is_some()) {
        objects
            .iter()
            .find(|o| o.get("index").and_then(whole) == Some(k))
    } else {
        objects.get(usize::try_from(k).ok()?)
    }
}

/// The value at a quantity's path: `objects[k].q` finds the object whose `index` is
/// `k`.
pub fn lookup<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    if let Some(rest) = path.strip_prefix("objects[") {
        let (k, q) = rest.split_once("].")?;
        return object(v, k.parse().ok()?)?.get(q);
    }
    at(v, path)
}

/// `objects[3].disc` → `objects[].disc`: a quantity whatever the object.
fn generic(path: &str) -> String {
    match (path.find('['), path.find(']')) {
        (Some(a), Some(b)) => format!("{}[]{}", &path[..a], &path[b + 1..]),
        _ => path.to_string(),
    }
}

/// A requirement's name for a path: `objects[3].disc` → `objects.disc`.
fn requirement_of(path: &str) -> String {
    match (path.find('['), path.find("].")) {
        (Some(a), Some(b)) => format!("{}.{}", &path[..a], &path[b + 2..]),
        _ => path.to_string(),
    }
}

/// A value as a student reads it: numbers in full, vectors as `(x, y, z)`, strings in
/// quotes (so that the string "1" does not read as the number 1), `null` as none.
pub fn show(v: &Value) -> String {
    match v {
        Value::Array(items) => format!(
            "({})",
            items.iter().map(show).collect::<Vec<_>>().join(", ")
        ),
        Value::String(s) => format!("{:?}", crate::scene::printable(s, 60)),
        Value::Null => "none (null)".to_string(),
        // Whole numbers without the trailing `.0` JSON gives floats: (1, 0, 0).
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{}", x as i64),
            _ => n.to_string(),
        },
        Value::Object(_) => "an object".to_string(),
        other => other.to_string(),
    }
}

/// "did you mean" for a key a student wrote, among the keys of its place.
fn did_you_mean(key: &str, known: &[&str]) -> String {
    let lower = key.to_lowercase();
    if let Some((_, to)) = ALIASES.iter().find(|(from, _)| *from == lower) {
        let target = to.split('`').next().unwrap_or(to);
        if known.contains(&target) {
            return format!(" — did you mean `{to}`?");
        }
    }
    crate::suggest::closest(key, known)
        .map(|k| format!(" — did you mean `{k}`?"))
        .unwrap_or_default()
}

/// The first thing wrong with the keys of submission trace `t` against reference
/// trace `r`: a key the tracer never writes, an object that is not in the scene, a
/// box's key on a sphere. Keys the tracer knows but this reference lacks go to
/// `absent`.
fn check_keys(r: &Value, t: &Value, absent: &mut BTreeSet<String>) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let Some(map) = t.as_object() else {
        return out;
    };
    for (key, value) in map {
        if !TOP_KEYS.contains(&key.as_str()) {
            out.push((
                key.clone(),
                format!(
                    "`{}` is not a key of a trace{}",
                    crate::scene::printable(key, 40),
                    did_you_mean(key, TOP_KEYS)
                ),
            ));
            continue;
        }
        let place: Option<&[&str]> = match key.as_str() {
            "camera" => Some(CAMERA_KEYS),
            "ray" => Some(RAY_KEYS),
            "hit" => Some(HIT_KEYS),
            "render" => Some(RENDER_KEYS),
            _ => None,
        };
        if let (Some(known), Some(inner)) = (place, value.as_object()) {
            for k in inner.keys() {
                let path = format!("{key}.{k}");
                if !known.contains(&k.as_str()) {
                    out.push((
                        path,
                        format!(
                            "`{key}.{}` is not a quantity of a trace{}",
                            crate::scene::printable(k, 40),
                            did_you_mean(k, known)
                        ),
                    ));
                    continue;
                }
                if r.get(key).and_then(|v| v.get(k)).is_none() && !r[key.as_str()].is_null() {
                    absent.insert(path);
                }
            }
            if r.get(key).is_none() {
                absent.insert(key.clone());
            }
        }
        if key == "objects" {
            check_objects(r, value, absent, &mut out);
        }
    }
    out
}

/// [`check_keys`] for the `objects` list.
fn check_objects(
    r: &Value,
    objects: &Value,
    absent: &mut BTreeSet<String>,
    out: &mut Vec<(String, String)>,
) {
    let Some(list) = objects.as_array() else {
        out.push((
            "objects".to_string(),
            "`objects` must be a list, one entry an object with its `index`".to_string(),
        ));
        return;
    };
    let reference = r.get("objects").and_then(Value::as_array);
    let count = reference.map_or(0, Vec::len);
    let indexed = list.iter().any(|o| o.get("index").is_some());
    for (position, o) in list.iter().enumerate() {
        let Some(entry) = o.as_object() else {
            out.push((
                "objects[]".to_string(),
                format!("objects entry {position} is not an object"),
            ));
            continue;
        };
        let index = if indexed {
            match o.get("index").map(whole) {
                Some(Some(k)) => k,
                _ => {
                    out.push((
                        "objects[].index".to_string(),
                        format!(
                            "objects entry {position} needs an `index`, a whole number (the object's id: spheres first, then boxes, in file order)"
                        ),
                    ));
                    continue;
                }
            }
        } else {
            position as u64
        };
        let Some(ro) = object(r, index) else {
            if count == 0 {
                absent.insert("objects[]".to_string());
                continue;
            }
            out.push((
                "objects[].index".to_string(),
                format!(
                    "object {index} is not in the scene: its objects are 0 … {} (spheres first, then boxes, in file order)",
                    count - 1
                ),
            ));
            continue;
        };
        let is_box = ro.get("kind").and_then(Value::as_str) == Some("box");
        let (known, other, kind, other_kind) = if is_box {
            (BOX_KEYS, SPHERE_KEYS, "box", "sphere")
        } else {
            (SPHERE_KEYS, BOX_KEYS, "sphere", "box")
        };
        for k in entry.keys() {
            if known.contains(&k.as_str()) {
                continue;
            }
            let path = format!("objects[{index}].{}", crate::scene::printable(k, 40));
            let message = if other.contains(&k.as_str()) {
                format!(
                    "`{path}`: object {index} is a {kind}, which has no `{k}` (a {other_kind}'s quantity; objects are numbered spheres first, then boxes)"
                )
            } else {
                format!(
                    "`{path}` is not a quantity of a {kind}{}",
                    did_you_mean(k, known)
                )
            };
            out.push((generic(&path), message));
        }
        if let Some(kind_given) = o.get("kind").and_then(Value::as_str)
            && !kind_given.eq_ignore_ascii_case(kind)
        {
            out.push((
                "objects[].kind".to_string(),
                format!(
                    "object {index} is a {kind}, not a {}",
                    crate::scene::printable(kind_given, 20)
                ),
            ));
        }
    }
}

/// The tracer's trace file, indexed by pixel: its text, and where each pixel's trace
/// is in it.
pub struct Reference {
    name: String,
    text: String,
    /// Each trace's byte range and its line and column.
    entries: Vec<(std::ops::Range<usize>, (usize, usize))>,
    by_pixel: HashMap<[u64; 2], usize>,
    /// The reference's pixels, in its order.
    order: Vec<[u64; 2]>,
    /// The largest trace, bytes.
    largest: usize,
    /// The image size, from the first trace (older files may lack it).
    pub resolution: Option<[u64; 2]>,
}

/// The pixel of a trace as the tracer writes it (`{"pixel":[I,J],…`), read without
/// parsing the rest; `None` for anything else.
fn quick_pixel(text: &str) -> Option<[u64; 2]> {
    let rest = text.strip_prefix("{\"pixel\":[")?;
    let (i, rest) = rest.split_once(',')?;
    let (j, _) = rest.split_once(']')?;
    let digits = |s: &str| {
        (!s.is_empty() && s.len() < 11 && s.bytes().all(|b| b.is_ascii_digit()))
            .then(|| s.parse::<u64>().ok())
            .flatten()
    };
    Some([digits(i)?, digits(j)?])
}

impl Reference {
    /// Read and index a reference trace file.
    pub fn read(path: &Path) -> Result<Reference> {
        let bytes = crate::scene::read_capped_as(path, MAX_TRACE_BYTES, "trace")?;
        Reference::from_bytes(printable_path(path), bytes)
    }

    /// Index a reference trace file's bytes (`name` in messages).
    pub fn from_bytes(name: String, bytes: Vec<u8>) -> Result<Reference> {
        let text = crate::scene::SourceText::from_bytes(name.clone(), bytes)?.text;
        let mut entries = Vec::new();
        let mut by_pixel = HashMap::new();
        let mut order = Vec::new();
        let mut largest = 0;
        let mut resolution = None;
        {
            let mut items = Items::new(name.clone(), text.as_bytes(), MAX_TRACE_BYTES);
            while let Some(item) = items.next_item()? {
                let pixel = match quick_pixel(&item.text) {
                    Some(p) if !entries.is_empty() => p,
                    _ => {
                        let v = item.parse(&name)?;
                        if !v.is_object() {
                            return Err(Error::Input(format!(
                                "error: {name}:{}:{}: a trace must be a JSON object",
                                item.at.0, item.at.1
                            )));
                        }
                        if entries.is_empty() {
                            resolution = v.get("resolution").and_then(|r| {
                                let r = r.as_array()?;
                                Some([whole(r.first()?)?, whole(r.get(1)?)?])
                            });
                        }
                        pixel_of(&v).ok_or_else(|| {
                            Error::Input(format!(
                                "error: {name}:{}:{}: a trace needs \"pixel\": [I, J], two whole numbers ≥ 0",
                                item.at.0, item.at.1
                            ))
                        })?
                    }
                };
                if let Some(&first) = by_pixel.get(&pixel) {
                    let (_, (line, _)) = &entries[first];
                    return Err(Error::Input(format!(
                        "error: {name}:{}: pixel ({},{}) is traced twice, first at line {line}: a reference has each pixel once",
                        item.at.0, pixel[0], pixel[1]
                    )));
                }
                by_pixel.insert(pixel, entries.len());
                order.push(pixel);
                largest = largest.max(item.text.len());
                entries.push((item.offset..item.offset + item.text.len(), item.at));
            }
        }
        if entries.is_empty() {
            return Err(Error::Input(format!(
                "error: {name}: the reference holds no trace"
            )));
        }
        Ok(Reference {
            name,
            text,
            entries,
            by_pixel,
            order,
            largest,
            resolution,
        })
    }

    /// How many pixels.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it holds none (never: [`Reference::read`] refuses an empty file).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The largest trace a submission may send: eight times the reference's largest
    /// (room for indentation, more digits and every key), at least 1 MiB.
    pub fn submission_cap(&self) -> usize {
        (self.largest * 8).max(1 << 20)
    }

    /// The trace of pixel `p`, parsed.
    pub fn trace(&self, p: [u64; 2]) -> Result<Option<Value>> {
        let Some(&k) = self.by_pixel.get(&p) else {
            return Ok(None);
        };
        self.entry(k).map(Some)
    }

    fn entry(&self, k: usize) -> Result<Value> {
        let (range, at) = &self.entries[k];
        let mut text = self.text[range.clone()].to_string();
        if text.contains("Infinity") {
            text = super::jsonl::quote_infinities(&text);
        }
        let item = super::jsonl::Item {
            text,
            at: *at,
            offset: range.start,
        };
        item.parse(&self.name)
    }

    /// The first trace, parsed: what every trace of the file carries.
    pub fn first(&self) -> Result<Value> {
        self.entry(0)
    }
}

/// Check that the reference carries every required quantity (else the reference was
/// made for another assignment).
pub fn check_reference_has(reference: &Reference, required: &[String]) -> Result<()> {
    let first = reference.first()?;
    for q in required {
        let has = if let Some(k) = q.strip_prefix("objects.") {
            first
                .get("objects")
                .and_then(Value::as_array)
                .is_some_and(|list| list.iter().any(|o| o.get(k).is_some()))
        } else {
            at(&first, q).is_some()
        };
        if !has {
            return Err(Error::Input(format!(
                "error: {}: the reference has no {q} (a required quantity): was it made with another scene or --stage?",
                reference.name
            )));
        }
    }
    Ok(())
}

/// The settings of a trace grading.
#[derive(Clone, Debug)]
pub struct TraceRules {
    /// The relative tolerance.
    pub tolerance: f64,
    /// It as written.
    pub tolerance_text: String,
    /// Quantities every pixel must carry (names of [`requirement_names`]).
    pub required: Vec<String>,
}

/// Grade a submission, read from `reader` (named `name` in messages), against the
/// reference.
pub fn grade<R: BufRead>(
    reference: &Reference,
    name: &str,
    reader: R,
    rules: &TraceRules,
) -> Result<TraceDiff> {
    let tol = rules.tolerance;
    let mut diff = TraceDiff {
        reference_pixels: reference.len(),
        tolerance: tol,
        tolerance_text: rules.tolerance_text.clone(),
        required: rules.required.clone(),
        resolution: reference.resolution,
        ..TraceDiff::default()
    };
    // The line each reference pixel was submitted on (0: not yet).
    let mut seen = vec![0usize; reference.len()];
    // Each reference quantity (generic), in the lecture's order, and whether the
    // submission ever carries it.
    let mut carried: Vec<(String, bool)> = Vec::new();
    let mut absent = BTreeSet::new();
    let mut problems: Vec<Problem> = Vec::new();
    let mut evidence = mistakes::Evidence::default();
    let mut items = Items::new(name.to_string(), reader, reference.submission_cap());
    let mut read_bytes = 0usize;
    while let Some(item) = items.next_item()? {
        read_bytes += item.text.len();
        if read_bytes > MAX_TRACE_BYTES {
            return Err(Error::Input(format!(
                "error: {name}: more than {MAX_TRACE_BYTES} bytes of traces; a submission may be at most {} MiB",
                MAX_TRACE_BYTES >> 20
            )));
        }
        let line = item.at.0;
        let t = item.parse(name)?;
        if !t.is_object() {
            return Err(Error::Input(format!(
                "error: {name}:{line}:{}: a trace must be a JSON object {{\"pixel\": [I, J], …}}",
                item.at.1
            )));
        }
        let p = pixel_of(&t).ok_or_else(|| {
            Error::Input(format!(
                "error: {name}:{line}:{}: a trace needs \"pixel\": [I, J], two whole numbers ≥ 0",
                item.at.1
            ))
        })?;
        diff.pixels += 1;
        if let Some([x, y]) = reference.resolution
            && (p[0] >= x || p[1] >= y)
        {
            diff.outside.add(p, line);
            continue;
        }
        let Some(&rk) = reference.by_pixel.get(&p) else {
            diff.unmatched.add(p, line);
            continue;
        };
        if seen[rk] != 0 {
            return Err(Error::Input(format!(
                "error: {name}:{line}: pixel ({},{}) is given twice, at lines {} and {line}: give each pixel once",
                p[0], p[1], seen[rk]
            )));
        }
        seen[rk] = line;
        let r = reference.entry(rk)?;
        let mut wrong = false;
        for (quantity, message) in check_keys(&r, &t, &mut absent) {
            wrong = true;
            add_problem(&mut problems, quantity, || message, p, line);
        }
        let mut first = None;
        let mut graded = 0;
        for (path, formula) in quantities(&r) {
            let required = rules.required.contains(&requirement_of(&path));
            if path == "hit" {
                // A hit where the reference has none, or none where it has one.
                match (r.get("hit"), t.get("hit")) {
                    (Some(e), Some(g)) => {
                        graded += 1;
                        diff.compared += 1;
                        if e.is_null() == g.is_null() {
                            diff.agreed += 1;
                        } else if first.is_none() {
                            first = Some(Difference {
                                pixel: p,
                                line,
                                quantity: path,
                                expected: e.clone(),
                                got: g.clone(),
                                check: formula.to_string(),
                            });
                        }
                    }
                    (Some(_), None) if required => {
                        wrong = true;
                        add_missing(&mut problems, "hit", p, line);
                    }
                    _ => {}
                }
                continue;
            }
            let Some(expected) = lookup(&r, &path) else {
                continue;
            };
            let has = lookup(&t, &path);
            let g = generic(&path);
            match carried.iter_mut().find(|(q, _)| *q == g) {
                Some((_, seen)) => *seen |= has.is_some(),
                None => carried.push((g, has.is_some())),
            }
            let Some(got) = has else {
                if required {
                    wrong = true;
                    add_missing(&mut problems, &path, p, line);
                }
                continue;
            };
            let verdict = match slab_rule(&r, &path, expected) {
                SlabRule::Number => agrees(expected, got, tol),
                SlabRule::Empty => is_empty_interval(got),
                SlabRule::Free => continue,
            };
            diff.compared += 1;
            graded += 1;
            if verdict {
                diff.agreed += 1;
            } else if first.is_none() {
                let hint = if expected.is_null() && !got.is_null() {
                    " (write null when there is none)"
                } else {
                    ""
                };
                first = Some(Difference {
                    pixel: p,
                    line,
                    quantity: path.clone(),
                    expected: expected.clone(),
                    got: got.clone(),
                    check: format!("{formula}{hint}"),
                });
            }
        }
        match first {
            Some(d) => {
                diff.differ += 1;
                evidence.weigh(reference, &r, &t, tol)?;
                if diff.differences.len() < MAX_LISTED {
                    diff.differences.push(d);
                }
            }
            None if graded == 0 && !wrong => diff.empty_pixels.add(p, line),
            None if !wrong => diff.right += 1,
            None => {}
        }
    }
    for (k, &line) in seen.iter().enumerate() {
        if line == 0 {
            diff.missing_pixels.add(reference.order[k], 0);
        }
    }
    diff.problems = problems;
    // Required quantities left out are failures, listed as problems, not here.
    diff.not_graded = carried
        .into_iter()
        .filter(|(q, seen)| !seen && !rules.required.contains(&q.replace("[]", "")))
        .map(|(k, _)| k)
        .collect();
    diff.not_in_reference = absent.into_iter().collect();
    diff.mistake = evidence.verdict(diff.resolution);
    Ok(diff)
}

/// How a box's quantity is judged.
enum SlabRule {
    /// As any number: within the tolerance.
    Number,
    /// An empty slab interval (a ray parallel to the slab, outside it): any empty
    /// interval agrees, `["inf", "-inf"]` as well as the `[inf, inf]` that IEEE
    /// division gives.
    Empty,
    /// `tnear` and `tfar` of a box with an empty interval: the box is missed whatever
    /// they are, and their values are a convention of the arithmetic, not graded.
    Free,
}

/// A number of a trace, with the tracer's `"inf"` and `"-inf"`.
pub fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) if s.eq_ignore_ascii_case("inf") => Some(f64::INFINITY),
        Value::String(s) if s.eq_ignore_ascii_case("-inf") => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// Whether `[t1, t2]` holds no finite `t`: `t1 > t2`, or both ends the same infinity.
fn is_empty_interval(v: &Value) -> bool {
    match v.as_array().map(Vec::as_slice) {
        Some([a, b]) => match (number(a), number(b)) {
            (Some(a), Some(b)) => a > b || (a == b && a.is_infinite()),
            _ => false,
        },
        _ => false,
    }
}

fn slab_rule(r: &Value, path: &str, expected: &Value) -> SlabRule {
    let Some(rest) = path.strip_prefix("objects[") else {
        return SlabRule::Number;
    };
    let Some((k, q)) = rest.split_once("].") else {
        return SlabRule::Number;
    };
    match q {
        "x" | "y" | "z" if is_empty_interval(expected) => SlabRule::Empty,
        "tnear" | "tfar" => {
            let o = k.parse().ok().and_then(|k| object(r, k));
            let empty = o.is_some_and(|o| {
                ["x", "y", "z"]
                    .iter()
                    .any(|a| o.get(*a).is_some_and(is_empty_interval))
            });
            if empty {
                SlabRule::Free
            } else {
                SlabRule::Number
            }
        }
        _ => SlabRule::Number,
    }
}

/// Count a required quantity missing from a pixel.
fn add_missing(problems: &mut Vec<Problem>, path: &str, p: [u64; 2], line: usize) {
    add_problem(
        problems,
        generic(path),
        || format!("{path} is required and missing"),
        p,
        line,
    );
}

/// Whether `mistake`'s prediction explains the submission `t` where it differs from
/// the reference `r`: every quantity the submission carries that the prediction holds
/// agrees with it, and one of them is not the reference's.
pub fn explains(predicted: &Value, r: &Value, t: &Value, tol: f64) -> bool {
    let mut telling = false;
    for (path, _) in quantities(r) {
        if path == "hit" {
            continue;
        }
        let (Some(p), Some(got)) = (lookup(predicted, &path), lookup(t, &path)) else {
            continue;
        };
        if !agrees(p, got, tol) {
            return false;
        }
        if lookup(r, &path).is_none_or(|e| !agrees(e, got, tol)) {
            telling = true;
        }
    }
    telling
}

/// The known mistakes, for the docs and `--help`.
pub fn mistakes() -> &'static [Mistake] {
    Mistake::ALL
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn reference(lines: &[Value]) -> (tempfile::TempDir, Reference) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ref.jsonl");
        let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
        std::fs::write(&path, text).unwrap();
        let r = Reference::read(&path).unwrap();
        (dir, r)
    }

    fn rules(required: &[&str]) -> TraceRules {
        TraceRules {
            tolerance: 1e-4,
            tolerance_text: "1e-4".into(),
            required: required.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn grade_text(r: &Reference, text: &str, required: &[&str]) -> Result<TraceDiff> {
        grade(r, "sub.jsonl", text.as_bytes(), &rules(required))
    }

    #[test]
    fn numbers_agree_relative_above_one_and_absolute_below() {
        assert!(agrees(&json!(1000.0), &json!(1000.05), 1e-4));
        assert!(!agrees(&json!(1000.0), &json!(1000.2), 1e-4));
        assert!(agrees(&json!(1e-9), &json!(5e-5), 1e-4));
        assert!(!agrees(&json!(0.0), &json!(2e-4), 1e-4));
        assert!(agrees(&json!([1, 0, 0]), &json!([1.0, 0.0, 0.00001]), 1e-4));
        assert!(!agrees(&json!([1, 0, 0]), &json!([0, 1, 0]), 1e-4));
        assert!(agrees(&json!("inf"), &json!("inf"), 1e-4));
        assert!(!agrees(&json!(null), &json!(3.0), 1e-4));
        assert!(agrees(&json!("Two"), &json!("two"), 1e-4));
    }

    fn sphere_ref() -> Value {
        json!({"pixel": [2, 1], "resolution": [8, 6],
            "camera": {"N": [0, 0, 5], "n": [0, 0, 1], "U": [1, 0, 0], "u": [1, 0, 0], "v": [0, 1, 0]},
            "objects": [{"kind": "sphere", "index": 0, "a": 1.0, "c_prime": 2.0, "disc": 3.9}],
            "hit": null})
    }

    #[test]
    fn the_first_difference_in_lecture_order_is_named() {
        let (_d, r) = reference(&[sphere_ref()]);
        let t = json!({"pixel": [2, 1],
            "camera": {"u": [0, 1, 0], "v": [1, 0, 0]},
            "objects": [{"index": 0, "disc": 2.0}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert_eq!(d.differ, 1);
        let first = &d.differences[0];
        assert_eq!(first.quantity, "camera.u");
        assert_eq!(first.check, "u = U / |U|");
        assert_eq!(show(&first.got), "(0, 1, 0)");
        assert!(
            d.not_graded.contains(&"camera.N".to_string()),
            "{:?}",
            d.not_graded
        );
        assert!(d.not_graded.contains(&"objects[].a".to_string()));
        assert!(!d.not_graded.contains(&"objects[].disc".to_string()));
        assert!(!d.pass());
    }

    #[test]
    fn a_required_quantity_left_out_fails() {
        let (_d, r) = reference(&[sphere_ref()]);
        let t = json!({"pixel": [2, 1], "objects": [{"index": 0, "a": 1.0, "disc": 3.9}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(d.pass(), "{}", d.text("s", "r"));
        let d = grade_text(&r, &format!("{t}\n"), &["objects.a", "objects.c_prime"]).unwrap();
        assert!(!d.pass());
        assert_eq!(d.right, 0);
        assert_eq!(
            d.problems[0].message,
            "objects[0].c_prime is required and missing"
        );
    }

    #[test]
    fn misspelt_keys_fail_with_a_suggestion() {
        let (_d, r) = reference(&[sphere_ref()]);
        let t = json!({"pixel": [2, 1], "objects": [{"index": 0, "a": 1.0, "cprime": 2.0, "disc": 3.9}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(!d.pass());
        let m = &d.problems[0].message;
        assert!(
            m.contains(
                "`objects[0].cprime` is not a quantity of a sphere — did you mean `c_prime`?"
            ),
            "{m}"
        );
        let t = json!({"pixel": [2, 1], "objects": [{"index": 0, "discriminant": 3.9}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(
            d.problems[0].message.contains("did you mean `disc`?"),
            "{:?}",
            d.problems
        );
        let t = json!({"pixel": [2, 1], "camera": {"d": 1}, "cam": {}});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(
            d.problems[0].message.contains("did you mean `camera`?"),
            "{:?}",
            d.problems
        );
        let t = json!({"pixel": [2, 1], "objects": [{"index": 0, "x": [1, 2]}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(
            d.problems[0]
                .message
                .contains("object 0 is a sphere, which has no `x`"),
            "{:?}",
            d.problems
        );
        let t = json!({"pixel": [2, 1], "objects": [{"index": 4, "a": 1}]});
        let d = grade_text(&r, &format!("{t}\n"), &[]).unwrap();
        assert!(
            d.problems[0]
                .message
                .contains("object 4 is not in the scene: its objects are 0 … 0"),
            "{:?}",
            d.problems
        );
    }

    #[test]
    fn duplicates_and_pixels_outside_the_image() {
        let (_d, r) = reference(&[sphere_ref()]);
        let t = json!({"pixel": [2, 1], "objects": [{"index": 0, "a": 1.0}]});
        let e = grade_text(&r, &format!("{t}\n\n{t}\n"), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sub.jsonl:3: pixel (2,1) is given twice, at lines 1 and 3"),
            "{e}"
        );
        let far = json!({"pixel": [8.0, 0], "objects": [{"index": 0, "a": 1.0}]});
        let d = grade_text(&r, &format!("{t}\n{far}\n"), &[]).unwrap();
        assert!(!d.pass());
        let text = d.text("s", "r");
        assert!(
            text.contains("pixel (8,0) (line 2) is outside the 8 × 6 image"),
            "{text}"
        );
        let near = json!({"pixel": [3, 1], "objects": [{"index": 0, "a": 1.0}]});
        let d = grade_text(&r, &format!("{t}\n{near}\n"), &[]).unwrap();
        assert!(d.text("s", "r").contains("1 submitted pixel is not among the reference's: (3,1) (the assignment asks for one pixel)"), "{}", d.text("s", "r"));
    }

    #[test]
    fn an_empty_submission_says_so() {
        let (_d, r) = reference(&[sphere_ref()]);
        let d = grade_text(&r, "\n", &[]).unwrap();
        assert!(!d.pass());
        assert!(d.text("s", "r").contains("it is empty"));
    }

    #[test]
    fn the_reference_quick_pixel_reads_only_the_tracers_own_form() {
        assert_eq!(quick_pixel("{\"pixel\":[12,3],\"x\":1}"), Some([12, 3]));
        assert_eq!(quick_pixel("{\"pixel\": [12,3]}"), None);
        assert_eq!(quick_pixel("{\"pixel\":[1.0,3]}"), None);
    }
}
