//! Reading a trace's values and judging them: where a quantity is, whether two values
//! agree within the tolerance, how a value is shown to a student.

use serde_json::Value;

use super::vocabulary::{
    HIT_QUANTITIES, LIGHT_QUANTITIES, LIT_QUANTITIES, OBJECT_QUANTITIES, QUANTITIES,
    SECONDARY_QUANTITIES,
};

pub use crate::pixels::pixel_of;

/// A pixel coordinate or object index in JSON (the rule of [`pixel_of`]).
pub(super) fn whole(x: &Value) -> Option<u64> {
    crate::pixels::json_coordinate(x)
}

/// The value at a dotted path (`camera.u`, `hit.t`).
pub(super) fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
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
        (Value::String(a), Value::String(b)) => match (infinity(a), infinity(b)) {
            (Some(x), Some(y)) => x == y,
            _ => a.eq_ignore_ascii_case(b),
        },
        (a, b) => a == b,
    }
}

/// Every quantity, in the lecture's order, with its path and formula, for one
/// reference trace (its objects by index). `hit` stands for itself, where it is `null`
/// on one side only (a hit where there is none, or none where there is one).
pub(super) fn quantities(reference: &Value) -> Vec<(String, &'static str)> {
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
    if matches!(
        at(reference, "render.shading").and_then(Value::as_str),
        Some("phong" | "blinn_phong")
    ) {
        out.push((
            "render.lit".to_string(),
            "the lit steps of the nearest hit, or null where the ray hits nothing",
        ));
    }
    if let Some(lit) = at(reference, "render.lit").filter(|l| l.is_object()) {
        for &(p, f) in LIT_QUANTITIES {
            if at(reference, p).is_some() {
                out.push((p.to_string(), f));
            }
        }
        for &(p, f) in SECONDARY_QUANTITIES {
            if at(reference, p).is_some_and(|v| !v.is_null()) {
                out.push((p.to_string(), f));
            }
        }
        if let Some(lights) = lit.get("lights").and_then(Value::as_array) {
            for (k, l) in lights.iter().enumerate() {
                let index = l.get("light").and_then(Value::as_u64).unwrap_or(k as u64);
                for &(q, f) in LIGHT_QUANTITIES {
                    if l.get(q).is_some() {
                        out.push((format!("render.lit.lights[{index}].{q}"), f));
                    }
                }
            }
        }
    }
    out
}

/// The light of a trace whose `light` index is `k` — by position only in a list that
/// gives no indices.
fn light(v: &Value, k: u64) -> Option<&Value> {
    let lights = at(v, "render.lit.lights")?.as_array()?;
    if lights.iter().any(|l| l.get("light").is_some()) {
        lights
            .iter()
            .find(|l| l.get("light").and_then(whole) == Some(k))
    } else {
        lights.get(usize::try_from(k).ok()?)
    }
}

/// The object a `blocked_by` names: its index (given alone, or first of `[index, t]`),
/// or `None` for `null` (the light reached); `Err` for anything else.
fn blocker(v: &Value) -> Result<Option<u64>, ()> {
    match v {
        Value::Null => Ok(None),
        Value::Array(items) if !items.is_empty() => whole(&items[0]).map(Some).ok_or(()),
        v => whole(v).map(Some).ok_or(()),
    }
}

/// The object of a trace whose `index` is `k` — by position only in a list that gives
/// no indices.
pub(super) fn object(v: &Value, k: u64) -> Option<&Value> {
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
    if let Some(rest) = path.strip_prefix("render.lit.lights[") {
        let (k, q) = rest.split_once("].")?;
        return light(v, k.parse().ok()?)?.get(q);
    }
    if let Some(rest) = path.strip_prefix("objects[") {
        let (k, q) = rest.split_once("].")?;
        return object(v, k.parse().ok()?)?.get(q);
    }
    at(v, path)
}

/// `objects[3].disc` → `objects[].disc`: a quantity whatever the object.
pub(super) fn generic(path: &str) -> String {
    match (path.find('['), path.find(']')) {
        (Some(a), Some(b)) => format!("{}[]{}", &path[..a], &path[b + 1..]),
        _ => path.to_string(),
    }
}

