//! Image comparison: PNG, PPM (P3 and P6, what RTIOW and the course's lab write) and
//! EXR (one channel, or R G B), pixel by pixel, with a neighbourhood that forgives
//! aliasing and a heat map of the difference.

use std::path::Path;

use crate::draw::{self, scale::Scale};
use crate::error::{Error, Result};
use crate::output::colormap;
use crate::scene::{MAX_PIXELS, MAX_SIDE, printable_path};

/// The largest image file read, bytes (a 16384 × 2048 float EXR of ten channels is
/// 1.3 GB uncompressed; files are compressed, and 1 GiB covers every image the tracer
/// writes at its largest size).
pub const MAX_IMAGE_BYTES: u64 = 1 << 30;

/// An image as numbers: `channels` values a pixel, row 0 the top, in `[0, 1]` for 8- and
/// 16-bit formats and as stored for EXR.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The channels' names (`R G B`, or the EXR channel asked for).
    pub channels: Vec<String>,
    /// `width × height × channels` values, pixel by pixel (`f32`: an EXR's own
    /// precision, and more than 16 bits need; half the memory of `f64`).
    pub values: Vec<f32>,
    /// The largest sample of an integer format (255 for 8 bits, a PPM's maxval), so
    /// that values can be shown as the file holds them; `None` for EXR floats.
    pub levels: Option<u32>,
}

/// What a file holds, from its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG.
    Png,
    /// Netpbm P3 (ASCII) or P6 (binary).
    Ppm,
    /// OpenEXR.
    Exr,
}

/// The format of a file by its magic bytes, `None` when it is not an image.
pub fn sniff(head: &[u8]) -> Option<Format> {
    if head.starts_with(b"\x89PNG") {
        Some(Format::Png)
    } else if head.starts_with(b"P3") || head.starts_with(b"P6") {
        Some(Format::Ppm)
    } else if head.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Format::Exr)
    } else {
        None
    }
}

fn bad(path: &Path, why: impl std::fmt::Display) -> Error {
    Error::Input(format!("error: {}: {why}", printable_path(path)))
}

/// Check a size against the tracer's own limits before any pixel is allocated.
fn check_size(path: &Path, width: u64, height: u64) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(bad(path, format!("the image is {width} × {height}")));
    }
    if width > u64::from(MAX_SIDE) || height > u64::from(MAX_SIDE) || width * height > MAX_PIXELS {
        return Err(bad(
            path,
            format!(
                "the image is {width} × {height}, over the limits of {MAX_SIDE} pixels a side and {MAX_PIXELS} in all"
            ),
        ));
    }
    Ok(())
}

/// Decode an image file's bytes (`path` names it in messages); `channel` picks one EXR
/// channel (all of R, G, B without it).
pub fn decode(path: &Path, bytes: &[u8], channel: Option<&str>) -> Result<Picture> {
    match sniff(bytes) {
        Some(Format::Png) => {
            if channel.is_some() {
                return Err(bad(path, "--channel applies to EXR files; this is a PNG"));
            }
            read_png(path, bytes)
        }
        Some(Format::Ppm) => {
            if channel.is_some() {
                return Err(bad(path, "--channel applies to EXR files; this is a PPM"));
            }
            read_ppm(path, bytes)
        }
        Some(Format::Exr) => read_exr(path, bytes, channel),
        None => Err(bad(path, "not a PNG, PPM (P3/P6) or EXR image")),
    }
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<Picture> {
    let reader =
        image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| bad(path, format!("not a readable PNG: {e}")))?;
    check_size(path, u64::from(w), u64::from(h))?;
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| bad(path, format!("not a readable PNG: {e}")))?;
    // 16-bit PNGs keep their precision; every PNG compares as R G B.
    let sixteen = matches!(
        img.color(),
        image::ColorType::L16
            | image::ColorType::La16
            | image::ColorType::Rgb16
            | image::ColorType::Rgba16
    );
    let rgb = img.to_rgb16();
    Ok(Picture {
        width: w,
        height: h,
        channels: ["R", "G", "B"].map(String::from).to_vec(),
        values: rgb
            .as_raw()
            .iter()
            .map(|&v| f32::from(v) / 65535.0)
            .collect(),
        levels: Some(if sixteen { 65535 } else { 255 }),
    })
}

