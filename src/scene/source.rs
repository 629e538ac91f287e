//! Scene source text and error messages that point into it.
//!
//! Every scene error is printed the same way, whether the TOML parser or the semantic
//! checks found it:
//!
//! ```text
//! error: scenes/bad.toml:7:10: sphere[0].radius must be > 0, found -1
//!   |
//! 7 | radius = -1
//!   |          ^^
//! ```

use std::io::Read;
use std::ops::Range;
use std::path::Path;

use crate::error::{Error, Result};
use crate::text::{printable, printable_path, visible};

/// The longest stretch of a source line shown under an error, in characters. A longer
/// line is cut to a window around the caret, with `…` where it was cut, so that a
/// 200 KB line of brackets gives a readable message, not 200 KB of it.
pub const SNIPPET_CHARS: usize = 100;

/// A scene's text and the name it is reported under (a path, or `<embedded default>`).
#[derive(Clone, Debug)]
pub struct SourceText {
    /// How the source is named in messages.
    pub name: String,
    /// The TOML text.
    pub text: String,
    /// Where the text starts in its file, 1-based line and column: `(1, 1)` for a whole
    /// file, later for one value of a trace file read a value at a time.
    pub origin: (usize, usize),
    /// For a text that is some of a file's lines (a scene without its object tables),
    /// where each run of consecutive lines starts: `(byte offset in the text, line in the
    /// file)`, ascending, the first at offset 0. Empty: the text is the file's lines from
    /// `origin` on.
    pub line_map: Vec<(usize, usize)>,
}

impl SourceText {
    /// A whole file's text.
    pub fn new(name: String, text: String) -> SourceText {
        SourceText {
            name,
            text,
            origin: (1, 1),
            line_map: Vec::new(),
        }
    }

    /// A piece of a file that starts at `line`, `column` (1-based): its messages give
    /// the file's own line and column.
    pub fn piece(name: String, text: String, (line, column): (usize, usize)) -> SourceText {
        SourceText {
            name,
            text,
            origin: (line.max(1), column.max(1)),
            line_map: Vec::new(),
        }
    }

    /// The text of a file read as bytes, which must be UTF-8: otherwise an error at the
    /// line and column of the first byte that is not.
    pub fn from_bytes(name: String, bytes: Vec<u8>) -> Result<SourceText> {
        match String::from_utf8(bytes) {
            Ok(text) => Ok(SourceText::new(name, text)),
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let byte = e.as_bytes()[at];
                // The lossy text has the same bytes up to `at`, so the offset, line and
                // column are those of the file; the bad byte shows as U+FFFD.
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let source = SourceText::new(name, text);
                Err(Error::Input(source.message_at(
                    Some(at..at + 1),
                    &format!(
                        "the file is not valid UTF-8: byte 0x{byte:02X} at offset {at} \
                         (a scene is UTF-8 text)"
                    ),
                )))
            }
        }
    }

    /// 1-based line and column (in characters) of a byte offset, in the file the text
    /// is from.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..floor_char_boundary(&self.text, offset)];
        let newlines = before.matches('\n').count();
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        if !self.line_map.is_empty() {
            let run = self
                .line_map
                .partition_point(|&(start, _)| start <= before.len())
                - 1;
            let (start, line) = self.line_map[run];
            return (line + before[start..].matches('\n').count(), col);
        }
        let (line0, col0) = self.origin;
        if newlines == 0 {
            (line0, col0 + col - 1)
        } else {
            (line0 + newlines, col)
        }
    }

    /// The full message for an error at `span`: `error: name:line:col: message` followed
    /// by the source line (cut to [`SNIPPET_CHARS`] around the caret, control characters
    /// shown as their visible symbols, `␀` for NUL) and a caret under the span.
    pub fn message_at(&self, span: Option<Range<usize>>, message: &str) -> String {
        self.diagnostic_at("error", span, message)
    }

    /// [`SourceText::message_at`] for a warning: `warning: name:line:col: message` and
    /// the source line.
    pub fn warning_at(&self, span: Option<Range<usize>>, message: &str) -> String {
        self.diagnostic_at("warning", span, message)
    }

    /// `kind: name:line:col: message`, the source line and a caret under the span.
    fn diagnostic_at(&self, kind: &str, span: Option<Range<usize>>, message: &str) -> String {
        let name = printable(&self.name, 200);
        let Some(span) = span else {
            return format!("{kind}: {name}: {message}");
        };
        let (line, col) = self.line_col(span.start);
        let line_start = self.text
            [..floor_char_boundary(&self.text, span.start.min(self.text.len()))]
            .rfind('\n')
            .map_or(0, |i| i + 1);
        let line_text = self.text[line_start..]
            .split('\n')
            .next()
            .unwrap_or("")
            .trim_end_matches('\r');
        let len = line_text.chars().count();
        // The column within the shown text (a piece's first line starts at its origin).
        let c0 = if line == self.origin.0 {
            col - self.origin.1
        } else {
            col - 1
        }
        .min(len);
        // The caret covers the span, clipped to the first line of it.
        let span_chars = self.text.get(span.clone()).map_or(1, |s| {
            s.chars().take(len + 1).take_while(|&c| c != '\n').count()
        });
        let carets = span_chars.clamp(1, (len - c0).max(1));
        // The window of the line that is shown (walked, never copied whole: a scene can
        // be one 64 MiB line).
        let (w0, w1) = if len <= SNIPPET_CHARS {
            (0, len)
        } else {
            let w0 = c0
                .saturating_sub(SNIPPET_CHARS / 3)
                .min(len - SNIPPET_CHARS);
            (w0, w0 + SNIPPET_CHARS)
        };
        let mut shown: String = line_text
            .chars()
            .skip(w0)
            .take(w1 - w0)
            .map(visible)
            .collect();
        let mut caret_at = c0 - w0;
        if w0 > 0 {
            shown.insert(0, '…');
            caret_at += 1;
        }
        if w1 < len {
            shown.push('…');
        }
        let carets = carets.min((w1.max(c0 + 1)) - c0);
        let width = line.to_string().len();
        format!(
            "{kind}: {name}:{line}:{col}: {message}\n{pad} |\n{line:>width$} | {shown}\n{pad} | {space}{caret}",
            pad = " ".repeat(width),
            space = " ".repeat(caret_at),
            caret = "^".repeat(carets),
        )
    }
}

