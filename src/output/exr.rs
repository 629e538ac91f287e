//! OpenEXR output: one layer, float32 channels with dotted names, scan lines in
//! increasing order, ZIP compression (lossless: zlib on 16-line blocks).
//!
//! Every EXR goes through one writer, [`write_rows`]: blocks of rows are filled, compressed
//! and written a bounded batch at a time, in parallel, in increasing order — so memory
//! stays a few blocks per thread whatever the image size, and the bytes do not depend on
//! which thread compressed which block. `render.exr` is never held whole: its channels are
//! computed block by block from the trace's hits ([`ExrRows`]); the stages' smaller images
//! ([`ExrImage`]) are copied in row by row.
//!
//! **Why ZIP at deflate level 1.** Measured on a 1920×1080 `render.exr` of the default
//! scene (83 MB of samples) on the 2-core development machine, whole writes with the
//! blocks compressed on both cores:
//!
//! | compression | file | seconds | |
//! |---|---|---|---|
//! | none | 83.0 MB | 0.11–0.16 | writing the bytes is the cost |
//! | RLE (`exr`) | 47.3 MB | 0.16 | |
//! | ZIP, deflate level 4 (`exr`) | 6.5 MB | 0.22 | |
//! | ZIP, deflate level 1 (here) | 7.3 MB | 0.07 | zlib-rs, reused buffers |
//! | ZIP, libdeflate level 1 (`libdeflater`) | 6.6 MB | 0.15–0.18 | against 0.08–0.11 for zlib-rs in the same session |
//! | ZIP, zlib-rs level 2 / 3 | 6.75 / 6.72 MB | 0.091 / 0.100 | against 0.074 at level 1, same session |
//! | ZIP, zlib-rs `Z_RLE` / Huffman only, level 1 | 26.7 / 35.2 MB | 0.24 / 0.33 | |
//! | ZIP, `fdeflate` (PNG's fast encoder) | 83 MB | 0.18–0.23 | no block shrank: stored raw |
//!
//! (The libdeflate row: `render.json`'s `seconds.exr` of six runs each of `tracer --stage
//! render --size 1920x1080`, on 2 threads of an Intel Xeon; libdeflate's level 1 is a
//! greedy parser that compresses a tenth better, zlib-rs's a faster single-probe one.)
//!
//! A fresh page of file or memory costs about as much here as compressing it, so the
//! smallest fast encoding wins: ZIP at level 1 is 6.5× smaller than RLE and more than
//! twice as fast. The `exr` crate fixes ZIP at level 4, so the blocks are compressed here,
//! by OpenEXR's own recipe (`zip_block`), and handed to `exr` as finished chunks; `exr`
//! writes the header and the offset table and reads the files back in the tests.

use std::io::{self, BufWriter};

use exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
use exr::meta::header::Header;
use exr::meta::{BlockDescription, Headers};
use exr::prelude::*;

use super::Metadata;
use crate::arch::Element as _;

/// A float32 image with named channels, in storage order (row 0 = top).
#[derive(Clone, Debug, PartialEq)]
pub struct ExrImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `(name, samples)` pairs; each has `width · height` samples.
    pub channels: Vec<(String, Vec<f32>)>,
}

impl ExrImage {
    /// An image with no channels yet.
    pub fn new(width: usize, height: usize) -> ExrImage {
        ExrImage {
            width,
            height,
            channels: Vec::new(),
        }
    }

    /// Add a channel (builder style).
    pub fn with(mut self, name: &str, samples: Vec<f32>) -> ExrImage {
        debug_assert_eq!(samples.len(), self.width * self.height, "channel {name}");
        self.channels.push((name.to_string(), samples));
        self
    }
}

/// What computes rows of an image from `row0`, one slice per channel ([`ExrRows::fill`]).
type FillRows = dyn Fn(usize, &mut [&mut [f32]]) + Send + Sync;

