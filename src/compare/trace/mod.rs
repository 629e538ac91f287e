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

mod judge;
mod reference;
mod vocabulary;

use std::collections::BTreeSet;
use std::io::BufRead;

use serde_json::Value;

use super::jsonl::Items;
use super::mistakes::{self, Mistake};
use crate::error::{Error, Result};

pub use judge::{agrees, lookup, number, pixel_of, show};
use judge::{generic, judge, quantities, requirement_of};
pub use reference::{Reference, check_reference_has};
use vocabulary::check_keys;
pub use vocabulary::{
    BOX_KEYS, CAMERA_KEYS, HIT_KEYS, HIT_QUANTITIES, OBJECT_QUANTITIES, QUANTITIES, RAY_KEYS,
    RENDER_KEYS, SPHERE_KEYS, TOP_KEYS, check_requirements, requirement_names,
};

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
    // At most MAX_LISTED kinds are kept (a hostile file may misspell every key
    // differently); the rest are counted under one entry.
    const MORE: &str = "…";
    let known = problems.iter().any(|q| q.quantity == quantity);
    let (quantity, message): (String, Box<dyn FnOnce() -> String>) =
        if !known && problems.len() >= MAX_LISTED {
            (
                MORE.to_string(),
                Box::new(|| "and more problems of other kinds, not listed".to_string()),
            )
        } else {
            (quantity, Box::new(message))
        };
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
    let mut tally = Tally::default();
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
        let PixelVerdict {
            first,
            graded,
            wrong,
        } = grade_pixel(&r, &t, (p, line), rules, &mut tally);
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
    diff.compared = tally.compared;
    diff.agreed = tally.agreed;
    diff.problems = tally.problems;
    // Required quantities left out are failures, listed as problems, not here.
    diff.not_graded = tally
        .carried
        .into_iter()
        .filter(|(q, seen)| !seen && !rules.required.contains(&q.replace("[]", "")))
        .map(|(k, _)| k)
        .collect();
    diff.not_in_reference = tally.absent.into_iter().collect();
    diff.mistake = evidence.verdict(diff.resolution);
    Ok(diff)
}

/// What the pixels graded so far add up to, beyond their verdicts.
#[derive(Default)]
struct Tally {
    /// Each reference quantity (generic), in the lecture's order, and whether the
    /// submission ever carries it.
    carried: Vec<(String, bool)>,
    /// Quantities the submission carries that the reference lacks.
    absent: BTreeSet<String>,
    /// What is wrong with what the submission carries, one entry a kind.
    problems: Vec<Problem>,
    /// Quantities compared, and of them within the tolerance.
    compared: usize,
    agreed: usize,
}

/// One pixel's verdict.
struct PixelVerdict {
    /// The first quantity that differs, in the lecture's order.
    first: Option<Difference>,
    /// Quantities graded.
    graded: usize,
    /// A key the tracer does not know, or a required quantity left out.
    wrong: bool,
}

/// Grade submission trace `t` of pixel `p` (on `line`) against reference trace `r`:
/// its keys, then every quantity in the lecture's order.
fn grade_pixel(
    r: &Value,
    t: &Value,
    (p, line): ([u64; 2], usize),
    rules: &TraceRules,
    tally: &mut Tally,
) -> PixelVerdict {
    let mut wrong = false;
    for (quantity, message) in check_keys(r, t, &mut tally.absent) {
        wrong = true;
        add_problem(&mut tally.problems, quantity, || message, p, line);
    }
    let mut first = None;
    let mut graded = 0;
    let mut differs = |path: String, expected: &Value, got: &Value, check: String| {
        if first.is_none() {
            first = Some(Difference {
                pixel: p,
                line,
                quantity: path,
                expected: expected.clone(),
                got: got.clone(),
                check,
            });
        }
    };
    for (path, formula) in quantities(r) {
        let required =
            !rules.required.is_empty() && rules.required.contains(&requirement_of(&path));
        // A hit (or lit steps) where the reference has none, or none where it has one:
        // graded by being there or null, not by value. A miss has no `render.lit`.
        let null = Value::Null;
        let presence = match path.as_str() {
            "hit" => Some((r.get("hit"), t.get("hit"))),
            "render.lit" => Some((Some(lookup(r, &path).unwrap_or(&null)), lookup(t, &path))),
            _ => None,
        };
        if let Some((e, g)) = presence {
            match (e, g) {
                (Some(e), Some(g)) => {
                    graded += 1;
                    tally.compared += 1;
                    if e.is_null() == g.is_null() {
                        tally.agreed += 1;
                    } else {
                        differs(path, e, g, formula.to_string());
                    }
                }
                (Some(_), None) if required && path == "hit" => {
                    wrong = true;
                    add_missing(&mut tally.problems, "hit", p, line);
                }
                _ => {}
            }
            continue;
        }
        let Some(expected) = lookup(r, &path) else {
            continue;
        };
        let has = lookup(t, &path);
        let g = generic(&path);
        match tally.carried.iter_mut().find(|(q, _)| *q == g) {
            Some((_, seen)) => *seen |= has.is_some(),
            None => tally.carried.push((g, has.is_some())),
        }
        let Some(got) = has else {
            if required {
                wrong = true;
                add_missing(&mut tally.problems, &path, p, line);
            }
            continue;
        };
        let Some(verdict) = judge(r, &path, expected, got, rules.tolerance) else {
            continue;
        };
        tally.compared += 1;
        graded += 1;
        if verdict {
            tally.agreed += 1;
        } else {
            let number_as_text = got
                .as_str()
                .is_some_and(|g| g.trim().parse::<f64>().is_ok());
            let hint = if expected.is_null() && !got.is_null() {
                " (write null when there is none)"
            } else if number_as_text && !expected.is_string() {
                " (a number written as a string: drop the quotes)"
            } else {
                ""
            };
            differs(path, expected, got, format!("{formula}{hint}"));
        }
    }
    PixelVerdict {
        first,
        graded,
        wrong,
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

/// How well a mistake's prediction explains the submission `t` where it differs from
/// the reference `r`: 0 unless every quantity the submission carries that the
/// prediction holds agrees with it; else how many of them are not the reference's (the
/// telling ones).
pub fn explains(predicted: &Value, r: &Value, t: &Value, tol: f64) -> usize {
    let mut telling = 0;
    for (path, _) in quantities(r) {
        if path == "hit" || path == "render.lit" {
            continue;
        }
        let (Some(p), Some(got)) = (lookup(predicted, &path), lookup(t, &path)) else {
            continue;
        };
        match judge(predicted, &path, p, got, tol) {
            Some(false) => return 0,
            Some(true) => {
                let reference = lookup(r, &path).and_then(|e| judge(r, &path, e, got, tol));
                if reference != Some(true) {
                    telling += 1;
                }
            }
            None => {}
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
}
