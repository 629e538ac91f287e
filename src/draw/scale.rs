//! Scales for false-colour images and their colour bars: linear, or logarithmic when the
//! values span decades, with tick values that are round numbers and labels with just
//! enough digits to tell the ticks apart.

use super::{fmt_num, typographic_minus};

/// A value range mapped onto `[0, 1]` for a colour map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// The smallest value (maps to 0).
    pub lo: f64,
    /// The largest value (maps to 1).
    pub hi: f64,
    /// Logarithmic: chosen when `lo > 0` and `hi/lo ≥` [`LOG_RATIO`].
    pub log: bool,
}

/// From this ratio of largest to smallest value on, a scale is logarithmic: two decades.
/// A linear scale would give the lowest of them under 1 % of the colours (the huge
/// sphere's ground, Z from 1 to 450, was one colour).
pub const LOG_RATIO: f64 = 100.0;

impl Scale {
    /// The scale of the finite values of `values`; `None` if there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Scale> {
        let (lo, hi) = values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        (lo <= hi).then(|| Scale {
            lo,
            hi,
            log: lo > 0.0 && hi / lo >= LOG_RATIO,
        })
    }

    /// Where `x` falls, in `[0, 1]` (clamped; a range of one value maps to 0).
    pub fn frac(&self, x: f64) -> f64 {
        let (a, b, x) = if self.log {
            (self.lo.ln(), self.hi.ln(), x.max(self.lo).ln())
        } else {
            (self.lo, self.hi, x)
        };
        if b > a {
            ((x - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Round tick values inside the range with their labels, at most `max` of them
    /// (at least the range's one value when it has only one).
    pub fn ticks(&self, max: usize) -> Vec<(f64, String)> {
        if self.log {
            log_ticks(self.lo, self.hi, max)
        } else {
            linear_ticks(self.lo, self.hi, max)
        }
    }
}

/// The smallest of 1, 2, 5 × 10^k that is at least `x > 0`.
fn nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// Multiples of a 1-2-5 step inside `[lo, hi]`, labelled with the decimals of the step.
fn linear_ticks(lo: f64, hi: f64, max: usize) -> Vec<(f64, String)> {
    if hi <= lo || max < 2 {
        return vec![(lo, fmt_num(lo))];
    }
    let step = nice_step((hi - lo) / (max - 1) as f64);
    // Decimals that show the step: 0.5 → 1, 0.25 cannot occur, 20 → 0.
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    // Scientific notation when the values are large or small, with as many mantissa
    // digits as the step needs at that magnitude (1.0001e3, 1.0002e3, not 1.00e3 twice).
    let big = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&big);
    let mantissa = (big.log10().floor() - step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let mut ticks: Vec<(f64, String)> = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            // −0 prints as 0.
            let shown = if v == 0.0 { 0.0 } else { v };
            let label = if shown == 0.0 {
                "0".to_string()
            } else if scientific {
                format!("{shown:.mantissa$e}")
            } else {
                format!("{shown:.decimals$}")
            };
            (v, typographic_minus(label))
        })
        .collect();
    // Labels that still read alike (a range at the edge of f64 resolution) are dropped.
    ticks.dedup_by(|b, a| a.1 == b.1);
    ticks
}

/// Powers of ten inside `[lo, hi]` (and 2× and 5× of them when there are few decades).
fn log_ticks(lo: f64, hi: f64, max: usize) -> Vec<(f64, String)> {
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().floor() as i32);
    let decades: Vec<i32> = (e0..=e1).collect();
    let mut ticks: Vec<f64> = Vec::new();
    for &e in &decades {
        let p = 10f64.powi(e);
        let mults: &[f64] = if decades.len() * 3 <= max {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0]
        };
        for &m in mults {
            let v = m * p;
            if (lo..=hi).contains(&v) {
                ticks.push(v);
            }
        }
    }
    // Too many decades for `max`: every k-th.
    let k = ticks.len().div_ceil(max.max(1)).max(1);
    ticks
        .into_iter()
        .step_by(k)
        .map(|v| {
            let label = if (1e-3..1e5).contains(&v) {
                let s = format!("{v:.3}");
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                format!("{v:e}")
            };
            (v, typographic_minus(label))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(s: Scale, max: usize) -> Vec<String> {
        s.ticks(max).into_iter().map(|(_, l)| l).collect()
    }

    #[test]
    fn linear_ticks_are_round_and_distinct() {
        let s = Scale::of([3.6, 10.4]).unwrap();
        assert!(!s.log);
        assert_eq!(labels(s, 6), ["4", "6", "8", "10"]);
        // The far sphere's depth: four labels once read 10000, 10000, 9999, 9999.
        let s = Scale::of([9999.2, 10000.9]).unwrap();
        let l = labels(s, 6);
        assert_eq!(l, ["9999.5", "10000.0", "10000.5"]);
        for (v, _) in s.ticks(6) {
            assert!((s.lo..=s.hi).contains(&v));
        }
    }

    #[test]
    fn ticks_of_large_and_small_values_read_apart() {
        // The eye 1e6 away from a sphere's surface 1000 away: every label was "1.00e3".
        for (lo, hi) in [
            (1000.0001, 1000.0009),
            (1.0001e-6, 1.0009e-6),
            (2.5e7, 2.5003e7),
        ] {
            let l = labels(Scale::of([lo, hi]).unwrap(), 6);
            assert!(l.len() >= 2, "{lo}..{hi}: {l:?}");
            let mut d = l.clone();
            d.dedup();
            assert_eq!(d, l, "{lo}..{hi}: labels repeat");
        }
        assert_eq!(
            labels(Scale::of([2.5e7, 2.5003e7]).unwrap(), 6),
            ["2.5000e7", "2.5001e7", "2.5002e7", "2.5003e7"]
        );
    }

    #[test]
    fn a_range_over_two_decades_is_logarithmic() {
        let s = Scale::of([1.02, 447.0, f64::INFINITY]).unwrap();
        assert!(s.log);
        assert_eq!(labels(s, 10), ["2", "5", "10", "20", "50", "100", "200"]);
        assert!((s.frac(s.lo)).abs() < 1e-12 && (s.frac(s.hi) - 1.0).abs() < 1e-12);
        // Geometric middle in the middle.
        assert!((s.frac((s.lo * s.hi).sqrt()) - 0.5).abs() < 1e-12);
        // Many decades: thinned to at most max.
        let s = Scale::of([1e-6, 1e6]).unwrap();
        assert!(s.ticks(5).len() <= 5 && s.ticks(5).len() >= 3);
    }

    #[test]
    fn one_value_and_no_values() {
        assert!(Scale::of([f64::INFINITY]).is_none());
        let s = Scale::of([2.5]).unwrap();
        assert_eq!(s.frac(2.5), 0.0);
        assert_eq!(labels(s, 5), ["2.500"]);
    }
}
