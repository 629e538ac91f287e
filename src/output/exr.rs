//! OpenEXR output: one layer, float32 channels with dotted names, scan lines in
//! increasing order (so the bytes do not depend on which thread compressed which
//! block), RLE compression (lossless).
//!
//! Why RLE and not ZIP: measured on this project's 2-core machine, ZIP (deflate level 4)
//! took 1.05 s for a 1920×1080 `render.exr` against 0.29 s for RLE, and made the default
//! run (all stages, 640×480) take 1.0 s instead of 0.65 s. ZIP files are 3–7× smaller
//! (6.5 MB against 47 MB for that render); speed won, as the issue asks for a default
//! run well under a second. PIZ was no faster than ZIP.

use std::io::{self, BufWriter};

use exr::block::{BlockIndex, UncompressedBlock};
use exr::meta::header::Header;
use exr::meta::{BlockDescription, Headers};
use exr::prelude::*;

use super::Metadata;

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

/// A float32 image that is not held in memory: `fill(first_row, channels)` computes rows
/// `first_row ..` on demand, one slice per channel of [`ExrRows::channels`] (in that
/// order), each `rows × width` samples, row-major. The writer calls it for many blocks of
/// rows at once, from several threads.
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
    let compression = ROWS_COMPRESSION;
    let headers: Headers =
        std::iter::once(header(width, height, &sorted, compression, meta)).collect();
    let lines = compression.scan_lines_per_block();
    let blocks = height.div_ceil(lines);
    let batch = 4 * rayon::current_num_threads();
    let to_io = |e: exr::error::Error| match e {
        exr::error::Error::Io(io) => io,
        other => io::Error::other(other.to_string()),
    };
    let block_bytes = |b: usize| -> exr::error::Result<exr::block::chunk::Chunk> {
        let y0 = b * lines;
        let rows = lines.min(height - y0);
        let n = rows * width;
        let mut samples = vec![0.0f32; n * image.channels.len()];
        {
            let mut slices: Vec<&mut [f32]> = samples.chunks_mut(n).collect();
            (image.fill)(y0, &mut slices);
        }
        // The block layout: for each row, each channel's samples (sorted by name), LE.
        let mut data = Vec::with_capacity(4 * samples.len());
        for r in 0..rows {
            for &k in &order {
                let row = &samples[k * n + r * width..k * n + (r + 1) * width];
                for x in row {
                    data.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
        UncompressedBlock {
            index: BlockIndex {
                layer: 0,
                pixel_position: Vec2(0, y0),
                pixel_size: Vec2(width, rows),
                level: Vec2(0, 0),
            },
            data,
        }
        .compress_to_chunk(&headers)
    };
    exr::block::write(w, headers.clone(), true, |_, chunks| {
        use exr::block::writer::ChunksWriter;
        use rayon::prelude::*;
        for first in (0..blocks).step_by(batch) {
            let done: Vec<_> = (first..blocks.min(first + batch))
                .into_par_iter()
                .map(block_bytes)
                .collect();
            for (k, chunk) in done.into_iter().enumerate() {
                chunks.write_chunk(first + k, chunk?)?;
            }
        }
        Ok(())
    })
    .map_err(to_io)
}

/// The compression of [`write_rows`]; see the module docs for the measurement.
const ROWS_COMPRESSION: Compression = Compression::RLE;

/// Encode `image` with `meta` as string attributes of the layer.
pub(super) fn write<W: io::Write + io::Seek>(
    image: ExrImage,
    meta: &Metadata,
    w: &mut BufWriter<W>,
) -> io::Result<()> {
    let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = image
        .channels
        .into_iter()
        .map(|(name, samples)| AnyChannel::new(name.as_str(), FlatSamples::F32(samples)))
        .collect();
    // Provenance goes into two standard attributes rather than the custom-attribute map:
    // `exr` keeps custom attributes in a HashMap, whose random iteration order would make
    // two runs write different bytes.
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
    let encoding = Encoding {
        compression: Compression::RLE,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(
        (image.width, image.height),
        attributes,
        encoding,
        AnyChannels::sort(channels),
    );
    Image::from_layer(layer)
        .write()
        .to_buffered(w)
        .map_err(|e| match e {
            exr::error::Error::Io(io) => io,
            other => io::Error::other(other.to_string()),
        })
}

/// EXR text is Latin-1; characters beyond it (in a scene path, say) become `?`.
fn latin1(s: &str) -> Text {
    let safe: String = s
        .chars()
        .map(|c| if u32::from(c) < 256 { c } else { '?' })
        .collect();
    Text::new_or_none(safe).unwrap_or_default()
}