/// One channel of an [`ExrOf`]: its name, and its sample from a pixel's results.
pub type ChannelOf<P> = (&'static str, Box<dyn Fn(&P) -> f32 + Send + Sync>);

/// A float32 image whose channels are computed from per-pixel results `P` (storage
/// order) while it is written, block by block, instead of being copied out whole first:
/// for a stage that keeps its pixels' results anyway, each channel costs nothing until
/// it is written (the sphere stage's twelve were 48 bytes a pixel). The file's bytes are
/// those of the [`ExrImage`] of the same samples.
#[derive(Clone)]
pub struct ExrOf {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channel names, in the order `fill` fills them.
    pub channels: Vec<&'static str>,
    /// Fills the rows from `row0`, one slice per channel ([`ExrRows::fill`]).
    fill: std::sync::Arc<FillRows>,
}

impl std::fmt::Debug for ExrOf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExrOf")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

impl ExrOf {
    /// The image of `channels` over `pixels` (`width · height` of them, storage order).
    pub fn new<P: Send + Sync + 'static>(
        width: usize,
        height: usize,
        pixels: std::sync::Arc<Vec<P>>,
        channels: Vec<ChannelOf<P>>,
    ) -> ExrOf {
        debug_assert_eq!(pixels.len(), width * height);
        let names = channels.iter().map(|(name, _)| *name).collect();
        let samples: Vec<_> = channels.into_iter().map(|(_, f)| f).collect();
        ExrOf::from_rows(width, height, names, move |row0, out| {
            for (sample, out) in samples.iter().zip(out.iter_mut()) {
                let (start, n) = (row0 * width, out.len());
                for (o, p) in out.iter_mut().zip(&pixels[start..start + n]) {
                    *o = sample(p);
                }
            }
        })
    }

    /// The image of `channels` whose samples `fill(row0, out)` computes: from storage
    /// row `row0` on, the next `out[k].len()` samples of channel `k` (whole rows), for
    /// channels that need no per-pixel results kept at all.
    pub fn from_rows(
        width: usize,
        height: usize,
        channels: Vec<&'static str>,
        fill: impl Fn(usize, &mut [&mut [f32]]) + Send + Sync + 'static,
    ) -> ExrOf {
        ExrOf {
            width,
            height,
            channels,
            fill: std::sync::Arc::new(fill),
        }
    }
}

/// A float32 image that is not held in memory: `fill(row, channels)` computes row `row`
/// on demand, one slice of `width` samples per channel of [`ExrRows::channels`] (in that
/// order). The writer calls it for many rows at once, from several threads.
pub struct ExrRows<'a> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channel names, in the order `fill` fills them.
    pub channels: &'a [&'a str],
    /// Computes a block of rows.
    pub fill: &'a (dyn Fn(usize, &mut [&mut [f32]]) + Sync),
}

/// The header of a float32 scan-line image with `meta` as its provenance: two standard
/// attributes rather than the custom-attribute map, because `exr` keeps custom attributes
/// in a HashMap, whose random iteration order would make two runs write different bytes.
fn header(
    width: usize,
    height: usize,
    names: &[&str],
    compression: Compression,
    meta: &Metadata,
) -> Header {
    let channels: SmallVec<[ChannelDescription; 5]> = names
        .iter()
        .map(|&n| ChannelDescription::named(n, SampleType::F32))
        .collect();
    let described: Vec<String> = meta
        .pairs()
        .into_iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    let attributes = LayerAttributes {
        software_name: Some(latin1(&format!("tracer {}", meta.version))),
        comments: Some(latin1(&described.join("; "))),
        ..LayerAttributes::default()
    };
    Header::new(Text::default(), (width, height), channels)
        .with_encoding(
            compression,
            BlockDescription::ScanLines,
            LineOrder::Increasing,
        )
        .with_attributes(attributes)
}