/// A requirement's name for a path: `objects[3].disc` → `objects.disc`.
pub(super) fn requirement_of(path: &str) -> String {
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

/// How an object's quantity is judged.
pub(super) enum SlabRule {
    /// As any number: within the tolerance.
    Number,
    /// An empty slab interval (a ray parallel to the slab, outside it): any empty
    /// interval agrees, `["inf", "-inf"]` as well as the `[inf, inf]` that IEEE
    /// division gives.
    Empty,
    /// `tnear` and `tfar` of a box with an empty interval: the box is missed whatever
    /// they are, and their values are a convention of the arithmetic, not graded.
    Free,
    /// A slab quantity of an axis the ray nearly parallels, within the tolerance times
    /// `|D|/|D_axis|`: `t = (x1 − o.x)/D.x` carries the relative error of `D.x`, and a
    /// direction right to the tolerance (`|ΔD| ≤ tol·|D|`) moves `D.x` by up to
    /// `tol·|D|/|D.x|` of itself — a student's `float` `s − e` of a pixel whose ray
    /// runs almost along a slab is off by 2.6e-4 on assignment 4's scene.
    Scaled(f64),
    /// An interval of an axis so nearly parallel to the ray that the tolerance,
    /// scaled as above, exceeds the value (`tol·|D|/|D_axis| ≥ 1`): only its ends'
    /// signs are graded (a student's exact `D.x = 0`, giving `[-inf, inf]`, against
    /// the reference's `[−1.8e16, 1.8e16]`), and an empty interval agrees with one
    /// that lies wholly on one side.
    Signs,
    /// The case of a sphere the ray grazes: within the rounding bound of its
    /// discriminant, `graze`, `two` and `miss` all agree (the arithmetic cannot tell
    /// them apart; the tracer's own forms disagree there, counted apart in
    /// `sphere.json`).
    AnyCase,
    /// The roots and `t` of a grazed sphere: `null` (rounded to a miss), or the
    /// reference's numbers — or, where the reference rounded to a miss, the touching
    /// point `t = −b/2a` of the closest approach.
    NullOrNumber(Option<f64>),
}

/// A number of a trace, with the tracer's `"inf"` and `"-inf"` (and the other ways
/// students spell them: `"Infinity"`, `"+inf"`, in any case).
pub fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => infinity(s),
        _ => None,
    }
}

/// `±inf` or `±infinity`, in any case, as the infinity it names.
fn infinity(s: &str) -> Option<f64> {
    let lower = s.trim().to_ascii_lowercase();
    let (sign, rest) = match lower.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, lower.strip_prefix('+').unwrap_or(&lower)),
    };
    matches!(rest, "inf" | "infinity").then_some(sign * f64::INFINITY)
}

/// Whether `[t1, t2]` holds no finite `t`: `t1 > t2`, or both ends the same infinity.
pub(super) fn is_empty_interval(v: &Value) -> bool {
    match v.as_array().map(Vec::as_slice) {
        Some([a, b]) => match (number(a), number(b)) {
            (Some(a), Some(b)) => a > b || (a == b && a.is_infinite()),
            _ => false,
        },
        _ => false,
    }
}

/// `|D|/|D_axis|` for each axis of the reference's ray (`inf` where `D_axis = 0`).
fn conditioning(r: &Value) -> Option<[f64; 3]> {
    let d = r.get("ray")?.get("direction")?.as_array()?;
    let d: Vec<f64> = d.iter().map(number).collect::<Option<_>>()?;
    let [x, y, z] = d[..] else { return None };
    let len = (x * x + y * y + z * z).sqrt();
    Some([x, y, z].map(|c| len / c.abs()))
}

pub(super) fn slab_rule(r: &Value, path: &str, expected: &Value, tol: f64) -> SlabRule {
    let Some(rest) = path.strip_prefix("objects[") else {
        return SlabRule::Number;
    };
    let Some((k, q)) = rest.split_once("].") else {
        return SlabRule::Number;
    };
    let o = k.parse().ok().and_then(|k| object(r, k));
    let grazed = || o.is_some_and(|o| o.get("case").and_then(Value::as_str) == Some("graze"));
    let touch = || {
        let o = o?;
        let (a, b) = (number(o.get("a")?)?, number(o.get("b")?)?);
        Some(-b / (2.0 * a))
    };
    const AXES: [&str; 3] = ["x", "y", "z"];
    let factor = conditioning(r).unwrap_or([1.0; 3]);
    // Whether an axis's factor leaves the tolerance no meaning (see `Signs`).
    let undetermined = |a: usize| tol * factor[a] >= 1.0;
    match q {
        "x" | "y" | "z" if is_empty_interval(expected) => SlabRule::Empty,
        "x" | "y" | "z" => {
            let a = AXES.iter().position(|n| *n == q).expect("an axis");
            SlabRule::Scaled(factor[a].max(1.0)).or_signs(undetermined(a))
        }
        "case" if grazed() => SlabRule::AnyCase,
        "roots" | "t" if grazed() => SlabRule::NullOrNumber(touch()),
        "tnear" | "tfar" | "t"
            if o.is_some_and(|o| o.get("kind").and_then(Value::as_str) == Some("box")) =>
        {
            let o = o.expect("a box");
            let empty = AXES
                .iter()
                .any(|a| o.get(*a).is_some_and(is_empty_interval));
            if empty && q != "t" {
                return SlabRule::Free;
            }
            // The axis the value came from: the interval whose entry (tnear) or exit
            // (tfar) it is; `t` is the one or the other.
            let value = number(expected);
            let from = |end: usize| {
                AXES.iter().position(|a| {
                    o.get(*a)
                        .and_then(|iv| iv.get(end))
                        .and_then(number)
                        .is_some_and(|x| Some(x) == value)
                })
            };
            let axis = match q {
                "tnear" => from(0),
                "tfar" => from(1),
                _ => from(0).or_else(|| from(1)),
            };
            match axis {
                Some(a) if undetermined(a) => {
                    if q == "t" {
                        SlabRule::Number
                    } else {
                        SlabRule::Free
                    }
                }
                Some(a) => SlabRule::Scaled(factor[a].max(1.0)),
                None => SlabRule::Number,
            }
        }
        _ => SlabRule::Number,
    }
}

