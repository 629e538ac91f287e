//! `--pixels all|FILE`: the step-by-step trace of many pixels in one run, as JSON Lines
//! (one `--pixel --json` object a line), for autograders.
//!
//! A FILE lists pixels one a line, as `I,J` (`#` starts a comment), or as JSON objects
//! with a `"pixel": [I, J]` key — so a student's own trace file, or an earlier
//! `--pixels` output, names the pixels to make the reference for. `all` is every pixel,
//! `j = 0` (the bottom row) first, `i` fastest.
//!
//! Traces are computed a batch of rows at a time on every core and written in order,
//! so memory stays bounded however many pixels are traced.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::precision::Real;
use crate::scene::SourceText;
use crate::scene::read_capped_as;
use crate::trace::Tracer;

/// Which pixels `--pixels` traces.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PixelSet {
    /// Every pixel of the image.
    All,
    /// The pixels listed in a file.
    File(PathBuf),
}

impl PixelSet {
    /// `all`, or a file's path.
    pub fn parse(s: &str) -> PixelSet {
        if s == "all" {
            PixelSet::All
        } else {
            PixelSet::File(PathBuf::from(s))
        }
    }
}

/// At most this many object tests (pixels × (objects + 1)) in one `--pixels` run: a
/// trace line is about 450 bytes an object, so 2^26 tests write at most some 30 GB — a
/// 640 × 480 dump of a scene of up to 217 objects. Beyond it the run is refused before
/// any work, with the numbers.
pub const MAX_TRACED_TESTS: u64 = 1 << 26;

/// The largest pixel list read, bytes: as a scene file.
pub const MAX_LIST_BYTES: usize = crate::scene::MAX_SCENE_BYTES;

/// The pixels of `set` for an `x × y` image with `objects` objects, checked: every
/// pixel inside the image, the whole within [`MAX_TRACED_TESTS`]. Errors name the file,
/// line and column.
pub fn resolve(set: &PixelSet, [x, y]: [u32; 2], objects: usize) -> Result<Vec<(u32, u32)>> {
    let count = match set {
        PixelSet::All => u64::from(x) * u64::from(y),
        PixelSet::File(_) => 0,
    };
    let budget = |n: u64| {
        let tests = n.saturating_mul(objects as u64 + 1);
        if tests > MAX_TRACED_TESTS {
            Err(Error::Input(format!(
                "error: --pixels: {n} pixels × ({objects} objects + 1) is {tests} traced tests, over the limit of {MAX_TRACED_TESTS} (2^26, some 30 GB of JSON): list the pixels you need in a file, or make the image smaller with --size"
            )))
        } else {
            Ok(())
        }
    };
    match set {
        PixelSet::All => {
            budget(count)?;
            Ok((0..y).flat_map(|j| (0..x).map(move |i| (i, j))).collect())
        }
        PixelSet::File(path) => {
            let list = read_list(path, [x, y])?;
            budget(list.len() as u64)?;
            Ok(list)
        }
    }
}

/// A pixel coordinate as written in text (`--pixel 3,2`, a list's `I,J` line): a whole
/// number ≥ 0, with or without a zero fraction (`2` or `2.0`) — the rule [`pixel_of`]
/// applies to JSON, so that every input that names a pixel reads it alike. (Whether it
/// is inside the image is the caller's check, with the image's size in the message.)
pub fn coordinate(text: &str) -> Option<u64> {
    let text = text.trim();
    let (whole, fraction) = text.split_once('.').unwrap_or((text, ""));
    if whole.is_empty()
        || !whole.bytes().all(|b| b.is_ascii_digit())
        || !fraction.bytes().all(|b| b == b'0')
    {
        return None;
    }
    // Beyond u64 is beyond every image: u64::MAX stands for it.
    Some(whole.parse::<u64>().unwrap_or(u64::MAX))
}

/// The pixel of a JSON trace object, `"pixel": [I, J]`: two whole numbers ≥ 0, written
/// `2` or `2.0`.
pub fn pixel_of(v: &serde_json::Value) -> Option<[u64; 2]> {
    let p = v.get("pixel")?.as_array()?;
    match p[..] {
        [ref i, ref j] => Some([json_coordinate(i)?, json_coordinate(j)?]),
        _ => None,
    }
}

/// One coordinate of [`pixel_of`].
pub fn json_coordinate(x: &serde_json::Value) -> Option<u64> {
    if let Some(n) = x.as_u64() {
        return Some(n);
    }
    let f = x.as_f64()?;
    // A whole float at or beyond 2⁶⁴ saturates: beyond every image all the same.
    (f >= 0.0 && f.fract() == 0.0 && f.is_finite()).then_some(f as u64)
}