/// Encode `image` block by block: blocks of rows are filled and compressed in parallel, a
/// bounded batch at a time (so memory stays a few blocks per thread, whatever the image
/// size), and written in increasing order (so the bytes do not depend on the threads).
pub(super) fn write_rows<W: io::Write + io::Seek>(
    image: &ExrRows<'_>,
    meta: &Metadata,
    w: &mut BufWriter<W>,
) -> io::Result<()> {
    let (width, height) = (image.width, image.height);
    let mut order: Vec<usize> = (0..image.channels.len()).collect();
    // EXR stores channels sorted by name (bytewise).
    order.sort_by(|&a, &b| image.channels[a].cmp(image.channels[b]));
    let sorted: Vec<&str> = order.iter().map(|&k| image.channels[k]).collect();
    // Where each of the caller's channels stands in that order.
    let mut place = vec![0; order.len()];
    for (at, &k) in order.iter().enumerate() {
        place[k] = at;
    }
    let headers: Headers =
        std::iter::once(header(width, height, &sorted, Compression::ZIP16, meta)).collect();
    let blocks = height.div_ceil(ZIP_LINES);
    let batch = 4 * rayon::current_num_threads();
    exr::block::write(w, headers, true, |_, chunks| {
        use exr::block::writer::ChunksWriter;
        use rayon::prelude::*;
        for first in (0..blocks).step_by(batch) {
            let done: Vec<Chunk> = (first..blocks.min(first + batch))
                .into_par_iter()
                .map(|b| SCRATCH.with_borrow_mut(|scratch| zip_block(image, &place, b, scratch)))
                .collect();
            for (k, chunk) in done.into_iter().enumerate() {
                chunks.write_chunk(first + k, chunk)?;
            }
        }
        Ok(())
    })
    .map_err(|e| match e {
        exr::error::Error::Io(io) => io,
        other => io::Error::other(other.to_string()),
    })
}

/// Scan lines per block of EXR's ZIP compression.
const ZIP_LINES: usize = 16;

/// Deflate level of the ZIP blocks: 1, the fastest. Measured on a 1920×1080 `render.exr`
/// (83 MB of samples) on the 2-core development machine: level 1 gives 7.3 MB, level 4
/// (the `exr` crate's fixed choice) 6.7 MB at 25 % more time; see the module docs.
const ZIP_LEVEL: u32 = 1;

thread_local! {
    /// Each thread's [`ZipScratch`].
    static SCRATCH: std::cell::RefCell<ZipScratch> = std::cell::RefCell::new(ZipScratch::default());
}

/// Buffers of the block encoder, one set per thread, reused from block to block (fresh
/// 1 MB buffers per block cost more in page faults than the compression itself).
struct ZipScratch {
    /// The block's samples in file order: row by row, each channel's row in name order.
    samples: Vec<f32>,
    predicted: Vec<u8>,
    deflated: Vec<u8>,
    deflate: flate2::Compress,
}

impl Default for ZipScratch {
    fn default() -> ZipScratch {
        ZipScratch {
            samples: Vec::new(),
            predicted: Vec::new(),
            deflated: Vec::new(),
            deflate: flate2::Compress::new(flate2::Compression::new(ZIP_LEVEL), true),
        }
    }
}

