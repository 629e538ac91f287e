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
///
/// `max`, `mean` and `count` are exact. `median` and `p99` are the nearest-rank values,
/// exact over at most [`EXACT_VALUES`] values; over more (an image's pixels), the values
/// are kept in bins a 256th of a binade wide ([`Values`]) and each is the largest value of
/// the bin that holds its rank: the exact value when that bin holds one distinct value
/// only (as for the many exact zeros), otherwise above the exact one by at most 2⁻⁸
/// (0.4 %) of it (for normal numbers: `+0` shares its bin with the smallest subnormals,
/// which no error here comes near).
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

/// The most values of one error a [`Tally`] keeps one by one: `2¹⁷`, more than the
/// 100 000 cases of a `tracer report` family, so its statistics stay exact; beyond it the
/// tally bins them, so that an image's stage needs the same few megabytes at any size
/// (twelve errors of `2¹⁷` values are 12.6 MB).
pub const EXACT_VALUES: usize = 1 << 17;

/// The values of one error, in the order they were added: one by one up to
/// [`EXACT_VALUES`], then binned ([`ErrorStats`]).
#[derive(Clone, Debug)]
pub enum Values {
    /// Every value.
    Exact(Vec<f64>),
    /// Their count, sum (in order), largest, and bins.
    Binned(Bins),
}

impl Default for Values {
    fn default() -> Values {
        Values::Exact(Vec::new())
    }
}

/// Values binned by the top 20 bits of their order-preserving key (sign, exponent and 8
/// bits of the significand): 256 bins a binade, allocated a binade at a time as values
/// arrive, each with its count and its least and largest value.
#[derive(Clone, Debug, Default)]
pub struct Bins {
    count: usize,
    sum: f64,
    max: f64,
    /// By the key's top 12 bits (sign and exponent): that binade's 256 bins.
    binades: Vec<Option<Box<[Bin; 256]>>>,
}

/// One bin of [`Bins`].
#[derive(Clone, Copy, Debug)]
struct Bin {
    count: u64,
    least: f64,
    largest: f64,
}

impl Bins {
    /// The key whose order is the values' (for `f64` bits: negative values reversed below
    /// the positive ones).
    fn key(x: f64) -> u64 {
        let bits = x.to_bits();
        if bits >> 63 == 1 {
            !bits
        } else {
            bits | 1 << 63
        }
    }

    /// Add `x` (not NaN) after the values so far.
    fn add(&mut self, x: f64) {
        // The first value as it is, as `Iterator::sum` gives it (which starts from −0).
        self.sum = if self.count == 0 { x } else { self.sum + x };
        self.max = if self.count == 0 { x } else { self.max.max(x) };
        self.count += 1;
        let key = Bins::key(x);
        let (binade, bin) = ((key >> 52) as usize, ((key >> 44) & 0xFF) as usize);
        if self.binades.len() <= binade {
            self.binades.resize(binade + 1, None);
        }
        let empty = Bin {
            count: 0,
            least: f64::INFINITY,
            largest: f64::NEG_INFINITY,
        };
        let b = &mut self.binades[binade].get_or_insert_with(|| Box::new([empty; 256]))[bin];
        b.count += 1;
        b.least = b.least.min(x);
        b.largest = b.largest.max(x);
    }

    /// The nearest-rank value of rank `k` (0-based) as [`ErrorStats`] says.
    fn rank(&self, k: usize) -> f64 {
        let mut below = 0u64;
        for bins in self.binades.iter().flatten() {
            for b in bins.iter() {
                below += b.count;
                if below > k as u64 {
                    return b.largest;
                }
            }
        }
        self.max
    }

    fn stats(&self) -> ErrorStats {
        let n = self.count;
        let rank = |q: f64| self.rank(((q * n as f64).ceil() as usize).clamp(1, n) - 1);
        ErrorStats {
            max: self.max,
            mean: self.sum / n as f64,
            median: rank(0.5),
            p99: rank(0.99),
            count: n,
        }
    }
}

impl Values {
    /// Add `x` after the values so far.
    fn push(&mut self, x: f64) {
        match self {
            Values::Exact(v) if v.len() < EXACT_VALUES => v.push(x),
            Values::Exact(v) => {
                // Binned from here on: the values so far first, in their order.
                let mut bins = Bins::default();
                for &y in v.iter() {
                    bins.add(y);
                }
                bins.add(x);
                *self = Values::Binned(bins);
            }
            Values::Binned(bins) => bins.add(x),
        }
    }

    /// Add `later`'s values after these, in their order.
    fn extend(&mut self, later: Values) {
        match (&mut *self, later) {
            (Values::Exact(v), Values::Exact(w)) if v.len() + w.len() <= EXACT_VALUES => {
                v.extend(w)
            }
            (_, Values::Exact(w)) => {
                for x in w {
                    self.push(x);
                }
            }
            (_, Values::Binned(_)) => {
                unreachable!("tallies are put together in order, each added to the first")
            }
        }
    }