/// Netpbm P3/P6: `P6 <ws> width <ws> height <ws> maxval <one ws> data`, `#` comments
/// in the header; maxval up to 65535 (two bytes a sample, big-endian, above 255). P3
/// and P6 are read as strictly as each other: exactly `width × height × 3` samples, each
/// at most maxval, and nothing after them but white space (P3) or nothing at all (P6).
fn read_ppm(path: &Path, bytes: &[u8]) -> Result<Picture> {
    let binary = bytes.starts_with(b"P6");
    let mut at = 2;
    let mut fields = [0u64; 3];
    for (field, what) in fields.iter_mut().zip(["width", "height", "maxval"]) {
        // White space and comments, at least one separator, then digits.
        let before = at;
        loop {
            match bytes.get(at) {
                Some(b) if b.is_ascii_whitespace() => at += 1,
                Some(b'#') => {
                    while bytes.get(at).is_some_and(|&b| b != b'\n') {
                        at += 1;
                    }
                }
                _ => break,
            }
        }
        let start = at;
        while bytes.get(at).is_some_and(u8::is_ascii_digit) {
            at += 1;
        }
        // A header number ends at white space (or a comment); ten digits are more than
        // any size or maxval can need.
        let ends = bytes
            .get(at)
            .is_none_or(|b| b.is_ascii_whitespace() || *b == b'#');
        if at == start || at == before || !ends {
            return Err(bad(
                path,
                format!("a bad PPM header: the {what} at byte {start} is not a whole number"),
            ));
        }
        if at - start > 10 {
            return Err(bad(
                path,
                format!(
                    "a bad PPM header: the {what} at byte {start} has {} digits, more than a PPM's {what} can have",
                    at - start
                ),
            ));
        }
        *field = std::str::from_utf8(&bytes[start..at])
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| bad(path, format!("a bad PPM header at byte {start}")))?;
    }
    let [w, h, maxval] = fields;
    check_size(path, w, h)?;
    if maxval == 0 || maxval > 65535 {
        return Err(bad(
            path,
            format!("PPM maxval {maxval} is not in 1..=65535"),
        ));
    }
    let n = (w * h * 3) as usize;
    let scale = maxval as f32;
    let mut values = Vec::with_capacity(n);
    if binary {
        // Exactly one white-space byte ends the header.
        if !bytes.get(at).is_some_and(u8::is_ascii_whitespace) {
            return Err(bad(path, "the P6 header must end in one white-space byte"));
        }
        at += 1;
        let width = if maxval > 255 { 2 } else { 1 };
        let data = bytes.get(at..at + n * width).ok_or_else(|| {
            bad(
                path,
                format!(
                    "the P6 data is {} bytes, {} expected for {w} × {h}",
                    bytes.len().saturating_sub(at),
                    n * width
                ),
            )
        })?;
        let extra = bytes.len() - at - n * width;
        if extra > 0 {
            return Err(bad(
                path,
                format!(
                    "{extra} {} after the P6 pixel data of {w} × {h} (a CRLF line end after maxval, or a second image?)",
                    if extra == 1 { "byte" } else { "bytes" }
                ),
            ));
        }
        let samples: Vec<u64> = if width == 1 {
            data.iter().map(|&v| u64::from(v)).collect()
        } else {
            data.chunks_exact(2)
                .map(|p| u64::from(u16::from_be_bytes([p[0], p[1]])))
                .collect()
        };
        if let Some(k) = samples.iter().position(|&v| v > maxval) {
            return Err(bad(
                path,
                format!(
                    "a P6 sample {} over maxval {maxval} (sample {k})",
                    samples[k]
                ),
            ));
        }
        values.extend(samples.iter().map(|&v| v as f32 / scale));
    } else {
        let text =
            std::str::from_utf8(&bytes[at..]).map_err(|_| bad(path, "the P3 data is not ASCII"))?;
        if let Some(k) = text.find('#') {
            return Err(bad(
                path,
                format!(
                    "a comment in the P3 data at byte {}: comments belong in the header, before maxval",
                    at + k
                ),
            ));
        }
        let mut extra = 0usize;
        for word in text.split_ascii_whitespace() {
            if values.len() == n {
                extra += 1;
                continue;
            }
            let v: u64 = word
                .parse()
                .ok()
                .filter(|_| word.len() <= 10)
                .ok_or_else(|| {
                    bad(
                        path,
                        format!(
                            "a bad P3 sample {:?} (sample {})",
                            crate::scene::printable(word, 20),
                            values.len()
                        ),
                    )
                })?;
            if v > maxval {
                return Err(bad(
                    path,
                    format!(
                        "a P3 sample {v} over maxval {maxval} (sample {})",
                        values.len()
                    ),
                ));
            }
            values.push(v as f32 / scale);
        }
        if values.len() < n {
            return Err(bad(
                path,
                format!(
                    "the P3 data has {} samples, {n} expected for {w} × {h}",
                    values.len()
                ),
            ));
        }
        if extra > 0 {
            return Err(bad(
                path,
                format!(
                    "{extra} more {} after the {n} samples of the P3 data of {w} × {h} (a second image, or a size that is too small?)",
                    if extra == 1 { "word" } else { "words" }
                ),
            ));
        }
    }
    Ok(Picture {
        width: w as u32,
        height: h as u32,
        channels: ["R", "G", "B"].map(String::from).to_vec(),
        values,
        levels: Some(maxval as u32),
    })
}