/// OpenEXR's ZIP predictor on an even number of little-endian samples, 32 bits at a
/// time: the even bytes then the odd bytes, each replaced by its difference to the byte
/// before plus 128 (the first byte is kept).
///
/// Two samples `x, y` give the even-byte word `[x₀, x₂, y₀, y₂]` and the odd-byte word
/// `[x₁, x₃, y₁, y₃]`. The byte differences of a word `w` (bytes `w₀…w₃`) to its
/// predecessors (`p = ` the last byte of the previous word, then `w₀, w₁, w₂`) are taken
/// lane-wise on the four bytes at once with the borrow-free subtraction
/// `((a | H) − (b & ¬H)) ⊕ ((a ⊕ ¬b) & H)`, `H = 0x80808080`; `+ 128` per byte is `⊕ H`.
/// Each word is formed from its pair of samples where it is needed, the previous word
/// from the previous pair, so no loop carries a value from one step to the next.
#[inline(always)]
fn predict_words(samples: &[f32], out: &mut [u8]) {
    let lo = |v: u32| (v & 0xFF) | ((v >> 8) & 0xFF00);
    let hi = |v: u32| ((v >> 8) & 0xFF) | ((v >> 16) & 0xFF00);
    let even = |xy: &[f32]| lo(xy[0].to_bits()) | (lo(xy[1].to_bits()) << 16);
    let odd = |xy: &[f32]| hi(xy[0].to_bits()) | (hi(xy[1].to_bits()) << 16);
    const H: u32 = 0x8080_8080;
    let predict = |w: u32, before: u32| {
        let shifted = (w << 8) | (before >> 24);
        let diff = ((w | H).wrapping_sub(shifted & !H)) ^ ((w ^ !shifted) & H);
        (diff ^ H).to_le_bytes()
    };
    let n = samples.len();
    let (first_half, second_half) = out.split_at_mut(2 * n);
    let pairs = || samples.chunks_exact(2);
    // The byte before the first: 128, so that the first byte stays as it is.
    first_half[..4].copy_from_slice(&predict(even(&samples[..2]), 0x80 << 24));
    for ((o, now), before) in first_half[4..]
        .chunks_exact_mut(4)
        .zip(pairs().skip(1))
        .zip(pairs())
    {
        o.copy_from_slice(&predict(even(now), even(before)));
    }
    // The odd half follows the last even word.
    second_half[..4].copy_from_slice(&predict(odd(&samples[..2]), even(&samples[n - 2..])));
    for ((o, now), before) in second_half[4..]
        .chunks_exact_mut(4)
        .zip(pairs().skip(1))
        .zip(pairs())
    {
        o.copy_from_slice(&predict(odd(now), odd(before)));
    }
}

/// [`predict_words`] as a job for [`crate::arch::Element::dispatch`]: no lanes of its
/// own, it only borrows the instruction set, so that the compiler may vectorize it.
struct Predict<'a> {
    samples: &'a [f32],
    out: &'a mut [u8],
}

impl crate::arch::LaneJob<f32> for Predict<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: crate::arch::Lanes<Elem = f32>>(self) {
        predict_words(self.samples, self.out);
    }
}

/// [`predict_words`] byte by byte, for an odd number of samples (and as its reference).
fn predict_bytes(samples: &[f32], out: &mut [u8]) {
    let bytes: Vec<u8> = samples.iter().flat_map(|w| w.to_le_bytes()).collect();
    let half = bytes.len().div_ceil(2);
    let mut split = vec![0u8; bytes.len()];
    for (k, &b) in bytes.iter().enumerate() {
        split[if k % 2 == 0 { k / 2 } else { half + k / 2 }] = b;
    }
    out[0] = split[0];
    for k in 1..split.len() {
        out[k] = split[k].wrapping_sub(split[k - 1]).wrapping_add(128);
    }
}

