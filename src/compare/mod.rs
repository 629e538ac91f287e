//! `tracer compare REF TEST`: grading against the tracer. Two images (PNG, PPM, EXR)
//! by their pixels, or two traces (`--pixels` JSON Lines, `--pixel --json` objects) by
//! the lecture's quantities. Exit 0 within the tolerance, 1 beyond it, 2 on bad input.
//!
//! FLIP (NVIDIA's perceptual difference) is not offered. The `nv-flip` crate compiles
//! its C++ library from source with the `cc` crate: it builds here (21 s, `g++` is
//! installed), but a machine with only Rust on it — Debian's `gcc` without `g++`, for
//! one — fails the build, and `cargo test --release` must work from a clean clone with
//! nothing installed by hand. The metrics here need nothing beyond the tracer.

pub mod image;
pub mod trace;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::scene::printable_path;

/// The largest trace file read, bytes: a 640 × 480 dump of the default scene is 698 MB.
pub const MAX_TRACE_BYTES: usize = 1 << 30;

/// One 8-bit level and a half: two encoders rounding the same value one level apart
/// agree, two levels do not.
pub const DEFAULT_IMAGE_TOLERANCE: f64 = 1.5 / 255.0;

/// For EXR channels (linear values, world units): far above `f32` rounding at the
/// tracer's scales (an ulp of 10 is 1e-6), far below any visible difference.
pub const DEFAULT_EXR_TOLERANCE: f64 = 1e-4;

/// For traces, relative (absolute under magnitude 1): `f32` against `f64` values of
/// the same formula differ by about 1e-7 relative, a formula that is wrong by far more.
pub const DEFAULT_TRACE_TOLERANCE: f64 = 1e-4;

/// The settings of a comparison.
#[derive(Clone, Debug, Default)]
pub struct CompareConfig {
    /// The reference (the tracer's output).
    pub reference: PathBuf,
    /// The submission.
    pub test: PathBuf,
    /// The EXR channel to compare (all of R G B without it).
    pub channel: Option<String>,
    /// The tolerance; each kind of input has its default.
    pub tolerance: Option<f64>,
    /// Images: the side of the neighbourhood searched for each pixel's match (odd).
    pub neighbourhood: u32,
    /// Images: the share of pixels allowed over the tolerance.
    pub max_share: f64,
    /// Images: write the difference as a heat map here (PNG).
    pub heatmap: Option<PathBuf>,
    /// Print the result as one JSON object.
    pub json: bool,
}

/// The outcome: whether the submission is within the tolerance, and what to print.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Within the tolerance.
    pub pass: bool,
    /// The report (text or JSON) for stdout.
    pub report: String,
}

/// A file read whole, once (a pipe can be read only once), within the larger of the
/// image and trace caps.
fn read_input(path: &Path) -> Result<Vec<u8>> {
    crate::scene::read_capped_as(path, MAX_TRACE_BYTES, "file to compare")
}

/// Whether a file is an image or a trace, by its first bytes.
fn kind(path: &Path, bytes: &[u8]) -> Result<&'static str> {
    let head = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF][..]).unwrap_or(bytes);
    if image::sniff(head).is_some() {
        return Ok("image");
    }
    let text = head
        .iter()
        .skip_while(|b| b.is_ascii_whitespace())
        .copied()
        .next();
    match text {
        Some(b'{') | Some(b'[') => Ok("trace"),
        _ => Err(Error::Input(format!(
            "error: {}: neither an image (PNG, PPM P3/P6, EXR) nor a trace (JSON)",
            printable_path(path)
        ))),
    }
}