fn read_exr(path: &Path, bytes: &[u8], channel: Option<&str>) -> Result<Picture> {
    use exr::prelude::*;
    // The header first: the size is checked before the pixels are read.
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| bad(path, format!("not a readable EXR: {e}")))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| bad(path, "an EXR without a layer"))?;
    let size = header.layer_size;
    check_size(path, size.0 as u64, size.1 as u64)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| bad(path, format!("not a readable EXR: {e}")))?;
    let list = &image.layer_data.channel_data.list;
    let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
    let wanted: Vec<String> = match channel {
        Some(c) => vec![c.to_string()],
        None if ["R", "G", "B"].iter().all(|c| names.iter().any(|n| n == c)) => {
            ["R", "G", "B"].map(String::from).to_vec()
        }
        None => {
            return Err(bad(
                path,
                format!(
                    "an EXR without R G B: name one with --channel (it has {})",
                    names.join(", ")
                ),
            ));
        }
    };
    let mut columns = Vec::new();
    for w in &wanted {
        let Some(c) = list.iter().find(|c| c.name.to_string() == *w) else {
            return Err(bad(
                path,
                format!("no channel {w:?}; it has {}", names.join(", ")),
            ));
        };
        columns.push(c.sample_data.values_as_f32().collect::<Vec<f32>>());
    }
    let n = size.0 * size.1;
    let mut values = Vec::with_capacity(n * columns.len());
    for k in 0..n {
        values.extend(columns.iter().map(|c| c[k]));
    }
    Ok(Picture {
        width: size.0 as u32,
        height: size.1 as u32,
        channels: wanted,
        values,
        levels: None,
    })
}

/// The pixel that differs most, and its values in both images.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Worst {
    /// Column from the left and row from the top, as the file stores it.
    pub at: [u32; 2],
    /// The lecture's `(i, j)`: `j` counts rows from the bottom.
    pub pixel: [u32; 2],
    /// The reference's values, as the file holds them (0–255 for 8 bits).
    pub expected: Vec<f64>,
    /// The submission's.
    pub got: Vec<f64>,
}

/// The difference of two pictures, pixel by pixel.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ImageDiff {
    /// Width and height.
    pub size: [u32; 2],
    /// The channels compared.
    pub channels: Vec<String>,
    /// Mean absolute difference over every pixel and channel (finite differences).
    pub mean_abs: f64,
    /// Root mean square difference (finite differences).
    pub rmse: f64,
    /// The largest difference (`inf` where one is finite and the other not).
    pub max: f64,
    /// The largest difference of each channel.
    pub max_per_channel: Vec<f64>,
    /// The pixel whose difference is the largest (the first such, top row first), when
    /// any differs.
    pub worst: Option<Worst>,
    /// Pixels whose difference, the largest over their channels, is over the tolerance.
    pub over: u64,
    /// `over` as a share of the pixels.
    pub share_over: f64,
    /// Pixels where one image is finite and the other is not (a hit against a miss in
    /// a Z or t channel).
    pub finite_mismatch: u64,
    /// The tolerance.
    pub tolerance: f64,
    /// The neighbourhood side (1: pixel against pixel).
    pub neighbourhood: u32,
    /// Per pixel, the largest channel difference (row 0 the top), for the heat map.
    #[serde(skip)]
    pub per_pixel: Vec<f64>,
}