/// Fill and compress block `b` as OpenEXR's ZIP compressor does (`ImfZip.cpp`): the
/// block's little-endian bytes — row by row, each channel's samples in name order — are
/// split into the even-indexed bytes followed by the odd-indexed ones, each byte is
/// replaced by its difference to the previous one plus 128, and the result is
/// zlib-compressed. A block that does not shrink is stored raw, as the format says.
/// `place[k]` is the position of the caller's channel `k` in name order.
fn zip_block(image: &ExrRows<'_>, place: &[usize], b: usize, s: &mut ZipScratch) -> Chunk {
    let width = image.width;
    let y0 = b * ZIP_LINES;
    let rows = ZIP_LINES.min(image.height - y0);
    let channels = place.len();
    s.samples.resize(rows * channels * width, 0.0);
    // Filled straight into file order, one row at a time, each channel's slice where
    // the file wants it.
    for (r, row) in s.samples.chunks_exact_mut(channels * width).enumerate() {
        let mut by_name: Vec<Option<&mut [f32]>> = row.chunks_exact_mut(width).map(Some).collect();
        let mut slices: Vec<&mut [f32]> = place
            .iter()
            .map(|&at| by_name[at].take().expect("each place once"))
            .collect();
        (image.fill)(y0 + r, &mut slices);
    }
    let samples = &s.samples;
    let total = 4 * samples.len();
    s.predicted.resize(total, 0);
    if samples.len().is_multiple_of(2) {
        // Compiled for the widest instruction set, where the shifts and masks of
        // `predict_words` run many words at a time.
        f32::dispatch(
            crate::arch::Isa::widest(),
            Predict {
                samples,
                out: &mut s.predicted,
            },
        );
    } else {
        predict_bytes(samples, &mut s.predicted);
    }
    s.deflated.clear();
    s.deflated.reserve(total + total / 64 + 1024);
    s.deflate.reset();
    let done = s
        .deflate
        .compress_vec(&s.predicted, &mut s.deflated, flate2::FlushCompress::Finish);
    let compressed = matches!(done, Ok(flate2::Status::StreamEnd)) && s.deflated.len() < total;
    let bytes = if compressed {
        s.deflated.clone()
    } else {
        s.samples.iter().flat_map(|x| x.to_le_bytes()).collect()
    };
    Chunk {
        layer_index: 0,
        compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
            y_coordinate: y0 as i32,
            compressed_pixels_le: bytes,
        }),
    }
}

/// Encode a whole [`ExrImage`] through [`write_rows`], copying its rows into the blocks.
pub(super) fn write<W: io::Write + io::Seek>(
    image: ExrImage,
    meta: &Metadata,
    w: &mut BufWriter<W>,
) -> io::Result<()> {
    let width = image.width;
    let names: Vec<&str> = image.channels.iter().map(|(n, _)| n.as_str()).collect();
    let fill = |row0: usize, out: &mut [&mut [f32]]| {
        for ((_, samples), out) in image.channels.iter().zip(out.iter_mut()) {
            let start = row0 * width;
            out.copy_from_slice(&samples[start..start + out.len()]);
        }
    };
    let rows = ExrRows {
        width,
        height: image.height,
        channels: &names,
        fill: &fill,
    };
    write_rows(&rows, meta, w)
}

/// Encode an [`ExrOf`], its rows computed as they are compressed.
pub(super) fn write_of<W: io::Write + io::Seek>(
    image: &ExrOf,
    meta: &Metadata,
    w: &mut BufWriter<W>,
) -> io::Result<()> {
    let fill = |row0: usize, out: &mut [&mut [f32]]| (image.fill)(row0, out);
    let rows = ExrRows {
        width: image.width,
        height: image.height,
        channels: &image.channels,
        fill: &fill,
    };
    write_rows(&rows, meta, w)
}

/// EXR text is Latin-1; characters beyond it (in a scene path, say) become `?`.
fn latin1(s: &str) -> Text {
    let safe: String = s
        .chars()
        .map(|c| if u32::from(c) < 256 { c } else { '?' })
        .collect();
    Text::new_or_none(safe).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_word_predictor_is_the_byte_predictor() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let words: Vec<u32> = (0..4098)
            .map(|k| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                // Runs of equal words too, as in flat image regions.
                if k % 7 < 3 { 0x3F80_0000 } else { state as u32 }
            })
            .collect();
        // Every even length up to 200 words, and a long one.
        let samples: Vec<f32> = words.iter().map(|&w| f32::from_bits(w)).collect();
        for n in (2..=200).step_by(2).chain([4098]) {
            let samples = &samples[..n];
            let (mut fast, mut slow) = (vec![0u8; 4 * n], vec![0u8; 4 * n]);
            predict_words(samples, &mut fast);
            predict_bytes(samples, &mut slow);
            assert_eq!(fast, slow, "{n} samples");
        }
    }
}
