//! Measuring a form against its reference — the one measuring code of the stages (their
//! JSON files) and of `tracer report`.
//!
//! A *form* is one way of computing a lecture quantity (the lecture's sphere discriminant,
//! the stable one, …) at the run's precision `T`. Its *reference* is the same quantity
//! computed from the same rounded inputs one precision higher ([`Real::Reference`]: `f64`
//! for `f32`, double-double for `f64`). Each case (a ray against an object) is judged —
//! hit or miss as the reference says ([`Verdict`]), and where both hit, how far the form's
//! `t` is from the reference's, relatively and in units in the last place of `T`, and how
//! far its hit point is from the surface — and a [`Tally`] of judged cases becomes a
//! [`FormReport`].

use serde::Serialize;

use crate::precision::Real;

/// Summary statistics of a per-case error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (nearest rank).
    pub median: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// How many values were summarised.
    pub count: usize,
}

impl ErrorStats {
    /// Statistics of `values` (NaN-free); all zero for an empty slice.
    pub fn of(values: &[f64]) -> ErrorStats {
        let n = values.len();
        if n == 0 {
            return ErrorStats {
                max: 0.0,
                mean: 0.0,
                median: 0.0,
                p99: 0.0,
                count: 0,
            };
        }
        // Nearest rank: the ⌈q·n⌉-th smallest value, found by selection (O(n)).
        let mut scratch = values.to_vec();
        let mut rank = |q: f64| {
            let k = ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
            *scratch.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let (median, p99) = (rank(0.5), rank(0.99));
        ErrorStats {
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            // Summed in order: the same bits whatever the thread count.
            mean: values.iter().sum::<f64>() / n as f64,
            median,
            p99,
            count: n,
        }
    }
}

/// How a form's hit-or-miss compares with the reference's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Both hit, or both miss.
    Agree = 0,
    /// The form hits, the reference misses, outside the tangency band.
    FalseHit = 1,
    /// The form misses, the reference hits, outside the tangency band.
    FalseMiss = 2,
    /// They disagree inside the tangency band, where the run's precision cannot decide
    /// (not counted as an error).
    InBand = 3,
}

impl Verdict {
    /// The verdict of a form that says `hit` where the reference says `reference`;
    /// `in_band` when the case lies inside the tangency band of the run's precision.
    pub fn of(hit: bool, reference: bool, in_band: bool) -> Verdict {
        match (hit, reference) {
            (a, b) if a == b => Verdict::Agree,
            _ if in_band => Verdict::InBand,
            (true, false) => Verdict::FalseHit,
            _ => Verdict::FalseMiss,
        }
    }
}

/// `|x − r| / |r|` (guarded against `r = 0`).
pub fn relative(x: f64, reference: f64) -> f64 {
    (x - reference).abs() / reference.abs().max(f64::MIN_POSITIVE)
}

/// `|x − r|` in units in the last place of `T` at `r`: `ulp(r) = 2ε·2^⌊log₂|r|⌋` with `ε`
/// the unit roundoff of `T` (so a correctly rounded `x` is within ½).
pub fn ulps<T: Real>(x: f64, reference: f64) -> f64 {
    let r = reference.abs().max(f64::MIN_POSITIVE);
    let ulp = 2.0 * T::UNIT_ROUNDOFF * 2f64.powi(r.log2().floor() as i32);
    (x - reference).abs() / ulp
}

/// One case judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judged {
    /// Hit or miss against the reference.
    pub verdict: Verdict,
    /// The form hits.
    pub hit: bool,
    /// Where both hit: `(relative error of t, error of t in ulps of T)`.
    pub t: Option<(f64, f64)>,
    /// Where the form hits: the distance of its hit point from the surface of the object
    /// it hit, in units of that object's size (`R` for a sphere).
    pub surface: Option<f64>,
}

impl Judged {
    /// Judge a form that found `t` (or nothing) against the reference's `t_ref`;
    /// `surface` is the distance of the form's hit point from the surface (in units of
    /// the object's size), computed by the caller where the form hits.
    pub fn of<T: Real>(
        t: Option<f64>,
        t_ref: Option<f64>,
        in_band: bool,
        surface: Option<f64>,
    ) -> Judged {
        Judged {
            verdict: Verdict::of(t.is_some(), t_ref.is_some(), in_band),
            hit: t.is_some(),
            t: t.zip(t_ref).map(|(t, r)| (relative(t, r), ulps::<T>(t, r))),
            surface: t.and(surface),
        }
    }
}

/// The judged cases of one form.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    relative: Vec<f64>,
    ulps: Vec<f64>,
    surface: Vec<f64>,
    verdicts: [u64; 4],
    misses_in_band: u64,
    hits: u64,
    cases: u64,
}

impl Tally {
    /// Count one case.
    pub fn add(&mut self, j: &Judged) {
        self.cases += 1;
        self.hits += u64::from(j.hit);
        self.verdicts[j.verdict as usize] += 1;
        self.misses_in_band += u64::from(j.verdict == Verdict::InBand && !j.hit);
        if let Some((rel, ulps)) = j.t {
            self.relative.push(rel);
            self.ulps.push(ulps);
        }
        if let Some(s) = j.surface {
            self.surface.push(s);
        }
    }

