//! A TOML scene read a line at a time, so that a scene of a million objects loads in
//! well under a second and a few hundred bytes an object.
//!
//! **Why not the `toml` crate alone.** The checks need every value's span and field path,
//! which the crate's spanned document gives, at about 47 bytes of memory a byte of text
//! and about 7 µs an object (measured: 2.8 GB for a million spheres in 59 MB; 0.73 s and
//! 432 MB for 100 000 objects in 19 MB). Object tables are nearly all of a large scene,
//! and nearly always written one `key = value` to a line; those are read here.
//!
//! **How.** The text is read line by line. A line `[[sphere]]` or `[[box]]` (outside any
//! array, inline table or string) opens an *object table*, which runs to the next header
//! line. It is read *directly* when every line of it is blank, a comment, or
//! `key = value` with a known key, each key once, the required ones present, and a value
//! that is a plain decimal number or a one-line array of three (`[1.5, -2, 3e-1]`), every
//! number in range. Any other object table — another form of TOML, an unknown key, a
//! value out of range — is checked *alone*: handed to the `toml` crate and the scene's
//! checker as a document of its own, which starts at its line of the file, so its messages
//! are the ones the checker always gives, at the file's own line and column. All the
//! other lines are kept, with the file's line where each run of them starts
//! ([`SourceText::line_map`], so messages give the file's lines and columns), and are
//! checked as one document at the end; that is the scene's [`SourceText`] for later
//! messages. Only when that document also defines `sphere` or
//! `box` itself (`sphere = [{ … }]`, `[[ sphere ]]` with spaces) or the file has a
//! multi-line string is the whole file read as one document, as it always was.
//!
//! **The same values.** A number is read by `str::parse::<f64>`, the correctly rounded
//! conversion of Rust's standard library that the checker applies to the crate's float
//! text; a whole number by `i64` and `as f64`, as the checker converts the crate's
//! integers (so `-0` is `+0`, as in TOML). Only the TOML forms read the same both ways
//! are read directly: an optional sign, `0` or digits without a leading zero, then
//! optionally `.digits` and `e±digits`; no `_`, no `inf` or `nan`, no hex.
//! `tests/scene_stream.rs` reads random scenes both ways and compares every object bit
//! for bit.

use std::io::{BufRead, Read};

use super::parse::{self, Report, color_ok, color_warning, coordinate_ok, length_ok};
use super::{AxisBox, MAX_SCENE_BYTES, Scene, SourceText, Sphere, source};
use crate::error::{Error, Result};

/// Most objects a TOML scene may have: 2²² = 4 194 304. Each costs about 60 bytes when
/// loaded and a few hundred more to render (the BVH's bounds and nodes, the kernel's
/// per-object constants), so the cap keeps a render within a few GB.
pub const MAX_OBJECTS: usize = 1 << 22;

/// Largest TOML scene file: 1 GiB, enough for [`MAX_OBJECTS`] objects at 250 bytes
/// each (a sphere with a colour, every number written with 17 digits, is about 200). Only
/// its object tables may be that large: the rest of the file, and any object table that
/// is checked alone, are held by the `toml` crate and are capped at [`MAX_SCENE_BYTES`].
pub const MAX_SCENE_FILE_BYTES: u64 = 1 << 30;

/// The longest number read directly, in bytes: 17 significant digits, a sign, a point
/// and a 4-character exponent fit in 24; 64 leaves room for more digits than an `f64`
/// holds. A longer one is checked by the `toml` crate.
const MAX_NUMBER_CHARS: usize = 64;

/// Which object table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Sphere,
    Box,
}

impl Kind {
    /// The table's name, as in `[[sphere]]`.
    fn name(self) -> &'static str {
        match self {
            Kind::Sphere => "sphere",
            Kind::Box => "box",
        }
    }

    /// The keys of its table; the colour is the third.
    fn keys(self) -> [&'static str; 3] {
        match self {
            Kind::Sphere => ["center", "radius", "color"],
            Kind::Box => ["min", "max", "color"],
        }
    }

    /// The object table a header line opens, if it is `[[sphere]]` or `[[box]]` (with
    /// spaces or a comment around it, nothing inside).
    fn of_header(line: &str) -> Option<Kind> {
        let code = line.split('#').next().unwrap_or("");
        match code.trim_matches([' ', '\t', '\r']) {
            "[[sphere]]" => Some(Kind::Sphere),
            "[[box]]" => Some(Kind::Box),
            _ => None,
        }
    }
}

