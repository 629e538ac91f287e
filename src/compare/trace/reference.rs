//! The reference: the tracer's trace file read whole and indexed by pixel, each trace
//! parsed again when a submitted pixel asks for it.

use std::collections::HashMap;
use std::path::Path;

use serde_json::Value;

use super::MAX_TRACE_BYTES;
use super::judge::{at, pixel_of, whole};
use crate::compare::jsonl::Items;
use crate::error::{Error, Result};
use crate::scene::printable_path;

/// The tracer's trace file, indexed by pixel: its text, and where each pixel's trace
/// is in it.
pub struct Reference {
    name: String,
    text: String,
    /// Each trace's byte range and its line and column.
    entries: Vec<(std::ops::Range<usize>, (usize, usize))>,
    pub(super) by_pixel: HashMap<[u64; 2], usize>,
    /// The reference's pixels, in its order.
    pub(super) order: Vec<[u64; 2]>,
    /// The largest trace, bytes.
    largest: usize,
    /// The image size, from the first trace (older files may lack it).
    pub resolution: Option<[u64; 2]>,
}

/// The pixel of a trace as the tracer writes it (`{"pixel":[I,J],…`), read without
/// parsing the rest; `None` for anything else.
fn quick_pixel(text: &str) -> Option<[u64; 2]> {
    let rest = text.strip_prefix("{\"pixel\":[")?;
    let (i, rest) = rest.split_once(',')?;
    let (j, _) = rest.split_once(']')?;
    let digits = |s: &str| {
        (!s.is_empty() && s.len() < 11 && s.bytes().all(|b| b.is_ascii_digit()))
            .then(|| s.parse::<u64>().ok())
            .flatten()
    };
    Some([digits(i)?, digits(j)?])
}

impl Reference {
    /// Read and index a reference trace file.
    pub fn read(path: &Path) -> Result<Reference> {
        let bytes = crate::scene::read_capped_as(path, MAX_TRACE_BYTES, "trace")?;
        Reference::from_bytes(printable_path(path), bytes)
    }

    /// Index a reference trace file's bytes (`name` in messages).
    pub fn from_bytes(name: String, bytes: Vec<u8>) -> Result<Reference> {
        let text = crate::scene::SourceText::from_bytes(name.clone(), bytes)?.text;
        let mut entries = Vec::new();
        let mut by_pixel = HashMap::new();
        let mut order = Vec::new();
        let mut largest = 0;
        let mut resolution = None;
        {
            let mut items = Items::new(name.clone(), text.as_bytes(), MAX_TRACE_BYTES);
            while let Some(item) = items.next_item()? {
                let pixel = match quick_pixel(&item.text) {
                    Some(p) if !entries.is_empty() => p,
                    _ => {
                        let v = item.parse(&name)?;
                        if !v.is_object() {
                            return Err(Error::Input(format!(
                                "error: {name}:{}:{}: a trace must be a JSON object",
                                item.at.0, item.at.1
                            )));
                        }
                        if entries.is_empty() {
                            resolution = v.get("resolution").and_then(|r| {
                                let r = r.as_array()?;
                                Some([whole(r.first()?)?, whole(r.get(1)?)?])
                            });
                        }
                        pixel_of(&v).ok_or_else(|| {
                            Error::Input(format!(
                                "error: {name}:{}:{}: a trace needs \"pixel\": [I, J], two whole numbers ≥ 0",
                                item.at.0, item.at.1
                            ))
                        })?
                    }
                };
                if let Some(&first) = by_pixel.get(&pixel) {
                    let (_, (line, _)) = &entries[first];
                    return Err(Error::Input(format!(
                        "error: {name}:{}: pixel ({},{}) is traced twice, first at line {line}: a reference has each pixel once",
                        item.at.0, pixel[0], pixel[1]
                    )));
                }
                by_pixel.insert(pixel, entries.len());
                order.push(pixel);
                largest = largest.max(item.text.len());
                entries.push((item.offset..item.offset + item.len, item.at));
            }
        }
        if entries.is_empty() {
            return Err(Error::Input(format!(
                "error: {name}: the reference holds no trace"
            )));
        }
        Ok(Reference {
            name,
            text,
            entries,
            by_pixel,
            order,
            largest,
            resolution,
        })
    }

    /// How many pixels.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it holds none (never: [`Reference::read`] refuses an empty file).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The largest trace a submission may send: eight times the reference's largest
    /// (room for indentation, more digits and every key), at least 1 MiB.
    pub fn submission_cap(&self) -> usize {
        (self.largest * 8).max(1 << 20)
    }

    /// The trace of pixel `p`, parsed.
    pub fn trace(&self, p: [u64; 2]) -> Result<Option<Value>> {
        let Some(&k) = self.by_pixel.get(&p) else {
            return Ok(None);
        };
        self.entry(k).map(Some)
    }

    /// Trace `k` of the file, parsed.
    pub(super) fn entry(&self, k: usize) -> Result<Value> {
        let (range, at) = &self.entries[k];
        let mut text = self.text[range.clone()].to_string();
        if text.contains("Infinity") || text.contains("NaN") {
            text = crate::compare::jsonl::quote_infinities(&text);
        }
        let item = crate::compare::jsonl::Item {
            text,
            at: *at,
            offset: range.start,
            len: range.len(),
        };
        item.parse(&self.name)
    }

    /// The first trace, parsed: what every trace of the file carries.
    pub fn first(&self) -> Result<Value> {
        self.entry(0)
    }
}

/// Check that the reference carries every required quantity (else the reference was
/// made for another assignment).
pub fn check_reference_has(reference: &Reference, required: &[String]) -> Result<()> {
    let first = reference.first()?;
    for q in required {
        let has = if let Some(k) = q.strip_prefix("objects.") {
            first
                .get("objects")
                .and_then(Value::as_array)
                .is_some_and(|list| list.iter().any(|o| o.get(k).is_some()))
        } else if q.starts_with("render.lit.") {
            // A pixel that sees nothing has no lit steps: the first trace's shading says
            // whether the others have them.
            matches!(
                at(&first, "render.shading").and_then(Value::as_str),
                Some("phong" | "blinn_phong")
            )
        } else {
            at(&first, q).is_some()
        };
        if !has {
            return Err(Error::Input(format!(
                "error: {}: the reference has no {q} (a required quantity): was it made with another scene or --stage?",
                reference.name
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_quick_pixel_reads_only_the_tracers_own_form() {
        assert_eq!(quick_pixel("{\"pixel\":[12,3],\"x\":1}"), Some([12, 3]));
        assert_eq!(quick_pixel("{\"pixel\": [12,3]}"), None);
        assert_eq!(quick_pixel("{\"pixel\":[1.0,3]}"), None);
    }
}
