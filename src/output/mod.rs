//! Writing what the stages computed: PNG (via `image`), EXR float32 (via `exr`), JSON
//! (via `serde_json`), every file atomically, all flat in the output directory and named
//! `<stage>.<what>.<ext>`.
//!
//! Stages never touch the file system: they return [`Artifact`]s and the run hands them
//! to [`write_all`].

mod atomic;
pub mod colormap;
mod exr;
pub mod temporaries;

use std::io::Write;
use std::path::{Path, PathBuf};

pub use self::exr::{ChannelOf, ExrImage, ExrOf, ExrRows};
pub use atomic::write_atomic;

use crate::error::{Error, Result};

/// `n` and the noun that agrees with it: `count(1, "object", "objects")` is
/// `"1 object"`, `count(0, …)` is `"0 objects"` — for summary lines and figure notes.
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// One output file of a stage, not yet written.
#[derive(Clone, Debug)]
pub struct Artifact {
    /// The file name, `<stage>.<what>.<ext>`.
    pub name: String,
    /// What goes in it.
    pub data: ArtifactData,
}

/// The content of an [`Artifact`].
#[derive(Clone, Debug)]
pub enum ArtifactData {
    /// An 8-bit sRGB image, written as PNG.
    Png(image::RgbImage),
    /// A float32 multi-channel image, written as OpenEXR.
    Exr(ExrImage),
    /// A float32 multi-channel image computed from per-pixel results as it is written.
    ExrOf(ExrOf),
    /// A JSON object, written pretty-printed. The run adds a `"tracer"` key with the
    /// [`Metadata`] before writing.
    Json(serde_json::Value),
    /// Text written as it is, UTF-8 (Markdown, SVG).
    Text(String),
    /// A diagram: written as `<name>.png`, `<name>.svg` or both, as `--figures` says
    /// ([`set_figure_formats`]).
    Figure(crate::draw::Figure),
    /// A file already encoded ([`png_bytes`], [`ppm_p6`]), written as it is: so that a
    /// run need not hold an image's pixels until its files are written.
    Encoded(Vec<u8>),
}

/// `img` encoded as the PNG files of [`ArtifactData::Png`] are.
pub fn png_bytes(img: &image::RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    encode_png(img, &mut out).expect("a PNG encodes into memory");
    out
}

/// Write `img` as PNG into `w`.
fn encode_png(img: &image::RgbImage, w: impl std::io::Write) -> std::io::Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    // Paeth on every row rather than the default adaptive choice: measured on the
    // 1920×1080 render, 2.1 ms instead of 5.1 ms for a file 1.6 % larger (48.3 kB
    // against 47.5 kB); on the diagrams 35 % faster for 1–3 % more bytes.
    PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Paeth)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(std::io::Error::other)
}

/// `img` as a binary PPM: `P6`, width, height, 255, then the RGB bytes top row first.
pub fn ppm_p6(img: &image::RgbImage) -> Vec<u8> {
    let mut out = format!("P6\n{} {}\n255\n", img.width(), img.height()).into_bytes();
    out.extend_from_slice(img.as_raw());
    out
}

/// Which files a diagram becomes: bit 1 PNG, bit 2 SVG.
static FIGURE_FORMATS: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(1);

/// `--figures`: write diagrams as PNG, as SVG, or both (at least one). Also tells the
/// canvases to record SVG, which costs nothing when it is not wanted.
pub fn set_figure_formats(png: bool, svg: bool) {
    let bits = u8::from(png || !svg) | (u8::from(svg) << 1);
    FIGURE_FORMATS.store(bits, std::sync::atomic::Ordering::Relaxed);
    crate::draw::canvas::set_svg_figures(svg);
}

/// The formats diagrams are written in: (PNG, SVG).
fn figure_formats() -> (bool, bool) {
    let bits = FIGURE_FORMATS.load(std::sync::atomic::Ordering::Relaxed);
    (bits & 1 != 0, bits & 2 != 0)
}

