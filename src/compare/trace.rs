//! Trace comparison: a student's per-pixel values (JSON Lines as `--pixels` writes
//! them, or single `--pixel --json` objects) against the tracer's, quantity by
//! quantity in the lecture's order, naming the first that differs and the formula to
//! check.

use serde_json::Value;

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
    /// Quantities the reference has and the submission never carries (not graded).
    pub missing: Vec<String>,
    /// Reference pixels the submission does not have.
    pub missing_pixels: Vec<[u64; 2]>,
    /// Submission pixels that carry none of the reference's quantities.
    pub empty_pixels: Vec<[u64; 2]>,
    /// Submission pixels the reference has no trace of.
    pub unmatched: Vec<[u64; 2]>,
    /// Quantities compared, over all pixels.
    pub compared: usize,
    /// The relative tolerance.
    pub tolerance: f64,
}

impl TraceDiff {
    /// Every submitted pixel agrees, every reference pixel is submitted, and something
    /// was graded.
    pub fn pass(&self) -> bool {
        self.differences.is_empty()
            && self.unmatched.is_empty()
            && self.missing_pixels.is_empty()
            && self.empty_pixels.is_empty()
            && self.compared > 0
    }
}

/// A trace file: JSON Lines (one object a line), a JSON array of objects, or one object
/// over several lines; its objects with the line each starts on, parsed when asked for.
pub struct Traces {
    source: crate::scene::SourceText,
    /// JSON Lines: each object's byte range.
    lines: Vec<std::ops::Range<usize>>,
    /// An array or a single object, parsed whole.
    whole: Vec<Value>,
}

impl Traces {
    /// Read a trace file's bytes (`name` for messages).
    pub fn parse(name: String, bytes: Vec<u8>) -> Result<Traces> {
        let source = crate::scene::SourceText::from_bytes(name, bytes)?;
        let text = source.text.as_str();
        // JSON Lines when the first non-blank line is a whole object.
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        let jsonl = serde_json::from_str::<Value>(first).is_ok_and(|v| v.is_object());
        if !jsonl {
            let whole = match serde_json::from_str::<Value>(text) {
                Ok(v @ Value::Object(_)) => vec![v],
                Ok(Value::Array(items)) if items.iter().all(Value::is_object) => items,
                Ok(_) => {
                    return Err(Error::Input(format!(
                        "error: {}: a trace file holds JSON objects, one a line (or an array of them)",
                        source.name
                    )));
                }
                Err(e) => {
                    let (line, col) = (e.line(), e.column());
                    let at = text
                        .split_inclusive('\n')
                        .take(line.saturating_sub(1))
                        .map(str::len)
                        .sum::<usize>()
                        + col.saturating_sub(1);
                    let at = at.min(text.len());
                    return Err(Error::Input(
                        source.message_at(Some(at..at + 1), &format!("not JSON: {e}")),
                    ));
                }
            };
            return Ok(Traces {
                source,
                lines: Vec::new(),
                whole,
            });
        }
        let mut lines = Vec::new();
        let mut offset = 0;
        for line in text.split('\n') {
            let start = offset;
            offset += line.len() + 1;
            if !line.trim().is_empty() {
                lines.push(start..start + line.len());
            }
        }
        Ok(Traces {
            source,
            lines,
            whole: Vec::new(),
        })
    }

