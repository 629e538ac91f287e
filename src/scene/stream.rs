//! A TOML scene read a line at a time, so that a scene of a million objects loads in
//! well under a second and a few hundred bytes an object.
//!
//! **Why not the `toml` crate alone.** The checks need every value's span and field path,
//! which the crate's spanned document gives, at about 47 bytes of memory a byte of text
//! and about 7 µs an object (measured: 2.8 GB for a million spheres in 59 MB; 0.73 s and
//! 432 MB for 100 000 objects in 19 MB). Object tables are nearly all of a large scene,
//! and nearly always written one `key = value` to a line; those are read here.
//!
//! **How.** The text is read line by line. A line `[[sphere]]`, `[[box]]`, `[[cylinder]]`
//! or `[[cone]]` (outside any array, inline table or string) opens an *object table*,
//! which runs to the next header line. It is read *directly* when every line of it is blank, a comment, or
//! `key = value` with a known key, each key once, the required ones present, and a value
//! that is a plain decimal number or a one-line array of three (`[1.5, -2, 3e-1]`), every
//! number in range. Any other object table — another form of TOML, an unknown key, a
//! value out of range — is checked *alone*: handed to the `toml` crate and the scene's
//! checker as a document of its own, which starts at its line of the file, so its messages
//! are the ones the checker always gives, at the file's own line and column. All the
//! other lines are kept, with the file's line where each run of them starts
//! ([`SourceText::line_map`], so messages give the file's lines and columns), and are
//! checked as one document at the end; that is the scene's [`SourceText`] for later
//! messages.
//!
//! **Threads.** One thread splits the lines, follows TOML's brackets and strings, and
//! gathers the object tables' text into batches of [`BATCH_BYTES`]; the others read the
//! batches (the numbers are most of the work), and so does that thread whenever they are
//! behind. Each batch's objects and messages are put back in file order, so the scene is
//! the same whatever the threads. Input under [`PARALLEL_BYTES`] is read on one thread. Only when that document also defines an object kind
//! itself (`sphere = [{ … }]`, `[[ sphere ]]` with spaces), a header names one in another
//! form (`[ cone.transform ]`, `[cylinder]`), or the file has a multi-line string is the
//! whole file read as one document, as it always was. A sub-table of an object written
//! plainly, `[cylinder.transform]` after its `[[cylinder]]`, is part of that object's
//! table. Input that cannot be read twice (a pipe) is kept as it is read, up to
//! [`MAX_SCENE_BYTES`], for that whole read (`source::Keeping`).
//!
//! **The same values.** A number is read by `str::parse::<f64>`, the correctly rounded
//! conversion of Rust's standard library that the checker applies to the crate's float
//! text; a whole number by `i64` and `as f64`, as the checker converts the crate's
//! integers (so `-0` is `+0`, as in TOML). Only the TOML forms read the same both ways
//! are read directly: an optional sign, `0` or digits without a leading zero, then
//! optionally `.digits` and `e±digits`; no `_`, no `inf` or `nan`, no hex.
//! `tests/scene_stream.rs` reads random scenes both ways and compares every object bit
//! for bit.

use std::collections::BTreeMap;
use std::io::{BufRead, Read};
use std::ops::Range;
use std::sync::{Mutex, mpsc};

use super::parse::{self, Report, color_ok, color_warning, coordinate_ok, length_ok};
use super::{AxisBox, MAX_SCENE_BYTES, Placed, Scene, SourceText, Sphere, source};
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
    Cylinder,
    Cone,
}