impl Artifact {
    /// A PNG artifact.
    pub fn png(name: &str, image: image::RgbImage) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::Png(image),
        }
    }
    /// An EXR artifact.
    pub fn exr(name: &str, image: ExrImage) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::Exr(image),
        }
    }
    /// An EXR artifact computed as it is written ([`ExrOf`]).
    pub fn exr_of(name: &str, image: ExrOf) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::ExrOf(image),
        }
    }
    /// A diagram artifact, named by its PNG (`camera.frustum.png`).
    pub fn figure(name: &str, figure: crate::draw::Figure) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::Figure(figure),
        }
    }
    /// A text artifact (Markdown, SVG).
    pub fn text(name: &str, text: String) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::Text(text),
        }
    }
    /// A JSON artifact.
    pub fn json(name: &str, value: serde_json::Value) -> Artifact {
        Artifact {
            name: name.to_string(),
            data: ArtifactData::Json(value),
        }
    }
}

/// What made a file, so a figure can be reproduced: tracer version, stage, scene,
/// precision, size. Written into EXR headers (string attributes `tracer.*`) and as the
/// `"tracer"` object of every JSON file; PNGs are described by their stage's JSON.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Metadata {
    /// `CARGO_PKG_VERSION` of the tracer that wrote the file.
    pub version: String,
    /// The scene's path, or `<embedded default scene>`.
    pub scene: String,
    /// The stage that produced the file.
    pub stage: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// `[X, Y]`.
    pub size: [u32; 2],
}

impl Metadata {
    /// The fields as `tracer.<key>` / value strings.
    pub fn pairs(&self) -> Vec<(String, String)> {
        vec![
            ("tracer.version".into(), self.version.clone()),
            ("tracer.scene".into(), self.scene.clone()),
            ("tracer.stage".into(), self.stage.clone()),
            ("tracer.precision".into(), self.precision.clone()),
            (
                "tracer.size".into(),
                format!("{}x{}", self.size[0], self.size[1]),
            ),
        ]
    }
}

/// Check before any work that `--out` can be a directory: it is one, or it does not
/// exist yet and neither does any file in its way (an ancestor that is a file, a dangling
/// symbolic link). The error names the path and exits 2, and nothing has been written.
pub fn check_out_dir(out: &Path) -> Result<()> {
    let reject = |path: &Path, why: &str| {
        let which = if path == out {
            String::new()
        } else {
            format!("{} ", crate::scene::printable_path(path))
        };
        Err(Error::Input(format!(
            "error: --out {}: {which}{why}",
            crate::scene::printable_path(out)
        )))
    };
    if out.is_dir() {
        return Ok(());
    }
    // The path itself, then each ancestor, until one exists: it must be a directory.
    for path in out.ancestors().filter(|p| !p.as_os_str().is_empty()) {
        match std::fs::symlink_metadata(path) {
            Ok(_) if path.is_dir() => return Ok(()),
            Ok(m) if m.file_type().is_symlink() => {
                return reject(
                    path,
                    "is a symbolic link to nothing (or to a non-directory)",
                );
            }
            Ok(_) => return reject(path, "exists and is not a directory"),
            Err(_) => continue,
        }
    }
    Ok(())
}

/// Check before any work that no input lies where a run writes its files: in the
/// directory `out`, under one of the names a run gives its files — names starting with
/// one of `prefixes` (`render.`, `camera.`, …) or equal to one of `names`
/// (`pixels.jsonl`). Each input is named with its flag (`--scene d/render.json`). A run
/// that went ahead would replace it with its own output: exit 2, nothing written.
pub fn check_inputs_kept(
    out: &Path,
    inputs: &[(&str, &Path)],
    prefixes: &[&str],
    names: &[&str],
) -> Result<()> {
    let Ok(out) = std::fs::canonicalize(out) else {
        // No directory yet: nothing in it to replace.
        return Ok(());
    };
    for (flag, input) in inputs {
        let (Ok(file), Some(name)) = (std::fs::canonicalize(input), input.file_name()) else {
            continue;
        };
        let name = name.to_string_lossy();
        let written = prefixes.iter().any(|p| name.starts_with(p)) || names.contains(&&*name);
        if written && file.parent() == Some(out.as_path()) {
            return Err(Error::Input(format!(
                "error: {flag} {}: the run writes its files into {} and would replace this one with its own {name}: move the file, or choose another --out",
                crate::scene::printable_path(input),
                crate::scene::printable_path(&out)
            )));
        }
    }
    Ok(())
}

