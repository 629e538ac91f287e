//! Trace comparison: a student's per-pixel values (JSON Lines as `--pixels` writes
//! them, or single `--pixel --json` objects) against the tracer's, quantity by
//! quantity in the lecture's order, naming the first that differs and the formula to
//! check.

use std::path::Path;

use serde_json::Value;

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
        "the kept t: the smallest root > 0, or tnear (tfar from inside)",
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

/// One pixel whose values differ.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Difference {
    /// `[i, j]`.
    pub pixel: [u64; 2],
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

/// The result of comparing traces.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct TraceDiff {
    /// Pixels in the submission.
    pub pixels: usize,
    /// Pixels that agree in every quantity they carry.
    pub agree: usize,
    /// The pixels that differ, each with its first difference.
    pub differences: Vec<Difference>,
    /// Quantities the reference has and the submission never carries (graded: none).
    pub missing: Vec<String>,
    /// Submission pixels the reference has no trace of.
    pub unmatched: Vec<[u64; 2]>,
    /// Quantities compared, over all pixels.
    pub compared: usize,
    /// The relative tolerance.
    pub tolerance: f64,
}

/// Read a trace file: JSON Lines, or one JSON object (which may span lines).
pub fn read(path: &Path) -> Result<Vec<Value>> {
    let bytes = crate::scene::read_capped(path, super::MAX_TRACE_BYTES)?;
    let source = crate::scene::SourceText::from_bytes(printable_path(path), bytes)?;
    let text = source.text.as_str();
    // One object over several lines?
    if let Ok(v) = serde_json::from_str::<Value>(text) {
        return match v {
            Value::Object(_) => Ok(vec![v]),
            Value::Array(items) => Ok(items),
            _ => Err(Error::Input(format!(
                "error: {}: a trace file holds JSON objects, one a line",
                source.name
            ))),
        };
    }
    let mut out = Vec::new();
    let mut offset = 0;
    for line in text.split('\n') {
        let start = offset;
        offset += line.len() + 1;
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).map_err(|e| {
            let col = e.column().saturating_sub(1).min(line.len());
            Error::Input(source.message_at(
                Some(start + col..start + col + 1),
                &format!("not a JSON object: {e}"),
            ))
        })?;
        if !v.is_object() {
            return Err(Error::Input(source.message_at(
                Some(start..start + line.len().max(1)),
                "a trace line must be a JSON object",
            )));
        }
        out.push(v);
    }
    Ok(out)
}

/// The pixel of a trace object.
fn pixel_of(v: &Value) -> Option<[u64; 2]> {
    let p = v.get("pixel")?.as_array()?;
    match p[..] {
        [ref i, ref j] => Some([i.as_u64()?, j.as_u64()?]),
        _ => None,
    }
}

/// The value at a dotted path (`camera.u`, `hit.t`).
fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, key| v.get(key))
}

/// Whether two values agree: numbers within `tol` relative (`|got − expected| ≤
/// tol·max(|expected|, 1)`: relative for magnitudes over 1, absolute under), arrays
/// element by element, `"inf"` and `null` exactly, other values equal.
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
/// reference trace (its objects by index).
fn quantities(reference: &Value) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = QUANTITIES
        .iter()
        .map(|(p, f)| (p.to_string(), f.to_string()))
        .collect();
    if let Some(objects) = reference.get("objects").and_then(Value::as_array) {
        for (k, o) in objects.iter().enumerate() {
            let index = o.get("index").and_then(Value::as_u64).unwrap_or(k as u64);
            for (q, f) in OBJECT_QUANTITIES {
                if o.get(*q).is_some() {
                    out.push((format!("objects[{index}].{q}"), f.to_string()));
                }
            }
        }
    }
    out.extend(
        HIT_QUANTITIES
            .iter()
            .map(|(p, f)| (p.to_string(), f.to_string())),
    );
    out
}

/// The value at a quantity's path: `objects[k].q` finds the object whose `index` is
/// `k` (or, without indices, the k-th).
fn lookup<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    if let Some(rest) = path.strip_prefix("objects[") {
        let (k, q) = rest.split_once("].")?;
        let k: u64 = k.parse().ok()?;
        let objects = v.get("objects")?.as_array()?;
        let o = objects
            .iter()
            .find(|o| o.get("index").and_then(Value::as_u64) == Some(k))
            .or_else(|| objects.get(k as usize))?;
        return o.get(q);
    }
    at(v, path)
}