/// Where a line starts in TOML's grammar: inside an array or inline table or not, and
/// whether a multi-line string has been seen (after which lines cannot be told apart
/// without a full parser).
#[derive(Default)]
struct Lexer {
    /// Open `[` and `{` minus closed ones, outside strings and comments.
    depth: i64,
    /// A `"""` or `'''` was seen.
    multiline: bool,
}

impl Lexer {
    /// A line that starts here and begins with `[` is a header.
    fn at_top(&self) -> bool {
        self.depth == 0 && !self.multiline
    }

    /// Follow one line.
    fn scan(&mut self, line: &str) {
        let b = line.as_bytes();
        let mut i = 0;
        while i < b.len() {
            match b[i] {
                b'#' => return,
                q @ (b'"' | b'\'') => {
                    if b[i..].starts_with(&[q, q, q]) {
                        self.multiline = true;
                        return;
                    }
                    // A one-line string: skip to its closing quote (`\` escapes in "…").
                    i += 1;
                    while i < b.len() && b[i] != q {
                        if q == b'"' && b[i] == b'\\' {
                            i += 1;
                        }
                        i += 1;
                    }
                }
                b'[' | b'{' => self.depth += 1,
                // A stray closing bracket is a syntax error the checker reports; it does
                // not make the lines after it part of an array.
                b']' | b'}' => self.depth = (self.depth - 1).max(0),
                _ => {}
            }
            i += 1;
        }
    }
}

/// One field of an object table read directly: its value and the byte range of the value
/// in its line.
#[derive(Clone, Copy)]
struct Field {
    value: [f64; 3],
    /// 1 for a number, 3 for an array.
    len: usize,
    span: (usize, usize),
}

/// A number in one of the TOML forms read directly (module docs), else `None`.
fn number(text: &str) -> Option<f64> {
    let b = text.as_bytes();
    if b.is_empty() || b.len() > MAX_NUMBER_CHARS {
        return None;
    }
    let mut i = usize::from(matches!(b[0], b'+' | b'-'));
    let digits = |i: &mut usize| {
        let start = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - start
    };
    let int_start = i;
    let int_digits = digits(&mut i);
    // TOML forbids leading zeros: `0` alone, or a digit 1–9 first.
    if int_digits == 0 || (int_digits > 1 && b[int_start] == b'0') {
        return None;
    }
    let mut whole = true;
    if i < b.len() && b[i] == b'.' {
        i += 1;
        if digits(&mut i) == 0 {
            return None;
        }
        whole = false;
    }
    if i < b.len() && matches!(b[i], b'e' | b'E') {
        i += 1;
        if i < b.len() && matches!(b[i], b'+' | b'-') {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return None;
        }
        whole = false;
    }
    if i != b.len() {
        return None;
    }
    if whole {
        // As the checker converts a TOML integer (`-0` is 0); 18 digits fit an i64.
        if int_digits > 18 {
            return None;
        }
        text.parse::<i64>().ok().map(|n| n as f64)
    } else {
        text.parse::<f64>().ok()
    }
}

/// Whether the rest of a line after a value is only spaces and an optional comment of
/// characters TOML allows (no control characters but tab; a final `\r` of a CRLF).
fn ends_cleanly(rest: &str) -> bool {
    let rest = rest.strip_suffix('\r').unwrap_or(rest);
    let code = rest.trim_start_matches([' ', '\t']);
    if code.is_empty() {
        return true;
    }
    code.starts_with('#') && code.chars().all(|c| c == '\t' || !c.is_control())
}

/// A line of an object table as read directly: `Some(None)` for a blank or comment line,
/// `Some(Some((key, field)))` for `key = value`, `None` for anything else.
fn simple_line(line: &str) -> Option<Option<(&str, Field)>> {
    let body = line.trim_start_matches([' ', '\t']);
    if ends_cleanly(body) {
        return Some(None);
    }
    let key_len = body
        .bytes()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == b'_' || *c == b'-')
        .count();
    if key_len == 0 {
        return None;
    }
    let key = &body[..key_len];
    let after_key = body[key_len..].trim_start_matches([' ', '\t']);
    let value_text = after_key.strip_prefix('=')?.trim_start_matches([' ', '\t']);
    let start = line.len() - value_text.len();
    let (field, used) = if let Some(inner) = value_text.strip_prefix('[') {
        let close = inner.find(']')?;
        let mut value = [0.0; 3];
        let mut n = 0;
        for part in inner[..close].split(',') {
            if n == 3 {
                return None;
            }
            value[n] = number(part.trim_matches([' ', '\t']))?;
            n += 1;
        }
        if n != 3 {
            return None;
        }
        let used = 1 + close + 1;
        (
            Field {
                value,
                len: 3,
                span: (start, start + used),
            },
            used,
        )
    } else {
        let used = value_text
            .find([' ', '\t', '#', '\r'])
            .unwrap_or(value_text.len());
        let x = number(&value_text[..used])?;
        (
            Field {
                value: [x, 0.0, 0.0],
                len: 1,
                span: (start, start + used),
            },
            used,
        )
    };
    ends_cleanly(&value_text[used..]).then_some(Some((key, field)))
}