/// Check before any work that `path`, an output file named on the command line (`flag`
/// says which), may be written: it does not exist yet, or it is a regular file, and it
/// is none of `inputs`. An atomic write renames over its target, so a device or a link
/// there would be replaced, and an input would be lost. The error is exit 2.
pub fn check_out_file(flag: &str, path: &Path, inputs: &[&Path]) -> Result<()> {
    let reject = |why: &str| {
        Err(Error::Input(format!(
            "error: {flag} {}: {why}",
            crate::scene::printable_path(path)
        )))
    };
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if !m.file_type().is_file() {
            return reject(
                "exists and is not a regular file (a directory, a link or a device): name a new file",
            );
        }
        let same = |p: &Path| {
            matches!(
                (std::fs::canonicalize(path), std::fs::canonicalize(p)),
                (Ok(a), Ok(b)) if a == b
            )
        };
        if inputs.iter().any(|p| same(p)) {
            return reject("is one of the input files");
        }
    }
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            reject("its directory does not exist")
        }
        _ => Ok(()),
    }
}

/// Write every artifact into `dir` (created if missing), each atomically; returns the
/// paths written, in order, with the seconds each took to encode and write.
pub fn write_all(
    dir: &Path,
    artifacts: Vec<Artifact>,
    meta: &Metadata,
) -> Result<Vec<(PathBuf, f64)>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Output {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(artifacts.len());
    for artifact in artifacts {
        let path = dir.join(&artifact.name);
        let start = std::time::Instant::now();
        let paths = match artifact.data {
            ArtifactData::Figure(figure) => {
                let (png, svg) = figure_formats();
                let mut paths = Vec::new();
                if png || figure.svg.is_none() {
                    write_one(&path, ArtifactData::Png(figure.png), meta)?;
                    paths.push(path.clone());
                }
                if let (true, Some(text)) = (svg, figure.svg) {
                    let svg_path = path.with_extension("svg");
                    write_one(&svg_path, ArtifactData::Text(text), meta)?;
                    paths.push(svg_path);
                }
                paths
            }
            data => {
                write_one(&path, data, meta)?;
                vec![path]
            }
        };
        let seconds = start.elapsed().as_secs_f64();
        written.extend(paths.into_iter().map(|p| (p, seconds)));
    }
    Ok(written)
}

/// Write a float32 EXR computed block by block ([`ExrRows`]) to `path`, atomically;
/// returns the seconds it took.
pub fn write_exr_rows(path: &Path, image: &ExrRows<'_>, meta: &Metadata) -> Result<f64> {
    let start = std::time::Instant::now();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::Output {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    write_atomic(path, |w| exr::write_rows(image, meta, w))?;
    Ok(start.elapsed().as_secs_f64())
}

fn write_one(path: &Path, data: ArtifactData, meta: &Metadata) -> Result<()> {
    match data {
        ArtifactData::Png(img) => write_atomic(path, |w| encode_png(&img, w)),
        ArtifactData::Encoded(bytes) => write_atomic(path, |w| w.write_all(&bytes)),
        ArtifactData::Exr(img) => write_atomic(path, |w| exr::write(img, meta, w)),
        ArtifactData::ExrOf(img) => write_atomic(path, |w| exr::write_of(&img, meta, w)),
        ArtifactData::Text(text) => write_atomic(path, |w| w.write_all(text.as_bytes())),
        ArtifactData::Figure(figure) => write_one(path, ArtifactData::Png(figure.png), meta),
        ArtifactData::Json(mut value) => {
            if let serde_json::Value::Object(map) = &mut value {
                map.insert(
                    "tracer".into(),
                    serde_json::to_value(meta).expect("metadata serialises"),
                );
            }
            write_atomic(path, |w| {
                serde_json::to_writer_pretty(&mut *w, &value)?;
                w.write_all(b"\n")
            })
        }
    }
}