/// Compare every submission trace with the reference trace of its pixel.
pub fn compare(reference: &[Value], test: &[Value], tol: f64) -> Result<TraceDiff> {
    let mut by_pixel = std::collections::HashMap::new();
    for r in reference {
        if let Some(p) = pixel_of(r) {
            by_pixel.insert(p, r);
        }
    }
    if by_pixel.is_empty() {
        return Err(Error::Input(
            "error: the reference holds no trace with a \"pixel\": [I, J] key".to_string(),
        ));
    }
    let mut diff = TraceDiff {
        tolerance: tol,
        ..TraceDiff::default()
    };
    let mut carried: std::collections::BTreeMap<String, bool> = Default::default();
    for t in test {
        let Some(p) = pixel_of(t) else {
            return Err(Error::Input(
                "error: a submitted trace has no \"pixel\": [I, J] key".to_string(),
            ));
        };
        diff.pixels += 1;
        let Some(r) = by_pixel.get(&p) else {
            diff.unmatched.push(p);
            continue;
        };
        let mut first = None;
        for (path, formula) in quantities(r) {
            let Some(expected) = lookup(r, &path) else {
                continue;
            };
            let has = lookup(t, &path);
            let key = generic(&path);
            let seen = carried.entry(key).or_insert(false);
            *seen |= has.is_some();
            let Some(got) = has else { continue };
            diff.compared += 1;
            if first.is_none() && !agrees(expected, got, tol) {
                first = Some(Difference {
                    pixel: p,
                    quantity: path.clone(),
                    expected: expected.clone(),
                    got: got.clone(),
                    check: formula,
                });
            }
        }
        match first {
            Some(d) => diff.differences.push(d),
            None => diff.agree += 1,
        }
    }
    diff.missing = carried
        .into_iter()
        .filter(|(_, seen)| !seen)
        .map(|(k, _)| k)
        .collect();
    Ok(diff)
}

/// `objects[3].disc` → `objects[].disc`: a quantity whatever the object.
fn generic(path: &str) -> String {
    match (path.find('['), path.find(']')) {
        (Some(a), Some(b)) => format!("{}[]{}", &path[..a], &path[b + 1..]),
        _ => path.to_string(),
    }
}

/// A value as a student reads it: numbers in full, vectors as `(x, y, z)`.
pub fn show(v: &Value) -> String {
    match v {
        Value::Array(items) => format!(
            "({})",
            items.iter().map(show).collect::<Vec<_>>().join(", ")
        ),
        Value::String(s) => s.clone(),
        // Whole numbers without the trailing `.0` JSON gives floats: (1, 0, 0).
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{}", x as i64),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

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

    #[test]
    fn the_first_difference_in_lecture_order_is_named() {
        let r = json!({"pixel": [2, 1],
            "camera": {"N": [0, 0, 5], "n": [0, 0, 1], "U": [1, 0, 0], "u": [1, 0, 0], "v": [0, 1, 0]},
            "objects": [{"kind": "sphere", "index": 0, "a": 1.0, "disc": 3.9}],
            "hit": null});
        let t = json!({"pixel": [2, 1],
            "camera": {"u": [0, 1, 0], "v": [1, 0, 0]},
            "objects": [{"index": 0, "disc": 2.0}]});
        let d = compare(&[r], &[t], 1e-4).unwrap();
        assert_eq!(d.differences.len(), 1);
        let first = &d.differences[0];
        assert_eq!(first.quantity, "camera.u");
        assert_eq!(first.check, "u = U / |U|");
        assert_eq!(show(&first.got), "(0, 1, 0)");
        assert!(
            d.missing.contains(&"camera.N".to_string()),
            "{:?}",
            d.missing
        );
        assert!(
            d.missing.contains(&"objects[].a".to_string()),
            "{:?}",
            d.missing
        );
        assert!(!d.missing.contains(&"objects[].disc".to_string()));
    }
}