/// Read at most `cap` bytes of the file at `path`; a larger file is an input error. A
/// regular file's size is checked before reading; anything else (a pipe, a device) is
/// read to one byte past the cap, so `/dev/urandom` stops at 64 MiB.
pub fn read_capped(path: &Path, cap: usize) -> Result<Vec<u8>> {
    read_capped_as(path, cap, "scene file")
}

/// [`read_capped`] for a file of another kind (`what`: "pixel list", "trace", "image"),
/// which the messages name.
pub fn read_capped_as(path: &Path, cap: usize, what: &str) -> Result<Vec<u8>> {
    let fail = |e: std::io::Error| {
        Error::Input(format!(
            "error: cannot read {what} {}: {e}",
            printable_path(path)
        ))
    };
    let file = std::fs::File::open(path).map_err(fail)?;
    let name = path.display().to_string();
    if let Ok(m) = file.metadata()
        && m.is_file()
        && m.len() > cap as u64
    {
        return Err(too_large_as(&name, Some(m.len()), cap, what));
    }
    let mut bytes = Vec::new();
    file.take(cap as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(fail)?;
    if bytes.len() > cap {
        return Err(too_large_as(&name, None, cap, what));
    }
    // A UTF-8 byte-order mark (some Windows editors write one) is not part of the text.
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) && what != "image" {
        bytes.drain(..3);
    }
    Ok(bytes)
}

/// The error for a scene over the size cap.
/// `len` is the exact size when it is known; `None` after a read stopped one byte past
/// the cap, which knows only that there is more.
pub fn too_large(name: &str, len: Option<u64>, cap: usize) -> Error {
    too_large_as(name, len, cap, "scene file")
}

/// [`too_large`] for a file of another kind.
pub fn too_large_as(name: &str, len: Option<u64>, cap: usize, what: &str) -> Error {
    let size = len.map_or_else(|| format!("more than {cap}"), |n| n.to_string());
    let is = if what == "scene file" {
        format!("the scene is {size} bytes")
    } else {
        format!("{size} bytes")
    };
    Error::Input(format!(
        "error: {}: {is}; a {what} may be at most {cap} bytes ({} MiB)",
        printable(name, 200),
        cap >> 20
    ))
}

/// The largest char boundary at or below `i`.
fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A buffered reader that keeps a copy of every byte read through it, while `kept` holds
/// a buffer and until the copy would pass `cap` bytes (then the copy is dropped, `None`):
/// for an input that cannot be opened and read a second time (a pipe, `/dev/stdin`),
/// whose text the whole-document read then takes from the copy.
pub struct Keeping<'k, R> {
    /// The input.
    pub inner: R,
    /// The copy so far, `None` once over `cap` (or when nothing is to be kept).
    pub kept: &'k std::cell::RefCell<Option<Vec<u8>>>,
    /// Most bytes kept.
    pub cap: usize,
}