impl Kind {
    /// The table's name, as in `[[sphere]]`.
    fn name(self) -> &'static str {
        match self {
            Kind::Sphere => "sphere",
            Kind::Box => "box",
            Kind::Cylinder => "cylinder",
            Kind::Cone => "cone",
        }
    }

    /// The keys of a table read directly; the colour is the third. Cylinders and cones
    /// are always checked alone (their `parts` is an array of names), a table at a time,
    /// so that a file of a million of them is held a batch at a time, not as one document
    /// (measured before: 2.75 GB to load 876 267 cylinders in 60 MB).
    fn keys(self) -> Option<[&'static str; 3]> {
        match self {
            Kind::Sphere => Some(["center", "radius", "color"]),
            Kind::Box => Some(["min", "max", "color"]),
            Kind::Cylinder | Kind::Cone => None,
        }
    }

    /// Whether the header line `line` is a sub-table of an object of this kind,
    /// `[cylinder.transform]` or `[[sphere.more]]` written exactly so: in TOML it belongs to
    /// the last `[[cylinder]]` table, whose text it continues.
    fn owns_header(self, line: &str) -> bool {
        let code = line.split('#').next().unwrap_or("");
        let code = code.trim_matches([' ', '\t', '\r']);
        let inner = code
            .strip_prefix("[[")
            .and_then(|c| c.strip_suffix("]]"))
            .or_else(|| code.strip_prefix('[').and_then(|c| c.strip_suffix(']')));
        inner.is_some_and(|path| {
            path.strip_prefix(self.name())
                .and_then(|rest| rest.strip_prefix('.'))
                .is_some_and(|rest| {
                    !rest.is_empty()
                        && rest.bytes().all(|b| {
                            b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.'
                        })
                })
        })
    }

    /// Whether the header line `line` names an object kind in some other way than the
    /// forms read here (`[ cylinder.transform ]`, `["sphere"]`, `[cone]`): then the file
    /// is read as one document, which alone knows what such a header belongs to.
    fn named_in(line: &str) -> bool {
        let code = line.split('#').next().unwrap_or("");
        let first = code
            .trim_start_matches([' ', '\t', '['])
            .split(['.', ']'])
            .next()
            .unwrap_or("")
            .trim_matches([' ', '\t', '"', '\''])
            .to_string();
        ["sphere", "box", "cylinder", "cone"].contains(&first.as_str())
    }

    /// The object table a header line opens, if it is `[[sphere]]`, `[[box]]`,
    /// `[[cylinder]]` or `[[cone]]` (with spaces or a comment around it, nothing inside).
    fn of_header(line: &str) -> Option<Kind> {
        let code = line.split('#').next().unwrap_or("");
        match code.trim_matches([' ', '\t', '\r']) {
            "[[sphere]]" => Some(Kind::Sphere),
            "[[box]]" => Some(Kind::Box),
            "[[cylinder]]" => Some(Kind::Cylinder),
            "[[cone]]" => Some(Kind::Cone),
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
    let (field, used) = if value_text.starts_with('[') {
        // `[a, b, c]`: each number ends at a space, tab, `,` or `]`.
        let b = value_text.as_bytes();
        let mut value = [0.0; 3];
        let mut i = 1;
        for (n, x) in value.iter_mut().enumerate() {
            while i < b.len() && matches!(b[i], b' ' | b'\t') {
                i += 1;
            }
            let from = i;
            while i < b.len() && !matches!(b[i], b' ' | b'\t' | b',' | b']') {
                i += 1;
            }
            *x = number(&value_text[from..i])?;
            while i < b.len() && matches!(b[i], b' ' | b'\t') {
                i += 1;
            }
            let close = if n == 2 { b']' } else { b',' };
            if b.get(i) != Some(&close) {
                return None;
            }
            i += 1;
        }
        (
            Field {
                value,
                len: 3,
                span: (start, start + i),
            },
            i,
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

/// Bytes of object-table text handed to a worker at once: 1 MiB, about 5 000 tables, so
/// that handing a batch over costs nothing beside reading it, and the few batches in
/// flight hold a few MiB.
const BATCH_BYTES: usize = 1 << 20;

/// Input shorter than this is read on the calling thread alone: two batches, below which
/// starting a worker costs more than it saves.
const PARALLEL_BYTES: u64 = 2 * BATCH_BYTES as u64;

/// An object table as the reader hands it over: which table, its first line in the file,
/// and the byte range of its text (header line first, each line ending in `\n`) in its
/// batch's text.
struct TableAt {
    kind: Kind,
    /// Its index among the tables of its kind, for the field paths of messages.
    index: usize,
    first_line: usize,
    text: Range<usize>,
}

/// Object tables handed to a worker at once, in file order.
#[derive(Default)]
struct Batch {
    /// Its place among the batches: results are put together in this order.
    seq: usize,
    text: String,
    tables: Vec<TableAt>,
}

/// What one batch read to: its objects in file order, and their messages.
struct Done {
    seq: usize,
    spheres: Vec<Sphere>,
    boxes: Vec<AxisBox>,
    /// Objects with a `transform` (always checked alone).
    placed: Vec<Placed>,
    report: Report,
}

/// Read the tables of one batch: directly if they can be, else each checked alone.
fn read_batch(name: &str, batch: Batch) -> Done {
    let mut done = Done {
        seq: batch.seq,
        spheres: Vec::new(),
        boxes: Vec::new(),
        placed: Vec::new(),
        report: Report::default(),
    };
    for t in &batch.tables {
        let text = &batch.text[t.text.clone()];
        if direct(name, t, text, &mut done) {
            continue;
        }
        let alone = SourceText::piece(name.to_string(), text.to_string(), (t.first_line, 1));
        let mut base = [0; 4];
        base[t.kind as usize] = t.index;
        if let Some(parts) = done.report.take(parse::check(&alone, base, true)) {
            done.spheres.extend(parts.spheres);
            done.boxes.extend(parts.boxes);
            done.placed.extend(parts.placed);
        }
    }
    done
}

/// Read the table `t`, of text `text`, directly, if every line is in the simple form,
/// each key known and given once, the required ones present and every value in range;
/// otherwise add nothing and say so.
fn direct(name: &str, t: &TableAt, text: &str, done: &mut Done) -> bool {
    let Some(keys) = t.kind.keys() else {
        return false;
    };
    // The field of each of the kind's keys, with its line (index after the header).
    let mut fields: [Option<(Field, usize, &str)>; 3] = [None; 3];
    for (k, line) in text.split('\n').skip(1).enumerate() {
        match simple_line(line) {
            None => return false,
            Some(None) => {}
            Some(Some((key, field))) => match keys.iter().position(|&known| known == key) {
                Some(slot) if fields[slot].is_none() => fields[slot] = Some((field, k, line)),
                _ => return false,
            },
        }
    }
    let array = |f: Option<(Field, usize, &str)>| f.map(|f| f.0).filter(|f| f.len == 3);
    let point_ok = |v: [f64; 3]| v.iter().all(|&x| coordinate_ok(x));
    let color = match fields[2] {
        None => parse::DEFAULT_COLOR,
        Some((f, ..)) if f.len == 3 && f.value.iter().all(|&x| color_ok(x)) => f.value,
        Some(_) => return false,
    };
    match t.kind {
        Kind::Sphere => {
            let (Some(center), Some((radius, ..))) = (array(fields[0]), fields[1]) else {
                return false;
            };
            if radius.len != 1 || !length_ok(radius.value[0]) || !point_ok(center.value) {
                return false;
            }
            done.spheres.push(Sphere {
                center: center.value.into(),
                radius: radius.value[0],
                color: color.into(),
                material: Default::default(),
            });
        }
        Kind::Cylinder | Kind::Cone => return false,
        Kind::Box => {
            let (Some(min), Some(max)) = (array(fields[0]), array(fields[1])) else {
                return false;
            };
            if !point_ok(min.value)
                || !point_ok(max.value)
                || (0..3).any(|a| min.value[a] > max.value[a])
            {
                return false;
            }
            done.boxes.push(AxisBox {
                min: min.value.into(),
                max: max.value.into(),
                color: color.into(),
                material: Default::default(),
            });
        }
    }
    if let Some((f, k, line)) = fields[2]
        && f.value.iter().any(|&x| x > 1.0)
    {
        let path = format!("{}[{}].color", t.kind.name(), t.index);
        if let Some(message) = color_warning(&path, f.value) {
            let at = (t.first_line + k + 1, line[..f.span.0].chars().count() + 1);
            done.report.warn(at, || {
                SourceText::piece(name.to_string(), line.to_string(), (at.0, 1))
                    .warning_at(Some(f.span.0..f.span.1), &message)
            });
        }
    }
    true
}

/// Where batches go: read on this thread, or handed to workers.
enum Workers {
    Inline,
    Threads {
        /// Dropped when the input ends, which stops the workers.
        send: Option<mpsc::SyncSender<Batch>>,
        done: mpsc::Receiver<Done>,
    },
}

/// The batches' results, put together in file order as they come.
#[derive(Default)]
struct Gathered {
    /// Results that came before an earlier batch's, by `seq`.
    waiting: BTreeMap<usize, Done>,
    /// The `seq` of the next batch to put in place.
    next: usize,
    spheres: Vec<Sphere>,
    boxes: Vec<AxisBox>,
    placed: Vec<Placed>,
    report: Report,
}

impl Gathered {
    /// Take one batch's result, and every waiting one that now follows in order.
    fn take(&mut self, done: Done) {
        self.waiting.insert(done.seq, done);
        while let Some(done) = self.waiting.remove(&self.next) {
            self.spheres.extend(done.spheres);
            self.boxes.extend(done.boxes);
            self.placed.extend(done.placed);
            self.report.merge(done.report);
            self.next += 1;
        }
    }
}

/// The scene being read.
struct Reader<'n> {
    name: &'n str,
    lexer: Lexer,
    /// The lines that are not object tables.
    rest: String,
    /// The file's line of each run of `rest`'s lines ([`SourceText::line_map`]).
    line_map: Vec<(usize, usize)>,
    /// The file's line of the last line in `rest` (0 before the first).
    rest_lines: usize,
    /// The object table being read, its text in `batch`.
    table: Option<TableAt>,
    /// Object tables seen, `[spheres, boxes, cylinders, cones]`.
    tables: [usize; 4],
    /// A header names an object kind in a form that only the whole document can place
    /// ([`Kind::named_in`]): read the file as one document.
    whole: bool,
    batch: Batch,
    workers: Workers,
    gathered: Gathered,
}

impl Reader<'_> {
    /// Take one line (without its `\n`), the file's line `line_no`.
    fn line(&mut self, line_no: usize, content: &str) -> Result<()> {
        let header =
            self.lexer.at_top() && content.trim_start_matches([' ', '\t']).starts_with('[');
        // A sub-table of the object being read continues its table.
        let continues = header
            && self
                .table
                .as_ref()
                .is_some_and(|t| t.kind.owns_header(content));
        if header && !continues {
            self.end_table();
            if Kind::of_header(content).is_none() && Kind::named_in(content) {
                self.whole = true;
            }
            if let Some(kind) = Kind::of_header(content) {
                if self.tables.iter().sum::<usize>() >= MAX_OBJECTS {
                    return Err(Error::Input(format!(
                        "error: {}:{line_no}: more than {MAX_OBJECTS} objects; a scene may have at most {MAX_OBJECTS} spheres, boxes, cylinders and cones",
                        crate::text::printable(self.name, 200)
                    )));
                }
                let start = self.batch.text.len();
                self.table = Some(TableAt {
                    kind,
                    index: self.tables[kind as usize],
                    first_line: line_no,
                    text: start..start,
                });
                self.tables[kind as usize] += 1;
                self.batch.text.push_str(content);
                self.batch.text.push('\n');
                // The header leaves the lexer as it was.
                return Ok(());
            }
        }
        if let Some(t) = &self.table {
            self.batch.text.push_str(content);
            self.batch.text.push('\n');
            if self.batch.text.len() - t.text.start > MAX_SCENE_BYTES {
                return Err(Error::Input(format!(
                    "error: {}:{}: this [[{}]] table is over {} MiB; an object table is a few lines",
                    crate::text::printable(self.name, 200),
                    t.first_line,
                    t.kind.name(),
                    MAX_SCENE_BYTES >> 20
                )));
            }
        } else {
            // A line after lines left out starts a run of the map.
            if self.rest_lines + 1 != line_no {
                self.line_map.push((self.rest.len(), line_no));
            }
            self.rest_lines = line_no;
            self.rest.push_str(content);
            self.rest.push('\n');
            if self.rest.len() > MAX_SCENE_BYTES {
                return Err(Error::Input(format!(
                    "error: {}:{line_no}: the scene's text other than its [[sphere]], [[box]], [[cylinder]] and [[cone]] tables is over {} MiB",
                    crate::text::printable(self.name, 200),
                    MAX_SCENE_BYTES >> 20
                )));
            }
        }
        self.lexer.scan(content);
        Ok(())
    }

    /// The table being read ends: put it in the batch, and hand the batch over if full.
    fn end_table(&mut self) {
        if let Some(mut t) = self.table.take() {
            t.text.end = self.batch.text.len();
            self.batch.tables.push(t);
            if self.batch.text.len() >= BATCH_BYTES {
                self.hand_over();
            }
        }
    }

    /// Hand the batch over, and put in place the results that have come.
    fn hand_over(&mut self) {
        let seq = self.batch.seq;
        let batch = std::mem::replace(
            &mut self.batch,
            Batch {
                seq: seq + 1,
                ..Batch::default()
            },
        );
        match &mut self.workers {
            Workers::Inline => self.gathered.take(read_batch(self.name, batch)),
            Workers::Threads { send, done } => {
                // When the workers are behind, this thread reads the batch itself rather
                // than wait. A send fails otherwise only when no worker is left, which a
                // worker's panic would cause; the scope then passes the panic on.
                if let Some(send) = send
                    && let Err(mpsc::TrySendError::Full(batch)) = send.try_send(batch)
                {
                    self.gathered.take(read_batch(self.name, batch));
                }
                while let Ok(d) = done.try_recv() {
                    self.gathered.take(d);
                }
            }
        }
    }

    /// The input has ended: hand over the last batch and wait for every result.
    fn finish(&mut self) {
        self.end_table();
        if !self.batch.tables.is_empty() {
            self.hand_over();
        }
        if let Workers::Threads { send, done } = &mut self.workers {
            send.take();
            for d in done.iter() {
                self.gathered.take(d);
            }
        }
    }

    /// Take a block of whole lines (the last may lack its `\n` at the end of the input);
    /// the lines read so far and their bytes are counted in `line_no` and `offset`.
    fn block(&mut self, bytes: &[u8], line_no: &mut usize, offset: &mut u64) -> Result<()> {
        let mut bytes = bytes;
        if *line_no == 0 && bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            // A UTF-8 byte-order mark (some Windows editors write one) is not text.
            bytes = &bytes[3..];
        }
        let (text, bad) = match std::str::from_utf8(bytes) {
            Ok(text) => (text, None),
            Err(e) => {
                // The lines before the bad one are read, then the bad one is the error.
                let at = e.valid_up_to();
                let start = bytes[..at]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1);
                let text = std::str::from_utf8(&bytes[..start]).unwrap_or_default();
                (text, Some((start, e)))
            }
        };
        for line in text.split_inclusive('\n') {
            *line_no += 1;
            if line.len() > MAX_SCENE_BYTES {
                return Err(long_line(self.name, *line_no));
            }
            *offset += line.len() as u64;
            if *offset > MAX_SCENE_FILE_BYTES {
                return Err(source::too_large(
                    self.name,
                    None,
                    MAX_SCENE_FILE_BYTES as usize,
                ));
            }
            self.line(*line_no, line.strip_suffix('\n').unwrap_or(line))?;
        }
        match bad {
            None => Ok(()),
            Some((start, e)) => {
                let rest = &bytes[start..];
                let end = rest
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(rest.len(), |i| i + 1);
                let e = std::str::from_utf8(&rest[..end]).err().unwrap_or(e);
                Err(not_utf8(self.name, &rest[..end], e, *line_no + 1, *offset))
            }
        }
    }
}

