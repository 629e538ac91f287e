//! The report's conclusions: for each family of cases, which form and precision to use
//! and why, in one line — chosen by a rule written down here, from the measured errors
//! and the counted operations (not the timings, which vary by ±20 % between runs and are
//! noise under `--quick`).
//!
//! The rule: a row is *fit* when it makes no false hit or false miss (for a box, no miss
//! of a ray through an edge or corner either: the boundary counts as inside) and its p99
//! error is within the budget of its family's stage. Of the fit rows, `f32` is taken when it
//! has one (half the memory and bandwidth, twice the SIMD lanes), else `f64`; of those,
//! the one with the fewest operations per test (for the render kernels, the fewest
//! intersection tests per ray; the measured speed breaks a tie). The line says what was
//! chosen, its error, and why the cheaper rows were not.

use super::{Accuracy, Family, Row};

/// The p99 error a ray direction may have, in angular pixel pitches: 1/16, the budget
/// `--precision auto` gives the depth error (a sixteenth of a pixel is invisible, and
/// leaves room for the rest of the pipeline).
pub const DIRECTION_BUDGET: f64 = 1.0 / 16.0;

/// The p99 relative `t` error a hit may have: `1e-4`, the tolerance `tracer compare`
/// grades a student's `t` with — a form that misses it would fail its own grading.
pub const T_BUDGET: f64 = 1e-4;

/// The budget of a family's rows.
fn budget(f: &Family) -> f64 {
    if f.stage == "rays" {
        DIRECTION_BUDGET
    } else if f.stage == "shadow" {
        // A shadow method has no error but its wrong verdicts (acne and leaks).
        f64::INFINITY
    } else {
        T_BUDGET
    }
}

/// The wrong verdicts of a row, in words: false hits and false misses, and for a box
/// a miss inside the band where exact arithmetic puts `tnear = tfar` (the boundary
/// counts as inside, so such a miss is a hole in an edge). `None` when it has none.
fn wrong_verdicts(f: &Family, r: &Row) -> Option<String> {
    match &r.accuracy {
        Accuracy::Hits(h) if h.false_hits + h.false_misses > 0 => Some(format!(
            "{} false hits and {} false misses",
            h.false_hits, h.false_misses
        )),
        Accuracy::Shadow { acne, leaks, .. } if acne + leaks > 0 => {
            Some(format!("{acne} acne and {leaks} leaks"))
        }
        Accuracy::Hits(h) if f.stage == "slab" && h.misses_in_band > 0 => Some(format!(
            "{} misses of rays through an edge or corner, which count as inside",
            h.misses_in_band
        )),
        _ => None,
    }
}

/// Whether a row decides every case right: no false hit or miss (and, for a box, no
/// miss on an edge). The plot's Pareto front is drawn through these only.
pub fn decides_right(f: &Family, r: &Row) -> bool {
    wrong_verdicts(f, r).is_none()
}

/// What makes a row unfit, in words; `None` when it is fit.
fn unfit(f: &Family, r: &Row) -> Option<String> {
    let verdicts = wrong_verdicts(f, r);
    let error = r.accuracy.headline();
    let over = (error > budget(f)).then(|| {
        if f.stage == "rays" {
            format!("p99 error {} pixel pitches, over 1/16", super::sci(error))
        } else {
            format!("p99 t error {}, over 1e-4", super::sci(error))
        }
    });
    match (verdicts, over) {
        (Some(v), Some(o)) => Some(format!("{v}, {o}")),
        (Some(v), None) => Some(v),
        (None, o) => o,
    }
}

/// The cost the rule orders fit rows by: operations per test, or intersection tests
/// per ray for the render kernels.
fn cost(r: &Row) -> f64 {
    r.ops_per_test
        .map(|o| o.flops())
        .or(r.tests_per_ray)
        .unwrap_or(f64::INFINITY)
}

fn cost_words(r: &Row) -> String {
    match (r.ops_per_test, r.tests_per_ray) {
        (Some(o), _) => format!("{:.0} operations a test", o.flops()),
        (None, Some(t)) => format!("{t:.2} intersection tests a ray"),
        _ => String::new(),
    }
}

fn error_words(f: &Family, r: &Row) -> String {
    let e = super::sci(r.accuracy.headline());
    if f.stage == "rays" {
        format!("p99 error {e} pixel pitches")
    } else {
        format!("no false hits or misses, p99 t error {e}")
    }
}

/// The row the rule chooses for a family, if any is fit.
pub fn choose(f: &Family) -> Option<&Row> {
    let fit: Vec<&Row> = f.rows.iter().filter(|r| unfit(f, r).is_none()).collect();
    let precision = if fit.iter().any(|r| r.precision == "f32") {
        "f32"
    } else {
        "f64"
    };
    fit.into_iter()
        .filter(|r| r.precision == precision)
        .min_by(|a, b| {
            cost(a).total_cmp(&cost(b)).then(
                b.speed
                    .mtests_per_second
                    .total_cmp(&a.speed.mtests_per_second),
            )
        })
}

/// The family's conclusion, one line of Markdown.
pub fn conclusion(f: &Family) -> String {
    let head = format!("**{}** ({})", super::cell(&f.name), f.stage);
    let Some(chosen) = choose(f) else {
        let best = f
            .rows
            .iter()
            .min_by(|a, b| a.accuracy.headline().total_cmp(&b.accuracy.headline()));
        return match best {
            Some(b) => format!(
                "{head}: no form is fit here — the least error is {} in {}: {}",
                super::cell(&b.form),
                b.precision,
                unfit(f, b).unwrap_or_default()
            ),
            None => format!("{head}: no form was measured"),
        };
    };
    let mut line = format!(
        "{head}: **{} in {}** — {}, {}",
        super::cell(&chosen.form),
        chosen.precision,
        error_words(f, chosen),
        cost_words(chosen)
    );
    // Why not the cheaper rows: the cheapest unfit row of the chosen precision, and
    // for an f64 choice the best f32 row.
    let cheaper = f
        .rows
        .iter()
        .filter(|r| r.precision == chosen.precision && cost(r) < cost(chosen))
        .filter_map(|r| Some((r, unfit(f, r)?)))
        .min_by(|a, b| cost(a.0).total_cmp(&cost(b.0)));
    if let Some((r, why)) = cheaper {
        line += &format!("; {} ({}) has {why}", super::cell(&r.form), cost_words(r));
    }
    if chosen.precision == "f64"
        && let Some(r) = f
            .rows
            .iter()
            .filter(|r| r.precision == "f32")
            .min_by(|a, b| a.accuracy.headline().total_cmp(&b.accuracy.headline()))
    {
        line += &format!(
            "; in f32 the best, {}, has {}",
            super::cell(&r.form),
            unfit(f, r).unwrap_or_default()
        );
    }
    line
}