impl SlabRule {
    /// `Signs` instead of this rule where the axis is undetermined.
    fn or_signs(self, undetermined: bool) -> SlabRule {
        if undetermined { SlabRule::Signs } else { self }
    }
}

/// Whether interval `got` has the signs of interval `expected` end by end (infinities
/// by theirs), or is empty while `expected` lies wholly on one side of 0.
fn same_signs(expected: &Value, got: &Value) -> bool {
    let pair = |v: &Value| -> Option<[f64; 2]> {
        match v.as_array()?.as_slice() {
            [a, b] => Some([number(a)?, number(b)?]),
            _ => None,
        }
    };
    let (Some(e), Some(g)) = (pair(expected), pair(got)) else {
        return false;
    };
    let one_side = e[0].signum() == e[1].signum();
    (e[0].signum() == g[0].signum() && e[1].signum() == g[1].signum())
        || (one_side && is_empty_interval(got))
}

/// Whether the submitted value `got` of quantity `path` agrees with the reference's
/// `expected` (of reference trace `r`): `None` where the value is not graded.
pub(super) fn judge(
    r: &Value,
    path: &str,
    expected: &Value,
    got: &Value,
    tol: f64,
) -> Option<bool> {
    // A shadow ray's blocker by its index alone: its t depends on the origin's offset,
    // which is the student's own choice (any that keeps off the surface and short of
    // the nearest occluder is right).
    if path == "render.lit" {
        // Graded as `hit` is, by whether there is one (the caller).
        return None;
    }
    // A reflected or refracted ray's hit likewise: its t depends on the offset origin.
    if path.ends_with(".blocked_by") || path.starts_with("render.lit.") && path.ends_with(".hit") {
        return Some(matches!((blocker(expected), blocker(got)), (Ok(a), Ok(b)) if a == b));
    }
    match slab_rule(r, path, expected, tol) {
        SlabRule::Number => Some(agrees(expected, got, tol)),
        SlabRule::Scaled(k) => Some(agrees(expected, got, tol * k)),
        SlabRule::Signs => Some(same_signs(expected, got)),
        SlabRule::Empty => Some(is_empty_interval(got)),
        SlabRule::Free => None,
        SlabRule::AnyCase => Some(got.as_str().is_some_and(|c| {
            ["graze", "two", "miss"]
                .iter()
                .any(|k| c.eq_ignore_ascii_case(k))
        })),
        SlabRule::NullOrNumber(touch) => Some(
            got.is_null()
                || agrees(expected, got, tol)
                || (expected.is_null() && touch.is_some_and(|t| at_touch(got, t, tol))),
        ),
    }
}