/// An object table being read: its kind, its index among the tables of its kind, its first
/// line's number, and its lines.
struct Table {
    kind: Kind,
    index: usize,
    first_line: usize,
    text: String,
    /// Byte offset in `text` of each line after the header.
    lines: Vec<usize>,
    /// Every line so far is in the simple form, each key known and given once.
    simple: bool,
    /// The fields read so far (by [`Kind::keys`] slot), with their line's index in
    /// `lines`.
    fields: [Option<(Field, usize)>; 3],
}

impl Table {
    /// Take one line after the header: read it if the table is still simple; whether the
    /// lexer must follow it (a simple line leaves the lexer's state as it was: no
    /// strings, brackets balanced, the comment ignored).
    fn push(&mut self, line: &str) -> bool {
        let k = self.lines.len();
        self.lines.push(self.text.len());
        self.text.push_str(line);
        self.text.push('\n');
        if !self.simple {
            return true;
        }
        match simple_line(line) {
            None => {
                self.simple = false;
                true
            }
            Some(None) => false,
            Some(Some((key, field))) => {
                match self.kind.keys().iter().position(|&name| name == key) {
                    Some(slot) if self.fields[slot].is_none() => {
                        self.fields[slot] = Some((field, k))
                    }
                    _ => self.simple = false,
                }
                false
            }
        }
    }
}

/// The scene being read.
struct Reader<'n> {
    name: &'n str,
    /// The lines that are not object tables.
    rest: String,
    /// The file's line of each run of `rest`'s lines ([`SourceText::line_map`]).
    line_map: Vec<(usize, usize)>,
    /// The file's line of the last line in `rest` (0 before the first).
    rest_lines: usize,
    spheres: Vec<Sphere>,
    boxes: Vec<AxisBox>,
    /// Object tables seen, `[spheres, boxes]` (read or not).
    tables: [usize; 2],
    report: Report,
}

impl Reader<'_> {
    /// Read one finished object table, directly if it can be, else checked alone.
    fn finish(&mut self, table: &Table) -> Result<()> {
        if !self.direct(table) {
            if table.text.len() > MAX_SCENE_BYTES {
                return Err(Error::Input(format!(
                    "error: {}:{}: this [[{}]] table is over {} MiB; an object table is a few lines",
                    source::printable(self.name, 200),
                    table.first_line,
                    table.kind.name(),
                    MAX_SCENE_BYTES >> 20
                )));
            }
            let alone = SourceText::piece(
                self.name.to_string(),
                table.text.clone(),
                (table.first_line, 1),
            );
            let base = match table.kind {
                Kind::Sphere => [table.index, 0],
                Kind::Box => [0, table.index],
            };
            if let Some(parts) = self.report.take(parse::check(&alone, base, true)) {
                self.spheres.extend(parts.spheres);
                self.boxes.extend(parts.boxes);
            }
        }
        Ok(())
    }

    /// Read `table` directly, if every line is in the simple form and every value in
    /// range; otherwise add nothing and say so.
    fn direct(&mut self, table: &Table) -> bool {
        if !table.simple {
            return false;
        }
        let fields = table.fields;
        let array = |f: Option<(Field, usize)>| f.filter(|(f, _)| f.len == 3);
        let point_ok = |v: [f64; 3]| v.iter().all(|&x| coordinate_ok(x));
        let color = match fields[2] {
            None => Some(super::parse::DEFAULT_COLOR),
            Some((f, _)) if f.len == 3 && f.value.iter().all(|&x| color_ok(x)) => Some(f.value),
            Some(_) => None,
        };
        let Some(color) = color else {
            return false;
        };
        match table.kind {
            Kind::Sphere => {
                let (Some((center, _)), Some((radius, _))) = (array(fields[0]), fields[1]) else {
                    return false;
                };
                if radius.len != 1 || !length_ok(radius.value[0]) || !point_ok(center.value) {
                    return false;
                }
                self.spheres.push(Sphere {
                    center: center.value.into(),
                    radius: radius.value[0],
                    color: color.into(),
                });
            }
            Kind::Box => {
                let (Some((min, _)), Some((max, _))) = (array(fields[0]), array(fields[1])) else {
                    return false;
                };
                if !point_ok(min.value)
                    || !point_ok(max.value)
                    || (0..3).any(|a| min.value[a] > max.value[a])
                {
                    return false;
                }
                self.boxes.push(AxisBox {
                    min: min.value.into(),
                    max: max.value.into(),
                    color: color.into(),
                });
            }
        }
        if let Some((f, k)) = fields[2]
            && f.value.iter().any(|&x| x > 1.0)
        {
            let path = format!("{}[{}].color", table.kind.name(), table.index);
            if let Some(message) = color_warning(&path, f.value) {
                let (start, end) = (table.lines[k], table.lines.get(k + 1).copied());
                let line = table.text[start..end.unwrap_or(table.text.len())]
                    .trim_end_matches('\n')
                    .to_string();
                let at = (
                    table.first_line + k + 1,
                    line[..f.span.0].chars().count() + 1,
                );
                let name = self.name;
                self.report.warn(at, || {
                    SourceText::piece(name.to_string(), line, (at.0, 1))
                        .warning_at(Some(f.span.0..f.span.1), &message)
                });
            }
        }
        true
    }
}