    /// Add the cases of `later`, which come after these (the order of the cases is kept:
    /// the mean is summed in it).
    pub fn merge(&mut self, later: Tally) {
        self.relative.extend(later.relative);
        self.ulps.extend(later.ulps);
        self.surface.extend(later.surface);
        for (v, w) in self.verdicts.iter_mut().zip(later.verdicts) {
            *v += w;
        }
        self.misses_in_band += later.misses_in_band;
        self.hits += later.hits;
        self.cases += later.cases;
    }

    /// The summary.
    pub fn report(&self) -> FormReport {
        FormReport {
            cases: self.cases,
            hits: self.hits,
            t_relative_error: ErrorStats::of(&self.relative),
            t_error_ulps: ErrorStats::of(&self.ulps),
            surface_distance: ErrorStats::of(&self.surface),
            false_hits: self.verdicts[Verdict::FalseHit as usize],
            false_misses: self.verdicts[Verdict::FalseMiss as usize],
            disagreements_in_band: self.verdicts[Verdict::InBand as usize],
            misses_in_band: self.misses_in_band,
        }
    }
}

/// `f(i, j, tallies)` for every pixel of an `X × Y` image, in storage order (row 0 is the
/// top, `j = Y − 1`), each pixel judging its `K` forms into `tallies`: rows in parallel,
/// each written in place with tallies of its own, which are then put together in row
/// order ([`Tally::merge`]), so every statistic is the same bits whatever the thread
/// count (the mean is summed in pixel order). `row_done` is called after each row.
pub fn judge_pixels<P, const K: usize>(
    x: u32,
    y: u32,
    row_done: &(dyn Fn() + Sync),
    f: impl Fn(u32, u32, &mut [Tally; K]) -> P + Sync,
) -> (Vec<P>, [Tally; K])
where
    P: Clone + Default + Send,
{
    use rayon::prelude::*;
    let (w, h) = (x as usize, y as usize);
    let mut pixels = vec![P::default(); w * h];
    let empty = || std::array::from_fn(|_| Tally::default());
    let tallies = pixels
        .par_chunks_mut(w.max(1))
        .enumerate()
        .map(|(r, row)| {
            let mut tallies = empty();
            let j = (h - 1 - r) as u32;
            for (i, px) in row.iter_mut().enumerate() {
                *px = f(i as u32, j, &mut tallies);
            }
            row_done();
            tallies
        })
        .reduce(empty, |mut before, after| {
            for (b, a) in before.iter_mut().zip(after) {
                b.merge(a);
            }
            before
        });
    (pixels, tallies)
}

/// Accuracy of one form over a set of cases.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FormReport {
    /// Cases judged.
    pub cases: u64,
    /// Cases the form calls a hit.
    pub hits: u64,
    /// Relative error `|t − t_ref| / t_ref` where the form and the reference both hit.
    pub t_relative_error: ErrorStats,
    /// The same error in units in the last place of the run's precision at `t_ref`.
    pub t_error_ulps: ErrorStats,
    /// Distance of the form's hit point from the surface of the object it hit, in units of
    /// that object's size (`R` for a sphere, the half-diagonal for a box).
    pub surface_distance: ErrorStats,
    /// Cases the form calls a hit where the reference misses, outside the tangency band.
    pub false_hits: u64,
    /// Cases the form calls a miss where the reference hits, outside the tangency band.
    pub false_misses: u64,
    /// Disagreements inside the tangency band (not errors: the run's precision cannot
    /// decide there).
    pub disagreements_in_band: u64,
    /// Of those, the cases the form misses (the reference hits): 0 for a form that is
    /// conservative, as the robust slab test is by construction.
    pub misses_in_band: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_stats_use_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = ErrorStats::of(&v);
        assert_eq!((s.median, s.p99, s.max, s.count), (50.0, 99.0, 100.0, 100));
        assert!((s.mean - 50.5).abs() < 1e-12);
        assert_eq!(ErrorStats::of(&[]).count, 0);
    }

    #[test]
    fn verdicts_keep_false_hits_and_misses_apart() {
        assert_eq!(Verdict::of(true, true, false), Verdict::Agree);
        assert_eq!(Verdict::of(true, false, false), Verdict::FalseHit);
        assert_eq!(Verdict::of(false, true, false), Verdict::FalseMiss);
        assert_eq!(Verdict::of(false, true, true), Verdict::InBand);
        let mut tally = Tally::default();
        for j in [
            Judged::of::<f32>(Some(1.0), Some(1.0), false, Some(0.0)),
            Judged::of::<f32>(Some(1.0), None, false, Some(0.0)),
            Judged::of::<f32>(None, Some(1.0), false, None),
            Judged::of::<f32>(None, Some(1.0), true, None),
        ] {
            tally.add(&j);
        }
        let r = tally.report();
        assert_eq!(
            (
                r.cases,
                r.hits,
                r.false_hits,
                r.false_misses,
                r.disagreements_in_band
            ),
            (4, 2, 1, 1, 1)
        );
        assert_eq!(r.t_relative_error.count, 1);
    }

    #[test]
    fn ulps_count_units_in_the_last_place() {
        // At 1, an f32 ulp is 2^-23.
        assert_eq!(ulps::<f32>(1.0 + 2f64.powi(-23), 1.0), 1.0);
        assert_eq!(ulps::<f64>(3.0 + 2.0 * 2f64.powi(-51), 3.0), 2.0);
    }
}