    /// How many objects.
    pub fn len(&self) -> usize {
        self.lines.len() + self.whole.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every object's pixel, in order.
    pub fn pixels(&self) -> Result<Vec<[u64; 2]>> {
        (0..self.len())
            .map(|k| self.get(k).map(|(_, p)| p))
            .collect()
    }

    /// Object `k` and its pixel, or an error at its line.
    fn get(&self, k: usize) -> Result<(Value, [u64; 2])> {
        let (v, span) = if k < self.whole.len() {
            (self.whole[k].clone(), None)
        } else {
            let range = &self.lines[k - self.whole.len()];
            let line = &self.source.text[range.clone()];
            let v: Value = serde_json::from_str(line).map_err(|e| {
                let col = e.column().saturating_sub(1).min(line.len());
                Error::Input(self.source.message_at(
                    Some(range.start + col..range.start + col + 1),
                    &format!("not a JSON object: {e}"),
                ))
            })?;
            (v, Some(range.clone()))
        };
        let fail = |m: &str| Error::Input(self.source.message_at(span.clone(), m));
        if !v.is_object() {
            return Err(fail("a trace must be a JSON object"));
        }
        let pixel = pixel_of(&v)
            .ok_or_else(|| fail("a trace needs \"pixel\": [I, J], two whole numbers ≥ 0"))?;
        Ok((v, pixel))
    }
}

/// The pixel of a trace object: two whole numbers (written `2` or `2.0`).
fn pixel_of(v: &Value) -> Option<[u64; 2]> {
    let p = v.get("pixel")?.as_array()?;
    let whole = |x: &Value| -> Option<u64> {
        x.as_u64().or_else(|| {
            let f = x.as_f64()?;
            (f >= 0.0 && f.fract() == 0.0 && f < 4_294_967_296.0).then_some(f as u64)
        })
    };
    match p[..] {
        [ref i, ref j] => Some([whole(i)?, whole(j)?]),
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
/// reference trace (its objects by index). `hit` stands for itself, where it is `null`
/// on one side only (a hit where there is none, or none where there is one).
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
    out.push((
        "hit".to_string(),
        "the nearest hit over all objects, or none".to_string(),
    ));
    out.extend(
        HIT_QUANTITIES
            .iter()
            .map(|(p, f)| (p.to_string(), f.to_string())),
    );
    out
}

/// The value at a quantity's path: `objects[k].q` finds the object whose `index` is
/// `k` — by position only in a list that gives no indices.
fn lookup<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    if let Some(rest) = path.strip_prefix("objects[") {
        let (k, q) = rest.split_once("].")?;
        let k: u64 = k.parse().ok()?;
        let objects = v.get("objects")?.as_array()?;
        let indexed = objects.iter().any(|o| o.get("index").is_some());
        let o = if indexed {
            objects
                .iter()
                .find(|o| o.get("index").and_then(Value::as_u64) == Some(k))?
        } else {
            objects.get(k as usize)?
        };
        return o.get(q);
    }
    at(v, path)
}

/// Compare every submission trace with the reference trace of its pixel.
pub fn compare(reference: &Traces, test: &Traces, tol: f64) -> Result<TraceDiff> {
    // The reference indexed by pixel; each object parsed again when it is needed, so
    // that a dump of every pixel costs its text and this index, not its parsed tree.
    let mut by_pixel = std::collections::HashMap::with_capacity(reference.len());
    let mut order = Vec::with_capacity(reference.len());
    for k in 0..reference.len() {
        let (_, p) = reference.get(k)?;
        if by_pixel.insert(p, k).is_none() {
            order.push(p);
        }
    }
    if by_pixel.is_empty() {
        return Err(Error::Input(
            "error: the reference holds no trace".to_string(),
        ));
    }
    let mut diff = TraceDiff {
        tolerance: tol,
        ..TraceDiff::default()
    };
    let mut carried: std::collections::BTreeMap<String, bool> = Default::default();
    let mut seen = std::collections::HashSet::new();
    for k in 0..test.len() {
        let (t, p) = test.get(k)?;
        diff.pixels += 1;
        seen.insert(p);
        let Some(&rk) = by_pixel.get(&p) else {
            diff.unmatched.push(p);
            continue;
        };
        let (r, _) = reference.get(rk)?;
        let mut first = None;
        let mut graded = 0;
        for (path, formula) in quantities(&r) {
            if path == "hit" {
                // A hit where the reference has none, or none where it has one.
                if let (Some(e), Some(g)) = (r.get("hit"), t.get("hit")) {
                    graded += 1;
                    if e.is_null() != g.is_null() && first.is_none() {
                        first = Some(Difference {
                            pixel: p,
                            quantity: path,
                            expected: e.clone(),
                            got: g.clone(),
                            check: formula,
                        });
                    }
                }
                continue;
            }
            let Some(expected) = lookup(&r, &path) else {
                continue;
            };
            let has = lookup(&t, &path);
            let seen_key = carried.entry(generic(&path)).or_insert(false);
            *seen_key |= has.is_some();
            let Some(got) = has else { continue };
            diff.compared += 1;
            graded += 1;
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
            None if graded == 0 => diff.empty_pixels.push(p),
            None => diff.agree += 1,
        }
    }
    diff.missing_pixels = order.into_iter().filter(|p| !seen.contains(p)).collect();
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

/// A value as a student reads it: numbers in full, vectors as `(x, y, z)`, strings in
/// quotes (so that the string "1" does not read as the number 1), `null` as none.
pub fn show(v: &Value) -> String {
    match v {
        Value::Array(items) => format!(
            "({})",
            items.iter().map(show).collect::<Vec<_>>().join(", ")
        ),
        Value::String(s) => format!("{s:?}"),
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
        let traces = |v: &Value| Traces::parse("t".into(), format!("{v}\n").into_bytes()).unwrap();
        let d = compare(&traces(&r), &traces(&t), 1e-4).unwrap();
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