/// Read the TOML scene `input` (named `name` in messages). `whole` gives the whole text,
/// for the rare scene that must be read as one document (module docs).
pub(super) fn read(
    name: &str,
    mut input: impl BufRead,
    whole: &mut dyn FnMut() -> Result<SourceText>,
) -> Result<Scene> {
    let mut r = Reader {
        name,
        rest: String::new(),
        line_map: Vec::new(),
        rest_lines: 0,
        spheres: Vec::new(),
        boxes: Vec::new(),
        tables: [0, 0],
        report: Report::default(),
    };
    let mut lexer = Lexer::default();
    let mut table: Option<Table> = None;
    let mut buf = Vec::new();
    let (mut line_no, mut offset) = (0usize, 0u64);
    loop {
        buf.clear();
        // A line is read to at most one byte past the cap (`/dev/zero` has no newline).
        let n = (&mut input)
            .take(MAX_SCENE_BYTES as u64 + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| {
                Error::Input(format!(
                    "error: cannot read scene file {}: {e}",
                    source::printable(name, 200)
                ))
            })?;
        if n == 0 {
            break;
        }
        line_no += 1;
        if n > MAX_SCENE_BYTES {
            return Err(Error::Input(format!(
                "error: {}:{line_no}: line {line_no} is longer than {MAX_SCENE_BYTES} bytes ({} MiB); a scene's lines are short",
                source::printable(name, 200),
                MAX_SCENE_BYTES >> 20
            )));
        }
        let mut bytes = &buf[..];
        if line_no == 1 && bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            // A UTF-8 byte-order mark (some Windows editors write one) is not text.
            bytes = &bytes[3..];
        }
        let line = match std::str::from_utf8(bytes) {
            Ok(line) => line,
            Err(e) => return Err(not_utf8(name, bytes, e, line_no, offset)),
        };
        offset += bytes.len() as u64;
        if offset > MAX_SCENE_FILE_BYTES {
            return Err(source::too_large(name, None, MAX_SCENE_FILE_BYTES as usize));
        }
        let content = line.strip_suffix('\n').unwrap_or(line);
        let header = lexer.at_top() && content.trim_start_matches([' ', '\t']).starts_with('[');
        if header {
            if let Some(t) = table.take() {
                r.finish(&t)?;
            }
            if let Some(kind) = Kind::of_header(content) {
                let k = kind as usize;
                if r.tables[0] + r.tables[1] >= MAX_OBJECTS {
                    return Err(Error::Input(format!(
                        "error: {}:{line_no}: more than {MAX_OBJECTS} objects; a scene may have at most {MAX_OBJECTS} spheres and boxes",
                        source::printable(name, 200)
                    )));
                }
                let mut t = table_buffer(&mut table, kind, r.tables[k], line_no);
                r.tables[k] += 1;
                t.text.push_str(content);
                t.text.push('\n');
                table = Some(t);
                // The header leaves the lexer as it was.
                continue;
            }
        }
        match &mut table {
            Some(t) => {
                if t.push(content) {
                    lexer.scan(content);
                }
                continue;
            }
            None => {
                // A line after lines left out starts a run of the map.
                if r.rest_lines + 1 != line_no {
                    r.line_map.push((r.rest.len(), line_no));
                }
                r.rest_lines = line_no;
                r.rest.push_str(content);
                r.rest.push('\n');
                if r.rest.len() > MAX_SCENE_BYTES {
                    return Err(Error::Input(format!(
                        "error: {}:{line_no}: the scene's text other than its [[sphere]] and [[box]] tables is over {} MiB",
                        source::printable(name, 200),
                        MAX_SCENE_BYTES >> 20
                    )));
                }
            }
        }
        lexer.scan(content);
    }
    if let Some(t) = table.take() {
        r.finish(&t)?;
    }
    let objects_read = r.tables[0] + r.tables[1] > 0;
    let mut rest = SourceText::new(name.to_string(), std::mem::take(&mut r.rest));
    if !r.line_map.is_empty() {
        if r.line_map[0].0 != 0 {
            r.line_map.insert(0, (0, 1));
        }
        rest.line_map = std::mem::take(&mut r.line_map);
    }
    let checked = parse::check(&rest, [0, 0], false);
    let mut report = std::mem::take(&mut r.report);
    let parts = report.take(checked);
    if lexer.multiline || (objects_read && parts.as_ref().is_some_and(|p| p.has_objects)) {
        return parse::parse(whole()?);
    }
    let parts = parts.map(|mut p| {
        if objects_read {
            p.spheres = std::mem::take(&mut r.spheres);
            p.boxes = std::mem::take(&mut r.boxes);
        }
        p
    });
    report.finish(rest, parts)
}

