//! `tracer compare REF TEST`: grading against the tracer. Two images (PNG, PPM, EXR)
//! by their pixels, or two traces (`--pixels` JSON Lines, `--pixel --json` objects) by
//! the lecture's quantities. Exit 0 within the tolerance, 1 beyond it, 2 on bad input.
//! `tracer grade` ([`class`]) does the same for every student of a class.
//!
//! FLIP (NVIDIA's perceptual difference) is not offered. The `nv-flip` crate compiles
//! its C++ library from source with the `cc` crate: it builds here (21 s, `g++` is
//! installed), but a machine with only Rust on it — Debian's `gcc` without `g++`, for
//! one — fails the build, and `cargo test --release` must work from a clean clone with
//! nothing installed by hand. The metrics here need nothing beyond the tracer.

pub mod assignment;
pub mod class;
pub mod image;
pub mod jsonl;
pub mod mistakes;
pub mod trace;

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::scene::printable_path;

/// The largest trace file read, bytes: a 640 × 480 dump of the default scene is 705 MB.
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

/// A tolerance as written on the command line (`1.5/255`, `1e-4`) and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerance {
    /// The value.
    pub value: f64,
    /// As written.
    pub text: String,
}

impl Tolerance {
    /// `A` or `A/B`, a finite number ≥ 0.
    pub fn parse(s: &str) -> std::result::Result<Tolerance, String> {
        let s = s.trim();
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{}` is not a number", crate::scene::printable(t, 30)))
        };
        let value = match s.split_once('/') {
            Some((a, b)) => num(a)? / num(b)?,
            None => num(s)?,
        };
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!(
                "`{}` must be a finite number ≥ 0 (e.g. 1e-4, or 1.5/255)",
                crate::scene::printable(s, 30)
            ));
        }
        Ok(Tolerance {
            value,
            text: s.to_string(),
        })
    }

    fn default_for(value: f64, text: &str) -> Tolerance {
        Tolerance {
            value,
            text: text.to_string(),
        }
    }
}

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
    pub tolerance: Option<Tolerance>,
    /// Images: the side of the neighbourhood searched for each pixel's match (odd;
    /// the assignment's, else 1).
    pub neighbourhood: Option<u32>,
    /// Images: the share of pixels allowed over the tolerance (the assignment's, else
    /// 0).
    pub max_share: Option<f64>,
    /// Images: write the difference as a heat map here (PNG).
    pub heatmap: Option<PathBuf>,
    /// Print the result as one JSON object.
    pub json: bool,
    /// Traces: quantities every pixel must carry, beyond the assignment's.
    pub require: Vec<String>,
    /// The assignment (1–7) whose rules apply.
    pub assignment: Option<u32>,
}

/// The rules a comparison grades by, from the flags and the assignment.
#[derive(Clone, Debug)]
pub struct Rules {
    /// The assignment, if one was named.
    pub assignment: Option<&'static assignment::Assignment>,
    /// Images: the tolerance (its default depends on the format, so it is resolved
    /// per file); traces use [`Rules::trace`].
    pub tolerance: Option<Tolerance>,
    /// Images: the neighbourhood.
    pub neighbourhood: u32,
    /// Images: the share allowed over.
    pub max_share: f64,
    /// Images: the EXR channel.
    pub channel: Option<String>,
    /// Traces: tolerance and required quantities.
    pub trace: trace::TraceRules,
}

impl Rules {
    /// Check the flags and resolve them with the assignment's.
    pub fn of(config: &CompareConfig) -> Result<Rules> {
        let assignment = config.assignment.map(assignment::assignment).transpose()?;
        let neighbourhood = config
            .neighbourhood
            .or(assignment.map(|a| a.neighbourhood))
            .unwrap_or(1);
        if neighbourhood == 0 || neighbourhood.is_multiple_of(2) || neighbourhood > 15 {
            return Err(Error::Input(format!(
                "error: --neighbourhood {neighbourhood} must be odd, 1 to 15 (3 compares each pixel with the best of its 3 × 3 neighbours)"
            )));
        }
        let max_share = config
            .max_share
            .or(assignment.map(|a| a.max_share))
            .unwrap_or(0.0);
        if !(0.0..=1.0).contains(&max_share) {
            return Err(Error::Input(format!(
                "error: --max-share {max_share} must be in [0, 1]"
            )));
        }
        let mut required: Vec<String> = assignment
            .map(|a| a.require.iter().map(|s| s.to_string()).collect())
            .unwrap_or_default();
        required.extend(config.require.iter().cloned());
        if !config.require.is_empty() && config.require.iter().all(|q| q.trim().is_empty()) {
            return Err(Error::Input(
                "error: --require needs at least one quantity, e.g. --require ray.s,ray.direction_lecture"
                    .to_string(),
            ));
        }
        let required = trace::check_requirements(&required)?;
        let tolerance = config.tolerance.clone();
        Ok(Rules {
            assignment,
            trace: trace::TraceRules {
                tolerance: tolerance
                    .as_ref()
                    .map_or(DEFAULT_TRACE_TOLERANCE, |t| t.value),
                tolerance_text: tolerance
                    .as_ref()
                    .map_or_else(|| "1e-4".to_string(), |t| t.text.clone()),
                required,
            },
            tolerance,
            neighbourhood,
            max_share,
            channel: config.channel.clone(),
        })
    }
}

/// The outcome: whether the submission is within the tolerance, its score, and what to
/// print.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Within the tolerance.
    pub pass: bool,
    /// Pixels right.
    pub right: u64,
    /// Pixels graded (the reference's).
    pub total: u64,
    /// The first reason it fails, one line (empty on a pass).
    pub reason: String,
    /// The report as text, for stdout.
    pub text: String,
    /// The report as JSON.
    pub json: Value,
}

impl Outcome {
    /// The report as `--json` or text asks.
    pub fn report(&self, json: bool) -> String {
        if json {
            self.json.to_string()
        } else {
            self.text.clone()
        }
    }
}

/// What a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A PNG, PPM or EXR image.
    Image,
    /// JSON traces.
    Trace,
}

impl Kind {
    fn a(self) -> &'static str {
        match self {
            Kind::Image => "an image",
            Kind::Trace => "a trace",
        }
    }
}

/// An input opened, its first bytes read to tell what it is, ready to be read from the
/// start (a pipe can be read only once).
pub struct Input {
    /// The file's name in messages.
    pub name: String,
    /// Image or trace.
    pub kind: Kind,
    /// Its bytes from the first.
    pub reader: Box<dyn BufRead + Send>,
}

impl Input {
    /// Open `path` and tell what it holds.
    pub fn open(path: &Path) -> Result<Input> {
        let name = printable_path(path);
        let file = std::fs::File::open(path)
            .map_err(|e| Error::Input(format!("error: cannot read file to compare {name}: {e}")))?;
        if file.metadata().is_ok_and(|m| m.is_dir()) {
            return Err(Error::Input(format!(
                "error: {name} is a directory, not a file to compare"
            )));
        }
        Input::new(name, file)
    }

    /// Read the first bytes of `source` (named `name` in messages) and tell what it
    /// holds.
    pub fn new(name: String, mut source: impl Read + Send + 'static) -> Result<Input> {
        let fail = |e: std::io::Error| {
            Error::Input(format!("error: cannot read file to compare {name}: {e}"))
        };
        let mut head = Vec::with_capacity(16);
        let mut buf = [0u8; 16];
        while head.len() < 16 {
            match source.read(&mut buf[..16 - head.len()]) {
                Ok(0) => break,
                Ok(k) => head.extend_from_slice(&buf[..k]),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(fail(e)),
            }
        }
        let body = head.strip_prefix(&[0xEF, 0xBB, 0xBF][..]).unwrap_or(&head);
        if head.starts_with(&[0xFF, 0xFE]) || head.starts_with(&[0xFE, 0xFF]) {
            return Err(Error::Input(format!(
                "error: {name}: UTF-16 text (what Windows PowerShell's `>` writes): save it as UTF-8 (in PowerShell, `| Out-File -Encoding utf8`)"
            )));
        }
        let kind = if image::sniff(&head).is_some() {
            Kind::Image
        } else {
            match body.iter().find(|b| !b.is_ascii_whitespace()) {
                Some(b'{') | Some(b'[') | Some(b'#') | None => Kind::Trace,
                Some(_) => {
                    return Err(Error::Input(format!(
                        "error: {name}: neither an image (PNG, PPM P3/P6, EXR) nor a trace (JSON)"
                    )));
                }
            }
        };
        let reader =
            std::io::BufReader::with_capacity(1 << 16, std::io::Cursor::new(head).chain(source));
        Ok(Input {
            name,
            kind,
            reader: Box::new(reader),
        })
    }

    /// All of it, at most `cap` bytes.
    pub fn bytes(self, cap: u64) -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        self.reader
            .take(cap + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| Error::Input(format!("error: cannot read {}: {e}", self.name)))?;
        if bytes.len() as u64 > cap {
            return Err(Error::Input(format!(
                "error: {}: more than {cap} bytes; a file to compare may be at most {} MiB",
                self.name,
                cap >> 20
            )));
        }
        Ok(bytes)
    }
}

/// A reference, read once, that any number of submissions are graded against.
pub enum Loaded {
    /// An image, decoded, with its format.
    Image(image::Picture, image::Format),
    /// Traces, indexed by pixel.
    Trace(trace::Reference),
}

/// Read the reference `path` for grading by `rules`.
pub fn load_reference(path: &Path, rules: &Rules) -> Result<Loaded> {
    load_reference_from(Input::open(path)?, rules)
}

/// [`load_reference`] from an opened input.
pub fn load_reference_from(input: Input, rules: &Rules) -> Result<Loaded> {
    let name = input.name.clone();
    let want = rules.assignment.map(|a| a.kind);
    match input.kind {
        Kind::Image => {
            if want == Some(assignment::Submission::Trace) {
                return Err(Error::Input(format!(
                    "error: {name} is an image, and assignment {} grades traces",
                    rules.assignment.map_or(0, |a| a.number)
                )));
            }
            if !rules.trace.required.is_empty() {
                return Err(Error::Input(format!(
                    "error: {name} is an image: --require applies to traces"
                )));
            }
            let bytes = input.bytes(image::MAX_IMAGE_BYTES)?;
            let format = image::sniff(&bytes).expect("sniffed as an image");
            let picture = image::decode(Path::new(&name), &bytes, rules.channel.as_deref())?;
            Ok(Loaded::Image(picture, format))
        }
        Kind::Trace => {
            if want == Some(assignment::Submission::Image) {
                return Err(Error::Input(format!(
                    "error: {name} is a trace, and assignment {} grades an image",
                    rules.assignment.map_or(0, |a| a.number)
                )));
            }
            if rules.channel.is_some() || rules.neighbourhood != 1 {
                return Err(Error::Input(
                    "error: --channel and --neighbourhood apply to images, not to traces"
                        .to_string(),
                ));
            }
            let bytes = input.bytes(MAX_TRACE_BYTES as u64)?;
            let reference = trace::Reference::from_bytes(name, bytes)?;
            trace::check_reference_has(&reference, &rules.trace.required)?;
            Ok(Loaded::Trace(reference))
        }
    }
}

/// Grade the submission `test` against a loaded reference. `heatmap`: write the
/// images' difference there.
pub fn grade(
    loaded: &Loaded,
    reference_path: &Path,
    test: &Path,
    rules: &Rules,
    heatmap: Option<&Path>,
) -> Result<Outcome> {
    grade_input(
        loaded,
        &printable_path(reference_path),
        Input::open(test)?,
        rules,
        heatmap,
    )
}

/// [`grade`] of an opened submission; `reference_name` names the reference in the
/// report.
pub fn grade_input(
    loaded: &Loaded,
    reference_name: &str,
    input: Input,
    rules: &Rules,
    heatmap: Option<&Path>,
) -> Result<Outcome> {
    let reference_name = reference_name.to_string();
    let test_name = input.name.clone();
    match (loaded, input.kind) {
        (Loaded::Image(picture, format), Kind::Image) => {
            // A submission of the reference's size needs at most a few bytes a sample
            // (P3's "255 " is 4, an EXR's ten float channels 14 a sample); 32 and a MiB
            // more bound what a hostile file can make the grader hold.
            let samples = u64::from(picture.width) * u64::from(picture.height) * 3;
            let cap = (32 * samples + (1 << 20)).min(image::MAX_IMAGE_BYTES);
            let bytes = input.bytes(cap)?;
            let submitted = image::decode(Path::new(&test_name), &bytes, rules.channel.as_deref())?;
            let tolerance = rules.tolerance.clone().unwrap_or_else(|| {
                if *format == image::Format::Exr {
                    Tolerance::default_for(DEFAULT_EXR_TOLERANCE, "1e-4")
                } else {
                    Tolerance::default_for(DEFAULT_IMAGE_TOLERANCE, "1.5/255")
                }
            });
            image::grade(
                picture,
                &submitted,
                &image::ImageRules {
                    tolerance,
                    neighbourhood: rules.neighbourhood,
                    max_share: rules.max_share,
                },
                (&reference_name, &test_name),
                heatmap,
            )
        }
        (Loaded::Trace(reference), Kind::Trace) => {
            if heatmap.is_some() {
                return Err(Error::Input(
                    "error: --heatmap applies to images, not to traces".to_string(),
                ));
            }
            let name = input.name.clone();
            let diff = trace::grade(reference, &name, input.reader, &rules.trace)?;
            let pass = diff.pass();
            let text = diff.text(&name, &reference_name);
            let mut v = serde_json::to_value(&diff).expect("values serialise");
            v["kind"] = "trace".into();
            v["reference"] = reference_name.clone().into();
            v["test"] = name.clone().into();
            v["pass"] = pass.into();
            v["score"] = json!({"right": diff.right, "total": diff.reference_pixels});
            Ok(Outcome {
                pass,
                right: diff.right as u64,
                total: diff.reference_pixels as u64,
                reason: if pass {
                    String::new()
                } else {
                    diff.first_reason()
                },
                text,
                json: v,
            })
        }
        (loaded, kind) => {
            let k = match loaded {
                Loaded::Image(..) => Kind::Image,
                Loaded::Trace(_) => Kind::Trace,
            };
            Err(Error::Input(format!(
                "error: {reference_name} is {} and {test_name} {}: compare two images or two traces",
                k.a(),
                kind.a()
            )))
        }
    }
}

/// Run a comparison.
pub fn run(config: &CompareConfig) -> Result<Outcome> {
    let rules = Rules::of(config)?;
    if let Some(h) = &config.heatmap {
        crate::output::check_out_file("--heatmap", h, &[&config.reference, &config.test])?;
    }
    let loaded = load_reference(&config.reference, &rules)?;
    grade(
        &loaded,
        &config.reference,
        &config.test,
        &rules,
        config.heatmap.as_deref(),
    )
}

/// An error as `--json` prints it: one object, with the message and the exit status.
pub fn error_json(e: &Error) -> String {
    json!({"pass": false, "error": e.to_string(), "exit": e.exit_code()}).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_are_kept_as_written() {
        let t = Tolerance::parse("1.5/255").unwrap();
        assert_eq!(t.text, "1.5/255");
        assert!((t.value - 1.5 / 255.0).abs() < 1e-15);
        assert_eq!(Tolerance::parse("1e-4").unwrap().value, 1e-4);
        assert!(Tolerance::parse("-1").is_err());
        assert!(Tolerance::parse("1/0").is_err());
        assert!(Tolerance::parse("x").is_err());
    }
}