/// The error for a line longer than [`MAX_SCENE_BYTES`].
fn long_line(name: &str, line_no: usize) -> Error {
    Error::Input(format!(
        "error: {}:{line_no}: line {line_no} is longer than {MAX_SCENE_BYTES} bytes ({} MiB); a scene's lines are short",
        crate::text::printable(name, 200),
        MAX_SCENE_BYTES >> 20
    ))
}

/// Read the TOML scene `input` (named `name` in messages), of `len` bytes if known.
/// `whole` gives the whole text, for the rare scene that must be read as one document
/// (module docs).
pub(super) fn read(
    name: &str,
    input: impl BufRead,
    len: Option<u64>,
    whole: &mut dyn FnMut() -> Result<SourceText>,
) -> Result<Scene> {
    let parallel = len.is_none_or(|n| n >= PARALLEL_BYTES);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut reader = if parallel && threads > 1 {
        // The reader's thread splits the lines and finds the tables; the others read them.
        let workers = (threads - 1).min(7);
        let (send, batches) = mpsc::sync_channel::<Batch>(2 * workers);
        let (done_send, done) = mpsc::channel::<Done>();
        let batches = Mutex::new(batches);
        std::thread::scope(|scope| {
            for _ in 0..workers {
                let done_send = done_send.clone();
                let batches = &batches;
                scope.spawn(move || {
                    while let Some(batch) = batches.lock().ok().and_then(|b| b.recv().ok()) {
                        if done_send.send(read_batch(name, batch)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(done_send);
            let workers = Workers::Threads {
                send: Some(send),
                done,
            };
            read_lines(name, input, workers)
        })?
    } else {
        read_lines(name, input, Workers::Inline)?
    };
    let objects_read = reader.tables.iter().sum::<usize>() > 0;
    let mut rest = SourceText::new(name.to_string(), std::mem::take(&mut reader.rest));
    if !reader.line_map.is_empty() {
        if reader.line_map[0].0 != 0 {
            reader.line_map.insert(0, (0, 1));
        }
        rest.line_map = std::mem::take(&mut reader.line_map);
    }
    let mut g = std::mem::take(&mut reader.gathered);
    let parts = g.report.take(parse::check(&rest, [0; 4], false));
    if reader.lexer.multiline
        || reader.whole
        || (objects_read && parts.as_ref().is_some_and(|p| p.has_objects))
    {
        return parse::parse(whole()?);
    }
    let parts = parts.map(|mut p| {
        if objects_read {
            p.spheres = std::mem::take(&mut g.spheres);
            p.boxes = std::mem::take(&mut g.boxes);
            // Transformed spheres and boxes before the rest's cylinders; the scene sorts
            // them by kind, keeping file order within each.
            let rest = std::mem::take(&mut p.placed);
            p.placed = std::mem::take(&mut g.placed);
            p.placed.extend(rest);
        }
        p
    });
    g.report.finish(rest, parts)
}

/// Split `input` into lines and take each: the reader when the input has ended.
fn read_lines<'n>(name: &'n str, mut input: impl BufRead, workers: Workers) -> Result<Reader<'n>> {
    let mut r = Reader {
        name,
        lexer: Lexer::default(),
        rest: String::new(),
        line_map: Vec::new(),
        rest_lines: 0,
        table: None,
        tables: [0; 4],
        whole: false,
        batch: Batch::default(),
        workers,
        gathered: Gathered::default(),
    };
    let fail = |e: std::io::Error| {
        Error::Input(format!(
            "error: cannot read scene file {}: {e}",
            crate::text::printable(name, 200)
        ))
    };
    let mut long = Vec::new();
    let (mut line_no, mut offset) = (0usize, 0u64);
    loop {
        let buffered = input.fill_buf().map_err(fail)?;
        if buffered.is_empty() {
            break;
        }
        match buffered.iter().rposition(|&b| b == b'\n') {
            Some(last) => {
                r.block(&buffered[..=last], &mut line_no, &mut offset)?;
                input.consume(last + 1);
            }
            None => {
                // A line that does not end in the buffer: read it alone, to at most one
                // byte past the cap (`/dev/zero` has no newline).
                long.clear();
                (&mut input)
                    .take(MAX_SCENE_BYTES as u64 + 1)
                    .read_until(b'\n', &mut long)
                    .map_err(fail)?;
                if long.len() > MAX_SCENE_BYTES {
                    return Err(long_line(name, line_no + 1));
                }
                r.block(&long, &mut line_no, &mut offset)?;
            }
        }
    }
    r.finish();
    Ok(r)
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