/// The difference of two samples: 0 when equal (both infinite the same way, or both
/// NaN), infinite when one is finite and the other not.
fn sample_diff(a: f32, b: f32) -> f64 {
    let (a, b) = (f64::from(a), f64::from(b));
    if a == b || (a.is_nan() && b.is_nan()) {
        0.0
    } else if a.is_finite() && b.is_finite() {
        (a - b).abs()
    } else {
        f64::INFINITY
    }
}

/// Compare `test` with `reference`: each test pixel against the nearest match in the
/// `k × k` neighbourhood of the same reference pixel (`k` odd; 1 compares pixel with
/// pixel), as graders do to forgive a one-pixel shift at an edge.
pub fn compare(reference: &Picture, test: &Picture, tolerance: f64, k: u32) -> Result<ImageDiff> {
    if (reference.width, reference.height) != (test.width, test.height) {
        return Err(Error::Input(format!(
            "error: the images differ in size: the reference is {} × {}, the test {} × {}",
            reference.width, reference.height, test.width, test.height
        )));
    }
    if reference.channels.len() != test.channels.len() {
        return Err(Error::Input(format!(
            "error: the images differ in channels: the reference has {}, the test {}",
            reference.channels.join(" "),
            test.channels.join(" ")
        )));
    }
    let (w, h, c) = (
        reference.width as i64,
        reference.height as i64,
        reference.channels.len(),
    );
    let r = i64::from(k / 2);
    fn px(p: &Picture, x: i64, y: i64, w: i64, c: usize) -> &[f32] {
        let at = ((y * w + x) as usize) * c;
        &p.values[at..at + c]
    }
    let mut per_pixel = Vec::with_capacity((w * h) as usize);
    let (mut sum, mut sum2, mut count) = (0.0, 0.0, 0u64);
    let (mut max, mut over, mut mismatch) = (0.0f64, 0u64, 0u64);
    let mut max_per_channel = vec![0.0f64; c];
    let mut worst: Option<(i64, i64, &[f32], &[f32])> = None;
    for y in 0..h {
        for x in 0..w {
            let t = px(test, x, y, w, c);
            // The best match in the window: the smallest largest-channel difference.
            let mut best: Option<(f64, &[f32])> = None;
            for yy in (y - r).max(0)..=(y + r).min(h - 1) {
                for xx in (x - r).max(0)..=(x + r).min(w - 1) {
                    let q = px(reference, xx, yy, w, c);
                    let d = t
                        .iter()
                        .zip(q)
                        .map(|(&a, &b)| sample_diff(a, b))
                        .fold(0.0, f64::max);
                    if best.is_none_or(|(b, _)| d < b) {
                        best = Some((d, q));
                    }
                }
            }
            let (d, q) = best.expect("the window holds the pixel itself");
            for (ch, (&a, &b)) in t.iter().zip(q).enumerate() {
                let s = sample_diff(a, b);
                max_per_channel[ch] = max_per_channel[ch].max(s);
                if s.is_finite() {
                    sum += s;
                    sum2 += s * s;
                    count += 1;
                }
            }
            // Finite against not (a hit against a miss); inf against −inf is a
            // difference too, but not this one.
            if t.iter().zip(q).any(|(a, b)| a.is_finite() != b.is_finite()) {
                mismatch += 1;
            }
            if d > max {
                max = d;
                worst = Some((x, y, q, t));
            }
            if d > tolerance {
                over += 1;
            }
            per_pixel.push(d);
        }
    }
    let n = (w * h) as u64;
    let mean = if count > 0 { sum / count as f64 } else { 0.0 };
    let shown = |v: &[f32], p: &Picture| -> Vec<f64> {
        v.iter()
            .map(|&x| match p.levels {
                Some(l) => (f64::from(x) * f64::from(l)).round(),
                None => f64::from(x),
            })
            .collect()
    };
    Ok(ImageDiff {
        size: [reference.width, reference.height],
        channels: reference.channels.clone(),
        mean_abs: mean,
        rmse: if count > 0 {
            (sum2 / count as f64).sqrt()
        } else {
            0.0
        },
        max,
        max_per_channel,
        worst: worst.map(|(x, y, q, t)| Worst {
            at: [x as u32, y as u32],
            pixel: [x as u32, (h - 1 - y) as u32],
            expected: shown(q, reference),
            got: shown(t, test),
        }),
        over,
        share_over: over as f64 / n as f64,
        finite_mismatch: mismatch,
        tolerance,
        neighbourhood: k,
        per_pixel,
    })
}

