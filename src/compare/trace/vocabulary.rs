//! What a trace may carry: the lecture's quantities in its order with their formulas,
//! every key of `tracer --pixel --json`, the names `--require` takes, and the check of a
//! submission's keys against them (a key the tracer never writes is named with the
//! closest one it does).

use std::collections::BTreeSet;

use serde_json::Value;

use super::judge::{generic, object, whole};
use crate::error::{Error, Result};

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

/// Per-object quantities, in order, with their formulas (a placed object's ray in its
/// own space first).
pub const OBJECT_QUANTITIES: &[(&str, &str)] = &[
    (
        "e_object",
        "e′ = A⁻¹(e − c): the eye in the object's own space (M = [A | c])",
    ),
    (
        "D_object",
        "D′ = A⁻¹D, not normalised, so t is the world ray's",
    ),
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
        "interval",
        "[tnear, tfar]: where the object-space line is inside the unit solid",
    ),
    (
        "t",
        "the kept t: the smallest root > 0, or tnear (tfar from inside); none when tnear > tfar or tfar < 0",
    ),
    (
        "normal_object",
        "n′: the unit shape's outward normal at p′ = e′ + t·D′",
    ),
    (
        "normal",
        "N = A⁻ᵀn′ / |A⁻ᵀn′|: the normal back by the inverse transpose, not by A",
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
/// The keys of a placed object (an ellipsoid, an oriented box, a cylinder, a cone) in
/// `objects`.
pub const PLACED_KEYS: &[&str] = &[
    "kind",
    "shape",
    "index",
    "A",
    "c",
    "A_inv",
    "kappa",
    "e_object",
    "D_object",
    "e_object_lecture",
    "disc",
    "disc_bound",
    "interval",
    "t",
    "surface",
    "t_lecture",
    "normal_object",
    "normal",
    "normal_wrong",
];
/// The keys of `hit`.
pub const HIT_KEYS: &[&str] = &["index", "kind", "t", "point", "normal"];
/// The keys of `render`.
pub const RENDER_KEYS: &[&str] = &["color", "id", "shading", "lit"];

/// The lit steps of a hit (`shading = "phong"` or `"blinn_phong"`), under `render.lit`:
/// the hit itself.
pub const LIT_QUANTITIES: &[(&str, &str)] = &[
    ("render.lit.p", "p = e + t·D, the nearest hit"),
    (
        "render.lit.N",
        "N: the unit normal at p, turned to face the eye (N·D < 0)",
    ),
];

/// The lit steps of each light, `render.lit.lights[k].q` (`k` the light's index among
/// the scene's lights that are on).
pub const LIGHT_QUANTITIES: &[(&str, &str)] = &[
    (
        "L",
        "L = (light − p)/|light − p|, or −direction for a directional light",
    ),
    (
        "N_dot_L",
        "N·L; at or below 0 the light is behind the surface and sends no shadow ray",
    ),
    (
        "blocked_by",
        "the nearest object the shadow ray meets before the light: its index (with its t), or null when the light is reached",
    ),
];

/// The secondary rays of a lit hit, under `render.lit` (where the reference sent them):
/// their directions and what they hit. Their origins, like the shadow rays', are moved
/// off the surface by the student's own offset and are not graded.
pub const SECONDARY_QUANTITIES: &[(&str, &str)] = &[
    (
        "render.lit.total_internal_reflection",
        "1 − η²(1 − cos²θᵢ) < 0: no refracted ray, its share k_t goes to the reflection",
    ),
    (
        "render.lit.reflected.direction",
        "R = D̂ + 2cosθᵢ·N, cosθᵢ = −N·D̂ (D̂ = D/|D|, N facing the eye): a unit vector",
    ),
    (
        "render.lit.reflected.hit",
        "the nearest object the reflected ray hits: its index (with its t), or null for the background",
    ),
    (
        "render.lit.refracted.direction",
        "T = ηD̂ + (η cosθᵢ − √(1 − η²(1 − cos²θᵢ)))N, η = 1/ior entering the solid, ior leaving it",
    ),
    (
        "render.lit.refracted.hit",
        "the nearest object the refracted ray hits: its index (with its t), or null for the background",
    ),
];

/// The keys of a reflected or refracted ray, `render.lit.reflected` and
/// `render.lit.refracted`.
pub const SECONDARY_KEYS: &[&str] = &["origin", "direction", "weight", "hit", "color", "lit"];

/// The keys of `render.lit`.
pub const LIT_KEYS: &[&str] = &[
    "p",
    "N",
    "V",
    "offset",
    "ambient",
    "lights",
    "reflected",
    "refracted",
    "total_internal_reflection",
    "color",
];

/// The keys of an entry of `render.lit.lights`.
pub const LIGHT_KEYS: &[&str] = &[
    "light",
    "L",
    "N_dot_L",
    "spot",
    "origin",
    "direction",
    "blocked_by",
    "adds",
];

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
        .chain(LIT_QUANTITIES.iter().map(|(p, _)| p.to_string()))
        .chain(SECONDARY_QUANTITIES.iter().map(|(p, _)| p.to_string()))
        .chain(
            LIGHT_QUANTITIES
                .iter()
                .map(|(q, _)| format!("render.lit.lights.{q}")),
        )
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
pub(super) fn check_keys(
    r: &Value,
    t: &Value,
    absent: &mut BTreeSet<String>,
) -> Vec<(String, String)> {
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
                if r.get(key).and_then(|v| v.get(k)).is_none()
                    && !r[key.as_str()].is_null()
                    && !inner[k].is_null()
                {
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
        if key == "render"
            && let Some(lit) = value.get("lit").filter(|l| !l.is_null())
        {
            check_lit(lit, &mut out);
        }
    }
    out
}

/// [`check_keys`] for `render.lit` and its `lights`.
fn check_lit(lit: &Value, out: &mut Vec<(String, String)>) {
    let Some(map) = lit.as_object() else {
        out.push((
            "render.lit".to_string(),
            "`render.lit` must be an object: p, N, and the lights".to_string(),
        ));
        return;
    };
    for k in map.keys() {
        if !LIT_KEYS.contains(&k.as_str()) {
            out.push((
                format!("render.lit.{}", crate::scene::printable(k, 40)),
                format!(
                    "`render.lit.{}` is not a quantity of a trace{}",
                    crate::scene::printable(k, 40),
                    did_you_mean(k, LIT_KEYS)
                ),
            ));
        }
    }
    for ray in ["reflected", "refracted"] {
        let Some(s) = map.get(ray).filter(|s| !s.is_null()) else {
            continue;
        };
        let Some(s) = s.as_object() else {
            out.push((
                format!("render.lit.{ray}"),
                format!("`render.lit.{ray}` must be an object: origin, direction, hit"),
            ));
            continue;
        };
        for k in s.keys() {
            if !SECONDARY_KEYS.contains(&k.as_str()) {
                let path = format!("render.lit.{ray}.{}", crate::scene::printable(k, 40));
                out.push((
                    path.clone(),
                    format!(
                        "`{path}` is not a quantity of a {ray} ray{}",
                        did_you_mean(k, SECONDARY_KEYS)
                    ),
                ));
            }
        }
    }
    let Some(lights) = map.get("lights") else {
        return;
    };
    let Some(list) = lights.as_array() else {
        out.push((
            "render.lit.lights".to_string(),
            "`render.lit.lights` must be a list, one entry a light with its `light` index"
                .to_string(),
        ));
        return;
    };
    for (position, l) in list.iter().enumerate() {
        let Some(entry) = l.as_object() else {
            out.push((
                "render.lit.lights[]".to_string(),
                format!("render.lit.lights entry {position} is not an object"),
            ));
            continue;
        };
        for k in entry.keys() {
            if !LIGHT_KEYS.contains(&k.as_str()) {
                let path = format!("render.lit.lights[].{}", crate::scene::printable(k, 40));
                out.push((
                    path.clone(),
                    format!(
                        "`{path}` is not a quantity of a light{}",
                        did_you_mean(k, LIGHT_KEYS)
                    ),
                ));
            }
        }
    }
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
    let mut given = std::collections::HashSet::new();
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
        if !given.insert(index) {
            out.push((
                "objects[].index".to_string(),
                format!("object {index} is given twice in one pixel: give each object once"),
            ));
            continue;
        }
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
        let (known, other, kind, other_kind) = match ro.get("kind").and_then(Value::as_str) {
            Some("box") => (BOX_KEYS, SPHERE_KEYS, "box", "sphere"),
            Some("placed") => (PLACED_KEYS, SPHERE_KEYS, "placed", "sphere"),
            _ => (SPHERE_KEYS, BOX_KEYS, "sphere", "box"),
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