/// The pixels a list file names, in its order.
fn read_list(path: &Path, [x, y]: [u32; 2]) -> Result<Vec<(u32, u32)>> {
    let name = crate::scene::printable_path(path);
    // `--pixels al` is a slip for `all`, not a file that went missing.
    if !path.exists()
        && let Some(all) = path
            .to_str()
            .and_then(|s| crate::suggest::closest(s, &["all"]))
    {
        return Err(Error::Input(format!(
            "error: --pixels {name}: no such file (did you mean `{all}`, every pixel?)"
        )));
    }
    let bytes = read_capped_as(path, MAX_LIST_BYTES, "pixel list")?;
    let source = SourceText::from_bytes(name, bytes)?;
    let outside = |i: u64, j: u64| {
        format!(
            "pixel ({i}, {j}) is outside the {x} × {y} image: i must be in 0..={} and j in 0..={}",
            x - 1,
            y - 1
        )
    };
    let mut out = Vec::new();
    // A file of JSON values (JSON Lines, an array, objects over several lines): read as
    // `compare` reads a submission.
    if matches!(source.text.trim_start().chars().next(), Some('{' | '[')) {
        let mut items = crate::compare::jsonl::Items::new(
            source.name.clone(),
            source.text.as_bytes(),
            MAX_LIST_BYTES,
        );
        while let Some(item) = items.next_item()? {
            let value = item.parse(&source.name)?;
            let at = item.offset..item.offset + 1;
            let fail =
                |message: String| Err(Error::Input(source.message_at(Some(at.clone()), &message)));
            let Some([i, j]) = pixel_of(&value) else {
                return fail(
                    "a JSON value in a pixel list needs a \"pixel\": [I, J] key, two whole numbers ≥ 0"
                        .into(),
                );
            };
            if i >= u64::from(x) || j >= u64::from(y) {
                return fail(outside(i, j));
            }
            out.push((i as u32, j as u32));
            if out.len() as u64 > MAX_TRACED_TESTS {
                break;
            }
        }
        return Ok(out);
    }
    let mut offset = 0;
    for line in source.text.split('\n') {
        let start = offset;
        offset += line.len() + 1;
        let line = line.trim_end_matches('\r');
        let trimmed = line.trim();
        let at = start + (line.len() - line.trim_start().len());
        let fail = |message: String| {
            Err(Error::Input(
                source.message_at(Some(at..at + trimmed.len().max(1)), &message),
            ))
        };
        let pixel = if trimmed.starts_with('{') {
            // A JSON object (a trace line): its "pixel" key.
            let item = crate::compare::jsonl::Item {
                text: trimmed.to_string(),
                at: source.line_col(at),
                offset: at,
                len: trimmed.len(),
            };
            let value = item.parse(&source.name)?;
            match pixel_of(&value) {
                Some([i, j]) => (i, j),
                None => {
                    return fail(
                        "a JSON line needs a \"pixel\": [I, J] key, two whole numbers ≥ 0".into(),
                    );
                }
            }
        } else {
            let text = trimmed.split('#').next().unwrap_or("").trim();
            if text.is_empty() {
                continue;
            }
            match text.split(',').collect::<Vec<_>>()[..] {
                [i, j] => match (coordinate(i), coordinate(j)) {
                    (Some(i), Some(j)) => (i, j),
                    _ => {
                        return fail(format!(
                            "expected I,J (two whole numbers ≥ 0), found {:?}",
                            crate::scene::printable(text, 60)
                        ));
                    }
                },
                _ => {
                    return fail(format!(
                        "expected I,J or a JSON object with \"pixel\": [I, J], found {:?}",
                        crate::scene::printable(text, 60)
                    ));
                }
            }
        };
        let (i, j) = pixel;
        if i >= u64::from(x) || j >= u64::from(y) {
            return fail(outside(i, j));
        }
        // Within the image, so both fit in u32.
        out.push((i as u32, j as u32));
        // A list longer than the image has repeats; the budget check bounds it anyway.
        if out.len() as u64 > MAX_TRACED_TESTS {
            break;
        }
    }
    Ok(out)
}

/// Pixels serialised into one buffer by one task.
const CHUNK: usize = 512;
/// Chunks traced at once before they are written: 80 chunks of a five-object scene
/// hold about 95 MB of JSON.
const CHUNKS_PER_BATCH: usize = 80;

/// Write the trace of every pixel of `pixels` to `out`, one JSON object a line, in
/// order; returns how many were written. `done` counts the traces handed to `out` so
/// far, so that a caller knows how many went out before an error (a closed pipe). Each task serialises a chunk of pixels into
/// a buffer that is kept from batch to batch: a buffer a line would make the allocator
/// grow its heaps on every batch (measured: 48 536 `mprotect` calls for a 640 × 480
/// dump, which left the second core idle).
pub fn write_jsonl<T: Real>(
    tracer: &Tracer<'_, T>,
    pixels: &[(u32, u32)],
    out: &mut dyn Write,
    done: &mut usize,
) -> std::io::Result<usize> {
    let mut buffers: Vec<Vec<u8>> = vec![Vec::new(); CHUNKS_PER_BATCH];
    for batch in pixels.chunks(CHUNK * CHUNKS_PER_BATCH) {
        buffers
            .par_iter_mut()
            .zip(batch.par_chunks(CHUNK))
            .for_each(|(buffer, chunk)| {
                buffer.clear();
                for &(i, j) in chunk {
                    // Serialising into memory cannot fail: every number is finite or a
                    // string, every key a string.
                    let _ = serde_json::to_writer(&mut *buffer, &tracer.trace(i, j));
                    buffer.push(b'\n');
                }
            });
        for (buffer, chunk) in buffers.iter().zip(batch.chunks(CHUNK)) {
            out.write_all(buffer)?;
            *done += chunk.len();
        }
    }
    Ok(pixels.len())
}