/// The settings of an image grading.
#[derive(Clone, Debug)]
pub struct ImageRules {
    /// The tolerance a channel, as written.
    pub tolerance: super::Tolerance,
    /// The neighbourhood side.
    pub neighbourhood: u32,
    /// The share of pixels allowed over the tolerance.
    pub max_share: f64,
}

/// The usual mistakes of an image, each a change of the submission that would make it
/// pass: the name and the line a student reads.
const IMAGE_MISTAKES: &[(&str, &str)] = &[
    (
        "upside_down",
        "the image is upside down: your row r is the reference's row Y−1−r (a PPM's first row is the top, j = Y − 1)",
    ),
    (
        "mirrored",
        "the image is mirrored left to right: your column i is the reference's column X−1−i (is u = V_up × n, with i counted from the left?)",
    ),
    (
        "rotated",
        "the image is turned 180°: both u and v point the other way (the cross product the wrong way round: u = n × V_up?)",
    ),
    (
        "srgb_not_linear",
        "your image is sRGB-encoded where the reference is linear, round(255·colour): write round(255·colour) (or grade against a reference made without --png-encoding linear)",
    ),
    (
        "linear_not_srgb",
        "your image is linear, round(255·colour), where the reference is sRGB-encoded: make the reference with --png-encoding linear",
    ),
];

/// The picture changed by one of [`IMAGE_MISTAKES`], undone: if the undone picture
/// passes, the submission made that mistake.
fn undo(mistake: &str, p: &Picture) -> Option<Picture> {
    let (w, h, c) = (p.width as usize, p.height as usize, p.channels.len());
    let moved = |f: &dyn Fn(usize, usize) -> (usize, usize)| {
        let mut values = Vec::with_capacity(p.values.len());
        for y in 0..h {
            for x in 0..w {
                let (sx, sy) = f(x, y);
                let at = (sy * w + sx) * c;
                values.extend_from_slice(&p.values[at..at + c]);
            }
        }
        Picture {
            values,
            ..p.clone()
        }
    };
    let coded = |f: fn(f32) -> f32| {
        p.levels?;
        Some(Picture {
            values: p.values.iter().map(|&v| f(v)).collect(),
            ..p.clone()
        })
    };
    match mistake {
        "upside_down" => Some(moved(&|x, y| (x, h - 1 - y))),
        "mirrored" => Some(moved(&|x, y| (w - 1 - x, y))),
        "rotated" => Some(moved(&|x, y| (w - 1 - x, h - 1 - y))),
        "srgb_not_linear" => coded(|v| colormap::srgb_decode(f64::from(v)) as f32),
        "linear_not_srgb" => coded(|v| colormap::srgb_encode(f64::from(v)) as f32),
        _ => None,
    }
}