/// Add `bytes` to the copy `kept`, or drop it when it would pass `cap`.
fn keep_into(kept: &std::cell::RefCell<Option<Vec<u8>>>, cap: usize, bytes: &[u8]) {
    let mut kept = kept.borrow_mut();
    if let Some(copy) = kept.as_mut() {
        if copy.len() + bytes.len() > cap {
            *kept = None;
        } else {
            copy.extend_from_slice(bytes);
        }
    }
}

impl<R: std::io::BufRead> std::io::Read for Keeping<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        keep_into(self.kept, self.cap, &buf[..n]);
        Ok(n)
    }
}

impl<R: std::io::BufRead> std::io::BufRead for Keeping<'_, R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        // The bytes consumed are the front of the buffer the last `fill_buf` returned,
        // which asking again returns without reading.
        if amt > 0
            && let Ok(buffered) = self.inner.fill_buf()
        {
            keep_into(self.kept, self.cap, &buffered[..amt.min(buffered.len())]);
        }
        self.inner.consume(amt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(text: &str) -> SourceText {
        SourceText::new("t.toml".into(), text.into())
    }

    #[test]
    fn line_and_column_are_one_based() {
        let s = src("a = 1\nbb = 2\n");
        assert_eq!(s.line_col(0), (1, 1));
        assert_eq!(s.line_col(6), (2, 1));
        assert_eq!(s.line_col(11), (2, 6));
    }

    #[test]
    fn message_has_caret_under_span() {
        let s = src("[camera]\nfov_y = 200\n");
        let m = s.message_at(Some(17..20), "camera.fov_y must be in (0, 180)");
        assert_eq!(
            m,
            "error: t.toml:2:9: camera.fov_y must be in (0, 180)\n  |\n2 | fov_y = 200\n  |         ^^^"
        );
    }

    #[test]
    fn long_lines_are_cut_around_the_caret() {
        let line = format!("x = {}1{}", "[".repeat(5000), "]".repeat(5000));
        let s = src(&line);
        let at = line.find('1').unwrap();
        let m = s.message_at(Some(at..at + 1), "too deep");
        let snippet = m.lines().nth(2).unwrap();
        assert!(snippet.chars().count() < SNIPPET_CHARS + 10, "{m}");
        assert!(snippet.contains("[[[1]]]") && snippet.contains('…'), "{m}");
        // The caret is under the 1.
        let caret = m.lines().nth(3).unwrap();
        let i = caret.find('^').unwrap();
        assert_eq!(snippet.chars().nth(i), Some('1'), "{m}");
    }

    #[test]
    fn control_characters_are_shown_not_printed() {
        let s = src("label = \"a\u{0}b\u{202e}c\"\n");
        let m = s.message_at(Some(8..9), "bad");
        assert!(m.contains("a␀b�c") && !m.contains('\u{0}'), "{m}");
        assert_eq!(printable("tab\there", 100), "tab␉here");
        assert_eq!(printable("abcdef", 3), "abc…");
    }

    #[test]
    fn invalid_utf8_is_located() {
        let err = SourceText::from_bytes("f.toml".into(), b"a = 1\nb = \"x\xff\"\n".to_vec())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("error: f.toml:2:7: the file is not valid UTF-8: byte 0xFF"),
            "{err}"
        );
    }

    #[test]
    fn a_piece_reports_its_file_position() {
        let s = SourceText::piece("f.jsonl".into(), "{\"a\": x,\n \"b\": y}".into(), (7, 5));
        assert_eq!(s.line_col(0), (7, 5));
        assert_eq!(s.line_col(6), (7, 11));
        assert_eq!(s.line_col(s.text.find('y').unwrap()), (8, 7));
        let m = s.message_at(Some(6..7), "bad");
        assert!(m.starts_with("error: f.jsonl:7:11: bad\n"), "{m}");
        // The caret is under the x of the piece's first line.
        let (shown, caret) = (m.lines().nth(2).unwrap(), m.lines().nth(3).unwrap());
        let at = caret.find('^').unwrap();
        assert_eq!(&shown[at..at + 1], "x", "{m}");
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        let s = src("# é\nx = 1");
        assert_eq!(s.line_col(s.text.find('x').unwrap() + 4), (2, 5));
    }
}