/// A fresh table, reusing the buffers of the last one.
fn table_buffer(last: &mut Option<Table>, kind: Kind, index: usize, first_line: usize) -> Table {
    let (mut text, mut lines) = last
        .take()
        .map_or((String::new(), Vec::new()), |t| (t.text, t.lines));
    text.clear();
    lines.clear();
    Table {
        kind,
        index,
        first_line,
        text,
        lines,
        simple: true,
        fields: [None; 3],
    }
}

/// The error for a line that is not UTF-8: its line and column, the byte, and its offset
/// in the file.
fn not_utf8(
    name: &str,
    bytes: &[u8],
    e: std::str::Utf8Error,
    line_no: usize,
    line_offset: u64,
) -> Error {
    let at = e.valid_up_to();
    let byte = bytes[at];
    // The lossy text has the same bytes up to `at`; the bad byte shows as U+FFFD.
    let text = String::from_utf8_lossy(bytes).into_owned();
    let line = SourceText::piece(name.to_string(), text, (line_no, 1));
    Error::Input(line.message_at(
        Some(at..at + 1),
        &format!(
            "the file is not valid UTF-8: byte 0x{byte:02X} at offset {} (a scene is UTF-8 text)",
            line_offset + at as u64
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_read_only_in_the_forms_toml_reads_the_same() {
        for (text, want) in [
            ("0", Some(0.0)),
            ("-0", Some(0.0)),
            ("+1", Some(1.0)),
            ("1.5", Some(1.5)),
            ("-0.0", Some(-0.0)),
            ("1e3", Some(1000.0)),
            ("1.25E-2", Some(0.0125)),
            ("2e+2", Some(200.0)),
            ("1e05", Some(100000.0)),
        ] {
            let got = number(text);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{text}");
        }
        for text in [
            "", "01", "1.", ".5", "1_000", "inf", "nan", "0x10", "1e", "1.5.2", "--1", "+", "1 ",
            "1f", "00.5",
        ] {
            assert_eq!(number(text), None, "{text:?}");
        }
    }

    #[test]
    fn simple_lines_and_the_rest() {
        let (key, f) = simple_line("center = [1, -2.5, 3e1] # c").unwrap().unwrap();
        assert_eq!(
            (key, f.value, f.len, f.span),
            ("center", [1.0, -2.5, 30.0], 3, (9, 23))
        );
        let (key, f) = simple_line("\tradius=0.5\r").unwrap().unwrap();
        assert_eq!((key, f.value[0], f.len), ("radius", 0.5, 1));
        assert!(simple_line("  # just a comment").unwrap().is_none());
        assert!(simple_line("").unwrap().is_none());
        for line in [
            "center = [1, 2]",
            "center = [1, 2, 3, 4]",
            "center = [1, 2, 3,]",
            "center = [1,",
            "\"center\" = [1, 2, 3]",
            "center.x = 1",
            "radius = 1 2",
            "radius = \"1\"",
            "radius = 1 # \u{7}",
            "color = { r = 1 }",
        ] {
            assert!(simple_line(line).is_none(), "{line:?}");
        }
    }
}