    /// The summary.
    fn stats(&self) -> ErrorStats {
        match self {
            Values::Exact(v) => ErrorStats::of(v),
            Values::Binned(bins) => bins.stats(),
        }
    }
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
    relative: Values,
    ulps: Values,
    surface: Values,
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
    /// the mean is summed in it). `later` must hold at most [`EXACT_VALUES`] values of
    /// each error: tallies are put together one after another, each into the first.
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
            t_relative_error: self.relative.stats(),
            t_error_ulps: self.ulps.stats(),
            surface_distance: self.surface.stats(),
            false_hits: self.verdicts[Verdict::FalseHit as usize],
            false_misses: self.verdicts[Verdict::FalseMiss as usize],
            disagreements_in_band: self.verdicts[Verdict::InBand as usize],
            misses_in_band: self.misses_in_band,
        }
    }
}

/// `f(i, j, tallies)` for every pixel of an `X × Y` image, in storage order (row 0 is the
/// top, `j = Y − 1`), each pixel judging its `K` forms into `tallies`: rows in parallel,
/// each written in place with tallies of its own, a batch of about [`BATCH_PIXELS`]
/// pixels at a time, and the rows' tallies then put together one after another in row
/// order ([`Tally::merge`]), so every statistic is the same bits whatever the thread
/// count (the mean is summed in pixel order), and the memory the rows' tallies take is
/// the batch's, whatever the image's size. `row_done` is called after each row.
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
    let mut tallies: [Tally; K] = std::array::from_fn(|_| Tally::default());
    let batch_rows = (BATCH_PIXELS / w.max(1)).max(1);
    for (b, batch) in pixels.chunks_mut(w.max(1) * batch_rows).enumerate() {
        let rows: Vec<[Tally; K]> = batch
            .par_chunks_mut(w.max(1))
            .enumerate()
            .map(|(r, row)| {
                let mut tallies = std::array::from_fn(|_| Tally::default());
                let j = (h - 1 - (b * batch_rows + r)) as u32;
                for (i, px) in row.iter_mut().enumerate() {
                    *px = f(i as u32, j, &mut tallies);
                }
                row_done();
                tallies
            })
            .collect();
        for row in rows {
            for (t, r) in tallies.iter_mut().zip(row) {
                t.merge(r);
            }
        }
    }
    (pixels, tallies)
}

/// Pixels whose tallies [`judge_pixels`] holds at once: `2¹⁶`, at most 6.3 MB for the
/// sphere stage's four forms (three errors of 8 bytes each, where every pixel hits; twice
/// that in the vectors' spare capacity), and some tens of milliseconds of work for each
/// core.
pub const BATCH_PIXELS: usize = 1 << 16;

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

    /// `n` values spread over many binades, with runs of exact zeros and repeats, from a
    /// seeded generator.
    fn spread(n: usize) -> Vec<f64> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        (0..n)
            .map(|k| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                match k % 5 {
                    0 => 0.0,
                    1 => 1.5e-7,
                    _ => 10f64.powf(-12.0 + 14.0 * u),
                }
            })
            .collect()
    }

    #[test]
    fn past_the_exact_limit_max_mean_and_count_stay_exact_and_ranks_bound_from_above() {
        let v = spread(3 * EXACT_VALUES + 7);
        let mut binned = Values::default();
        for &x in &v {
            binned.push(x);
        }
        assert!(matches!(binned, Values::Binned(_)));
        let (exact, got) = (ErrorStats::of(&v), binned.stats());
        assert_eq!(
            (got.max.to_bits(), got.mean.to_bits(), got.count),
            (exact.max.to_bits(), exact.mean.to_bits(), exact.count)
        );
        for (got, exact) in [(got.median, exact.median), (got.p99, exact.p99)] {
            assert!(
                exact <= got && got <= exact * (1.0 + 2f64.powi(-8)),
                "{got} for {exact}"
            );
        }
        // A rank whose bin holds one value is exact: 40 % of the values are 0 or 1.5e-7.
        let mut zeros = Values::default();
        for x in v.iter().map(|&x| if x < 1e-6 { 0.0 } else { x }) {
            zeros.push(x);
        }
        assert_eq!(zeros.stats().median, 0.0);
        // Put together in pieces, in order, the values give the same statistics.
        let mut pieces = Values::default();
        for chunk in v.chunks(1000) {
            pieces.extend(Values::Exact(chunk.to_vec()));
        }
        assert_eq!(pieces.stats(), got);
    }

    #[test]
    fn binned_ranks_keep_the_order_of_negative_values() {
        let v: Vec<f64> = (0..EXACT_VALUES + 1000)
            .map(|k| (k as f64 - 1000.0) * 0.5)
            .collect();
        let mut binned = Values::default();
        for &x in &v {
            binned.push(x);
        }
        let (exact, got) = (ErrorStats::of(&v), binned.stats());
        assert!(exact.median <= got.median && got.median <= exact.median * (1.0 + 2f64.powi(-8)));
        // Negated, the median is negative: still the largest value of its bin, above the
        // exact one by at most the bin's width.
        let mut low = Values::default();
        for &x in v.iter().rev() {
            low.push(-x);
        }
        let exact_low = ErrorStats::of(&v.iter().map(|x| -x).collect::<Vec<_>>());
        assert!(low.stats().median >= exact_low.median);
        assert!(low.stats().median - exact_low.median <= exact_low.median.abs() * 2f64.powi(-8));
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