/// Grade `test` against `reference` by `rules`: the outcome with its report, and the
/// heat map written to `heatmap` when asked. `names`: the reference's and the test's.
pub fn grade(
    reference: &Picture,
    test: &Picture,
    rules: &ImageRules,
    (reference_name, test_name): (&str, &str),
    heatmap: Option<&Path>,
) -> Result<super::Outcome> {
    let tolerance = rules.tolerance.value;
    let diff = compare(reference, test, tolerance, rules.neighbourhood)?;
    let pass = diff.share_over <= rules.max_share;
    let mistake = if pass {
        None
    } else {
        IMAGE_MISTAKES.iter().find(|(m, _)| {
            undo(m, test).is_some_and(|undone| {
                compare(reference, &undone, tolerance, rules.neighbourhood)
                    .is_ok_and(|d| d.share_over <= rules.max_share)
            })
        })
    };
    if let Some(path) = heatmap {
        let title = format!("compare: {test_name} against {reference_name}");
        // A heat map named .svg is the same drawing as SVG, its text editable.
        let svg = path
            .extension()
            .is_some_and(|x| x.eq_ignore_ascii_case("svg"));
        if svg {
            crate::draw::canvas::set_svg_figures(true);
        }
        let figure = heatmap_figure(&diff, &title, &rules.tolerance.text);
        let bytes = match (svg, figure.svg) {
            (true, Some(text)) => text.into_bytes(),
            _ => {
                let mut png = Vec::new();
                use ::image::ImageEncoder;
                ::image::codecs::png::PngEncoder::new(&mut png)
                    .write_image(
                        figure.png.as_raw(),
                        figure.png.width(),
                        figure.png.height(),
                        ::image::ExtendedColorType::Rgb8,
                    )
                    .map_err(|e| Error::Input(format!("error: cannot encode the heat map: {e}")))?;
                png
            }
        };
        // Not being able to write it is a bad argument (exit 2), not a difference (1).
        crate::output::write_atomic(path, |w| std::io::Write::write_all(w, &bytes))
            .map_err(|e| Error::Input(e.to_string()))?;
    }
    let [w, h] = diff.size;
    let n = u64::from(w) * u64::from(h);
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:.6}")
        } else {
            "inf".to_string()
        }
    };
    let values = |v: &[f64]| {
        let shown: Vec<String> = v
            .iter()
            .map(|x| {
                if x.fract() == 0.0 && x.abs() < 1e9 {
                    format!("{}", *x as i64)
                } else {
                    format!("{x}")
                }
            })
            .collect();
        format!("({})", shown.join(", "))
    };
    let worst_line = diff.worst.as_ref().map(|wp| {
        format!(
            "worst pixel (i, j) = ({}, {}) (column {}, row {} from the top): expected {}, got {}",
            wp.pixel[0],
            wp.pixel[1],
            wp.at[0],
            wp.at[1],
            values(&wp.expected),
            values(&wp.got)
        )
    });
    let share_line = format!(
        "{} of {n} pixels ({:.4} %) over the tolerance {}",
        diff.over,
        100.0 * diff.share_over,
        rules.tolerance.text
    );
    let reason = if pass {
        String::new()
    } else if let Some((_, m)) = mistake {
        m.to_string()
    } else {
        format!(
            "{share_line} ({:.4} % allowed){}",
            100.0 * rules.max_share,
            worst_line
                .as_ref()
                .map(|l| format!("; {l}"))
                .unwrap_or_default()
        )
    };
    let mut lines = vec![
        format!(
            "compare: {test_name} against {reference_name} — {w} × {h}, {}{}",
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
            "  mean |Δ| {}   RMSE {}   max {}",
            num(diff.mean_abs),
            num(diff.rmse),
            num(diff.max)
        ),
        format!(
            "  max |Δ| per channel: {}",
            diff.channels
                .iter()
                .zip(&diff.max_per_channel)
                .map(|(c, m)| format!("{c} {}", num(*m)))
                .collect::<Vec<_>>()
                .join("   ")
        ),
        format!("  {share_line}"),
    ];
    if let Some(l) = &worst_line {
        lines.push(format!("  {l}"));
    }
    // The neighbourhood forgives what it matches: say what pixel against pixel finds,
    // so that a submission whose every pixel moved shows it.
    if rules.neighbourhood > 1 {
        let strict = compare(reference, test, tolerance, 1)?;
        lines.push(format!(
            "  pixel against pixel (no neighbourhood): {} of {n} pixels ({:.4} %) over, mean |Δ| {}",
            strict.over,
            100.0 * strict.share_over,
            num(strict.mean_abs)
        ));
    }
    if diff.finite_mismatch > 0 {
        lines.push(format!(
            "  {} pixels finite in one image and not in the other (a hit against a miss)",
            diff.finite_mismatch
        ));
    }
    if let Some((_, m)) = mistake {
        lines.push(format!("  likely mistake: {m}"));
    }
    lines.push(if pass {
        "  within the tolerance".to_string()
    } else {
        format!(
            "  BEYOND the tolerance: {:.4} % of the pixels, {:.4} % allowed (--max-share)",
            100.0 * diff.share_over,
            100.0 * rules.max_share
        )
    });
    let mut v = serde_json::to_value(&diff).expect("numbers serialise");
    v["kind"] = "image".into();
    v["reference"] = reference_name.into();
    v["test"] = test_name.into();
    v["max_share"] = rules.max_share.into();
    v["tolerance_text"] = rules.tolerance.text.clone().into();
    v["pass"] = pass.into();
    v["score"] = serde_json::json!({"right": n - diff.over, "total": n});
    v["mistake"] = mistake.map_or(
        serde_json::Value::Null,
        |(k, m)| serde_json::json!({"mistake": k, "message": m}),
    );
    // Infinite maxima as strings, as every JSON of the tracer writes them.
    let inf = |x: f64| {
        if x.is_finite() {
            serde_json::json!(x)
        } else {
            serde_json::json!("inf")
        }
    };
    v["max"] = inf(diff.max);
    v["max_per_channel"] = diff.max_per_channel.iter().map(|&m| inf(m)).collect();
    if let Some(wp) = &diff.worst {
        v["worst"]["expected"] = wp.expected.iter().map(|&m| inf(m)).collect();
        v["worst"]["got"] = wp.got.iter().map(|&m| inf(m)).collect();
    }
    Ok(super::Outcome {
        pass,
        right: n - diff.over,
        total: n,
        reason,
        text: lines.join("\n"),
        json: v,
    })
}

