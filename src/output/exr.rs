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