/// Whether `got` (a root, or a pair of them) is the touching point `t` within `tol`.
fn at_touch(got: &Value, t: f64, tol: f64) -> bool {
    let near = |v: &Value| number(v).is_some_and(|x| (x - t).abs() <= tol * t.abs().max(1.0));
    match got {
        Value::Array(items) => items.len() == 2 && items.iter().all(near),
        v => near(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn an_empty_slab_interval_is_empty_however_written() {
        let r = json!({"objects": [{"kind": "box", "index": 0,
            "x": ["inf", "inf"], "y": [1.0, 2.0], "z": [0.5, 3.0], "tnear": "inf", "tfar": "-inf", "t": null}]});
        let x = &r["objects"][0]["x"];
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!(["inf", "-inf"]), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!(["-inf", "-inf"]), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!([1.0, 2.0]), 1e-4),
            Some(false)
        );
        // tnear and tfar of a box missed by a parallel ray are not graded; t is.
        assert_eq!(
            judge(&r, "objects[0].tnear", &json!("inf"), &json!(1.0), 1e-4),
            None
        );
        assert_eq!(
            judge(&r, "objects[0].t", &json!(null), &json!(1.0), 1e-4),
            Some(false)
        );
        // A finite interval is a number pair as ever.
        let y = &r["objects"][0]["y"];
        assert_eq!(
            judge(&r, "objects[0].y", y, &json!([1.0, 2.0]), 1e-4),
            Some(true)
        );
    }

    #[test]
    fn a_slab_the_ray_nearly_parallels_is_graded_by_its_conditioning() {
        // D.x is 1/1000 of |D|: an x end may be off by tol·1000 relative; y and z by tol.
        let r = json!({"ray": {"direction": [0.001, 0.6, -0.8]},
            "objects": [{"kind": "box", "index": 0, "x": [4675.0, 7347.0], "y": [1.0, 2.0],
            "z": [0.5, 8000.0], "tnear": 4675.0, "tfar": 2.0, "t": null}]});
        let x = &r["objects"][0]["x"];
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!([4676.2, 7349.0]), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!([5200.0, 7349.0]), 1e-4),
            Some(false)
        );
        let y = &r["objects"][0]["y"];
        assert_eq!(
            judge(&r, "objects[0].y", y, &json!([1.001, 2.0]), 1e-4),
            Some(false)
        );
        // tnear came from x: its tolerance is x's.
        assert_eq!(
            judge(&r, "objects[0].tnear", &json!(4675.0), &json!(4676.2), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].tfar", &json!(2.0), &json!(2.001), 1e-4),
            Some(false)
        );
        // So nearly parallel that the tolerance means nothing: the ends' signs only, and
        // an empty interval for one wholly on one side.
        let r = json!({"ray": {"direction": [5.55e-17, 0.6, -0.8]},
            "objects": [{"kind": "box", "index": 0, "x": [-1.8e16, 1.8e16], "y": [1.0, 2.0],
            "z": [0.5, 8.0], "tnear": 1.0, "tfar": 2.0, "t": 1.0},
            {"kind": "box", "index": 1, "x": [1.0e16, 3.0e16], "y": [1.0, 2.0],
            "z": [0.5, 8.0], "tnear": 1.0e16, "tfar": 2.0, "t": null}]});
        let x = &r["objects"][0]["x"];
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!(["-inf", "inf"]), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].x", x, &json!([1.0, 2.0]), 1e-4),
            Some(false)
        );
        let x1 = &r["objects"][1]["x"];
        assert_eq!(
            judge(&r, "objects[1].x", x1, &json!(["inf", "-inf"]), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[1].x", x1, &json!(["-inf", "inf"]), 1e-4),
            Some(false)
        );
        // Its tnear, from that axis, is not graded.
        assert_eq!(
            judge(&r, "objects[1].tnear", &json!(1.0e16), &json!("inf"), 1e-4),
            None
        );
    }

    #[test]
    fn a_grazed_sphere_may_be_rounded_either_way() {
        let r = json!({"objects": [{"kind": "sphere", "index": 0, "a": 1.0, "b": -10.0,
            "case": "graze", "roots": null, "t": null},
            {"kind": "sphere", "index": 1, "a": 1.0, "b": -10.0,
            "case": "two", "roots": [4.0, 6.0], "t": 4.0}]});
        for case in ["graze", "two", "miss"] {
            assert_eq!(
                judge(&r, "objects[0].case", &json!("graze"), &json!(case), 1e-4),
                Some(true)
            );
        }
        assert_eq!(
            judge(&r, "objects[0].case", &json!("graze"), &json!("hit"), 1e-4),
            Some(false)
        );
        // Rounded to a miss by the reference: null, or the touching point −b/2a = 5.
        assert_eq!(
            judge(&r, "objects[0].t", &json!(null), &json!(null), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].t", &json!(null), &json!(5.0), 1e-4),
            Some(true)
        );
        assert_eq!(
            judge(
                &r,
                "objects[0].roots",
                &json!(null),
                &json!([5.0, 5.0]),
                1e-4
            ),
            Some(true)
        );
        assert_eq!(
            judge(&r, "objects[0].t", &json!(null), &json!(6.0), 1e-4),
            Some(false)
        );
        // Not grazed: the case and the roots are exact.
        assert_eq!(
            judge(&r, "objects[1].case", &json!("two"), &json!("miss"), 1e-4),
            Some(false)
        );
        assert_eq!(
            judge(&r, "objects[1].t", &json!(4.0), &json!(null), 1e-4),
            Some(false)
        );
    }
}