/// Run a comparison.
pub fn run(config: &CompareConfig) -> Result<Outcome> {
    if config.neighbourhood == 0
        || config.neighbourhood.is_multiple_of(2)
        || config.neighbourhood > 15
    {
        return Err(Error::Input(format!(
            "error: --neighbourhood {} must be odd, 1 to 15 (3 compares each pixel with the best of its 3 × 3 neighbours)",
            config.neighbourhood
        )));
    }
    if let Some(t) = config.tolerance
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(Error::Input(format!(
            "error: --tolerance {t} must be a finite number ≥ 0"
        )));
    }
    if !(0.0..=1.0).contains(&config.max_share) {
        return Err(Error::Input(format!(
            "error: --max-share {} must be in [0, 1]",
            config.max_share
        )));
    }
    let (rb, tb) = (read_input(&config.reference)?, read_input(&config.test)?);
    let (kr, kt) = (kind(&config.reference, &rb)?, kind(&config.test, &tb)?);
    if kr != kt {
        return Err(Error::Input(format!(
            "error: {} is {} and {} {}: compare two images or two traces",
            printable_path(&config.reference),
            if kr == "image" { "an image" } else { "a trace" },
            printable_path(&config.test),
            if kt == "image" { "an image" } else { "a trace" },
        )));
    }
    if kr == "image" {
        if let Some(h) = &config.heatmap {
            crate::output::check_out_file("--heatmap", h, &[&config.reference, &config.test])?;
        }
        compare_images(config, &rb, &tb)
    } else {
        if config.channel.is_some() || config.heatmap.is_some() || config.neighbourhood != 1 {
            return Err(Error::Input(
                "error: --channel, --heatmap and --neighbourhood apply to images, not to traces"
                    .to_string(),
            ));
        }
        compare_traces(config, rb, tb)
    }
}

fn compare_images(config: &CompareConfig, rb: &[u8], tb: &[u8]) -> Result<Outcome> {
    if rb.len() as u64 > image::MAX_IMAGE_BYTES || tb.len() as u64 > image::MAX_IMAGE_BYTES {
        return Err(Error::Input(format!(
            "error: an image to compare is over {} bytes",
            image::MAX_IMAGE_BYTES
        )));
    }
    let reference = image::decode(&config.reference, rb, config.channel.as_deref())?;
    let test = image::decode(&config.test, tb, config.channel.as_deref())?;
    let exr = image::sniff(rb) == Some(image::Format::Exr);
    let tolerance = config.tolerance.unwrap_or(if exr {
        DEFAULT_EXR_TOLERANCE
    } else {
        DEFAULT_IMAGE_TOLERANCE
    });
    let diff = image::compare(&reference, &test, tolerance, config.neighbourhood)?;
    let pass = diff.share_over <= config.max_share;
    if let Some(path) = &config.heatmap {
        let title = format!(
            "compare: {} against {}",
            printable_path(&config.test),
            printable_path(&config.reference)
        );
        let figure = image::heatmap(&diff, &title);
        let mut png = Vec::new();
        {
            use ::image::ImageEncoder;
            ::image::codecs::png::PngEncoder::new(&mut png)
                .write_image(
                    figure.png.as_raw(),
                    figure.png.width(),
                    figure.png.height(),
                    ::image::ExtendedColorType::Rgb8,
                )
                .map_err(|e| Error::Input(format!("error: cannot encode the heat map: {e}")))?;
        }
        // Not being able to write it is a bad argument (exit 2), not a difference (1).
        crate::output::write_atomic(path, |w| std::io::Write::write_all(w, &png))
            .map_err(|e| Error::Input(e.to_string()))?;
    }
    let report = if config.json {
        let mut v = serde_json::to_value(&diff).expect("numbers serialise");
        v["kind"] = "image".into();
        v["reference"] = printable_path(&config.reference).into();
        v["test"] = printable_path(&config.test).into();
        v["max_share"] = config.max_share.into();
        v["pass"] = pass.into();
        // Infinite maxima as strings, as every JSON of the tracer writes them.
        if !diff.max.is_finite() {
            v["max"] = "inf".into();
        }
        v.to_string()
    } else {
        let [w, h] = diff.size;
        let n = u64::from(w) * u64::from(h);
        let mut lines = vec![
            format!(
                "compare: {} against {} — {w} × {h}, {}{}",
                printable_path(&config.test),
                printable_path(&config.reference),
                diff.channels.join(" "),
                if diff.neighbourhood > 1 {
                    format!(
                        ", each pixel against the best of its {k} × {k} neighbours",
                        k = diff.neighbourhood
                    )
                } else {
                    String::new()
                }
            ),
            format!(
                "  mean |Δ| {:.6}   RMSE {:.6}   max {}",
                diff.mean_abs,
                diff.rmse,
                if diff.max.is_finite() {
                    format!("{:.6}", diff.max)
                } else {
                    "inf".to_string()
                }
            ),
            format!(
                "  {} of {n} pixels ({:.4} %) over the tolerance {}",
                diff.over,
                100.0 * diff.share_over,
                tolerance
            ),
        ];
        if diff.finite_mismatch > 0 {
            lines.push(format!(
                "  {} pixels finite in one image and not in the other (a hit against a miss)",
                diff.finite_mismatch
            ));
        }
        lines.push(if pass {
            "  within the tolerance".to_string()
        } else {
            format!(
                "  BEYOND the tolerance: {:.4} % of the pixels, {:.4} % allowed (--max-share)",
                100.0 * diff.share_over,
                100.0 * config.max_share
            )
        });
        lines.join("\n")
    };
    Ok(Outcome { pass, report })
}