/// The heat map of a difference: each pixel's difference through viridis, on a linear
/// scale from 0 (a log scale when the differences span decades), white where the images
/// are equal and red where one is finite and the other not, with its colour bar, the
/// numbers and the worst pixel beside it.
pub fn heatmap_figure(diff: &ImageDiff, title: &str, tolerance: &str) -> draw::Figure {
    let finite = diff
        .per_pixel
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d > 0.0);
    // A difference is a size: the linear scale starts at 0, so that the largest
    // difference is the brightest however few values there are (a scale of one value
    // would put it at the dark end).
    let scale = Scale::of(finite).map(|s| if s.log { s } else { Scale { lo: 0.0, ..s } });
    let img = image::RgbImage::from_fn(diff.size[0], diff.size[1], |x, y| {
        let d = diff.per_pixel[(y * diff.size[0] + x) as usize];
        image::Rgb(if d == 0.0 {
            [255, 255, 255]
        } else if !d.is_finite() {
            [235, 25, 25]
        } else {
            colormap::viridis(scale.map_or(1.0, |s| s.frac(d)))
        })
    });
    // The colour bar and its swatch take 300 figure units; the lines below, 18 each.
    let mut lines = vec![
        format!("mean |Δ| {}", draw::fmt_num(diff.mean_abs)),
        format!("RMSE {}", draw::fmt_num(diff.rmse)),
        format!("max {}", draw::fmt_num(diff.max)),
        format!(
            "{} {} over {tolerance}",
            diff.over,
            if diff.over == 1 { "pixel" } else { "pixels" }
        ),
    ];
    if let Some(w) = &diff.worst {
        lines.push(format!("worst: (i, j) = ({}, {})", w.pixel[0], w.pixel[1]));
    }
    lines.push("white: equal".to_string());
    let height = 320 + 18 * lines.len() as u32 + 12;
    draw::framed_image_tall(&img, title, (250, height), |c, x, y| {
        let bar_title = match scale {
            Some(s) if s.log => "|difference| (log scale)",
            _ => "|difference|",
        };
        draw::colour_bar(
            c,
            (x, y),
            bar_title,
            scale,
            "the images are equal",
            Some(([235, 25, 25], "finite against not")),
        );
        c.paragraph(x, y + 330.0, 12.0, draw::palette::INK, &lines);
    })
}
