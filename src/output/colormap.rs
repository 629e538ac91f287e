//! Colour encodings shared by every image: linear → sRGB, and the false-colour map.

/// The sRGB transfer function (IEC 61966-2-1): linear `[0, 1]` → encoded `[0, 1]`.
pub fn srgb_encode(x: f64) -> f64 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Its inverse: encoded `[0, 1]` → linear.
pub fn srgb_decode(s: f64) -> f64 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// `thresholds()[k]` is the smallest linear value that encodes to at least level
/// `k + 1`: the linear value of the encoded midpoint `(k + ½)/255`, stepped by ulps to the
/// exact edge where `round(255·encode(x))` changes.
fn thresholds() -> &'static [f64; 255] {
    static TABLE: std::sync::OnceLock<[f64; 255]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let target = (k + 1) as f64;
            let mut x = srgb_decode((k as f64 + 0.5) / 255.0);
            while x > 0.0 && (srgb_encode(x) * 255.0).round() >= target {
                x = f64::from_bits(x.to_bits() - 1);
            }
            while (srgb_encode(x) * 255.0).round() < target {
                x = f64::from_bits(x.to_bits() + 1);
            }
            x
        })
    })
}

/// Buckets of the coarse index: the sRGB curve is steepest at 0, where one level spans
/// `1/(12.92·255) ≈ 1/3295` of the input, so with 4096 buckets a bucket spans at most
/// 0.8 levels and the scan below takes at most two steps.
const BUCKETS: usize = 4096;

/// `start()[b]`: the level of the lower edge `b/BUCKETS` of bucket `b`.
fn start() -> &'static [u8; BUCKETS] {
    static TABLE: std::sync::OnceLock<[u8; BUCKETS]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let t = thresholds();
        std::array::from_fn(|b| t.partition_point(|&edge| edge <= b as f64 / BUCKETS as f64) as u8)
    })
}

/// How `render.png` turns linear colour into 8 bits (`--png-encoding`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum PngEncoding {
    /// The sRGB transfer function (IEC 61966-2-1), what a PNG without a colour profile
    /// is taken to be: linear 0.85 is written 237, and the image looks as it should.
    #[default]
    Srgb,
    /// `round(255·x)`, no transfer function: linear 0.85 is written 217, what a
    /// student's `colour × 255` writes (the image looks too dark).
    Linear,
}

impl PngEncoding {
    /// One linear value in 8 bits: clamped to `[0, 1]`, NaN as 0.
    pub fn encode8(self, x: f64) -> u8 {
        match self {
            PngEncoding::Srgb => linear_to_srgb8(x),
            PngEncoding::Linear => {
                let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
                (x * 255.0).round() as u8
            }
        }
    }

    /// `srgb` or `linear`.
    pub fn name(self) -> &'static str {
        match self {
            PngEncoding::Srgb => "srgb",
            PngEncoding::Linear => "linear",
        }
    }
}

/// Encode a linear-light value in `[0, 1]` with the sRGB transfer function
/// (IEC 61966-2-1) and quantise to 8 bits, rounding to nearest. Values outside `[0, 1]`
/// are clamped; NaN becomes 0. Evaluated with the table of the 255 level edges (a coarse
/// index, then at most two comparisons) instead of a `powf`, with the same result as
/// `round(255·encode(x))` (unit test).
pub fn linear_to_srgb8(x: f64) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let edges = thresholds();
    let mut level = start()[((x * BUCKETS as f64) as usize).min(BUCKETS - 1)] as usize;
    while level < edges.len() && edges[level] <= x {
        level += 1;
    }
    level as u8
}

/// Matplotlib's *viridis* (perceptually uniform, colour-blind safe), sampled at nine
/// evenly spaced points and interpolated linearly in sRGB.
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The viridis colour of `t ∈ [0, 1]` (clamped; NaN maps to 0).
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints_and_midpoint() {
        assert_eq!(linear_to_srgb8(0.0), 0);
        assert_eq!(linear_to_srgb8(1.0), 255);
        // Linear 0.5 is sRGB 0.7354 → 188.
        assert_eq!(linear_to_srgb8(0.5), 188);
        assert_eq!(linear_to_srgb8(f64::NAN), 0);
        assert_eq!(linear_to_srgb8(7.0), 255);
    }

    #[test]
    fn the_table_agrees_with_the_formula() {
        let direct = |x: f64| (srgb_encode(x) * 255.0).round() as u8;
        for k in 0..=100_000 {
            let x = f64::from(k) / 100_000.0;
            assert_eq!(linear_to_srgb8(x), direct(x), "x = {x}");
        }
        for &t in thresholds() {
            assert_eq!(linear_to_srgb8(t), direct(t));
            let below = f64::from_bits(t.to_bits() - 1);
            assert_eq!(linear_to_srgb8(below), direct(below));
        }
    }

    #[test]
    fn viridis_runs_dark_to_bright() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        let lum = |c: [u8; 3]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        assert!(lum(viridis(0.25)) < lum(viridis(0.75)));
    }
}