fn compare_traces(config: &CompareConfig, rb: Vec<u8>, tb: Vec<u8>) -> Result<Outcome> {
    let reference = trace::Traces::parse(printable_path(&config.reference), rb)?;
    let test = trace::Traces::parse(printable_path(&config.test), tb)?;
    let tolerance = config.tolerance.unwrap_or(DEFAULT_TRACE_TOLERANCE);
    let diff = trace::compare(&reference, &test, tolerance)?;
    let pass = diff.pass();
    let report = if config.json {
        let mut v = serde_json::to_value(&diff).expect("values serialise");
        v["kind"] = "trace".into();
        v["reference"] = printable_path(&config.reference).into();
        v["test"] = printable_path(&config.test).into();
        v["pass"] = pass.into();
        v.to_string()
    } else {
        let mut lines = vec![format!(
            "compare: {} against {} — {} of {} pixels agree ({} quantities compared, relative tolerance {tolerance})",
            printable_path(&config.test),
            printable_path(&config.reference),
            diff.agree,
            diff.pixels,
            diff.compared
        )];
        for d in &diff.differences {
            lines.push(format!(
                "pixel ({},{}): {} differs: expected {}, got {} — check {}",
                d.pixel[0],
                d.pixel[1],
                d.quantity,
                trace::show(&d.expected),
                trace::show(&d.got),
                d.check
            ));
        }
        let some = |pixels: &[[u64; 2]]| {
            let shown: Vec<String> = pixels
                .iter()
                .take(5)
                .map(|p| format!("({},{})", p[0], p[1]))
                .collect();
            let more = if pixels.len() > 5 { ", …" } else { "" };
            format!("{}{more}", shown.join(", "))
        };
        if !diff.missing_pixels.is_empty() {
            lines.push(format!(
                "{} reference pixels are not in the submission: {}",
                diff.missing_pixels.len(),
                some(&diff.missing_pixels)
            ));
        }
        if !diff.empty_pixels.is_empty() {
            lines.push(format!(
                "{} submitted pixels carry none of the quantities: {}",
                diff.empty_pixels.len(),
                some(&diff.empty_pixels)
            ));
        }
        for p in &diff.unmatched {
            lines.push(format!(
                "pixel ({},{}): not in the reference (make it with --pixels FILE listing this pixel)",
                p[0], p[1]
            ));
        }
        if !diff.missing.is_empty() {
            lines.push(format!(
                "not graded (the submission never gives them): {}",
                diff.missing.join(", ")
            ));
        }
        if diff.compared == 0 {
            lines.push(
                "nothing to grade: no quantity of the reference is in the submission".to_string(),
            );
        }
        lines.join("\n")
    };
    Ok(Outcome { pass, report })
}
